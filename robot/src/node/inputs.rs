//! What the node takes in: the gait state, the newest frame of either input (decoded into
//! the kept cloud), the joint status, and the measured legs they give.

use lcm_transport::{Received, Subscription, now_utime};

use super::{FRAMES_HELD, Node};
use crate::messages;
use gait::legs::angles_by_name;

impl Node<'_> {
    pub(super) fn take_gait(&mut self, sub: &Subscription) {
        let Some(m) = sub.latest() else { return };
        let g = &mut self.kept.gait_msg;
        match m
            .decode_into(g)
            .map_err(anyhow::Error::from)
            .and_then(|()| messages::gait_from_msg(g).map(|s| (s, g.double_support, g.utime)))
        {
            Ok(g) => self.gait = Some(g),
            Err(e) => self.fail(&format!("gait state on {}", m.channel), &e),
        }
    }

    /// With the internal gait, a gait state on the bus is ignored: said once, on stderr and
    /// in the heartbeat, with the setting that makes the node follow it.
    pub(super) fn ignore_gait(&mut self, sub: &Subscription) {
        if self.said_gait_ignored || sub.latest().is_none() {
            return;
        }
        self.said_gait_ignored = true;
        self.counters.last_error = format!(
            "ignoring exo.gait_state_t on {}: the node sequences its own steps ([gait] source = \"internal\"); \
             set [gait] source = \"lcm\" to follow a gait state machine",
            self.config.lcm.gait_state_channel
        );
        eprintln!("exoplan node: {}", self.counters.last_error);
    }

    /// The newest frame of either input, decoded into the kept cloud; its time.
    pub(super) fn take_frame(&mut self, clouds: &Subscription, depths: &Subscription) -> Option<i64> {
        let (c, d) = (clouds.latest(), depths.latest());
        let newest: Option<(Received, bool)> = match (c, d) {
            (Some(c), Some(d)) => Some(if c.recv_utime >= d.recv_utime {
                (c, true)
            } else {
                (d, false)
            }),
            (Some(c), None) => Some((c, true)),
            (None, Some(d)) => Some((d, false)),
            (None, None) => None,
        };
        let (m, is_cloud) = newest?;
        let k = &mut self.kept;
        let decoded = if is_cloud {
            m.decode_into(&mut k.cloud_msg)
                .map_err(anyhow::Error::from)
                .and_then(|()| messages::cloud_from_msg_into(&mut k.cloud_msg, &mut k.cloud))
                .map(|()| k.cloud_msg.utime)
        } else {
            m.decode_into(&mut k.depth_msg)
                .map_err(anyhow::Error::from)
                .and_then(|()| messages::cloud_from_depth_into(&k.depth_msg, &mut k.depths, &mut k.cloud))
                .map(|()| k.depth_msg.utime)
        };
        match decoded {
            Ok(utime) => {
                // Reserved for frames that decode: garbage never sizes the node's memory.
                if m.data.len() > self.reserved_bytes {
                    self.lcm.reserve_buffers(FRAMES_HELD, m.data.len());
                    self.reserved_bytes = m.data.len();
                }
                self.counters.received += 1;
                let age_s = now_utime().saturating_sub(utime) as f64 * 1e-6;
                if age_s > self.config.node.stale_after_s {
                    self.counters.stale += 1;
                    return None;
                }
                Some(utime)
            }
            Err(e) => {
                self.fail(&format!("frame on {}", m.channel), &e);
                None
            }
        }
    }

    /// Takes the newest joint status: the measured angles, and the internal gait's news.
    /// It is timed by its arrival, on the node's clock: a controller's own stamps (another
    /// clock, or garbage) never decide when a step has ended.
    pub(super) fn take_joints(&mut self, sub: &Subscription) {
        let Some(m) = sub.latest() else { return };
        let s = &mut self.kept.joints_msg;
        let got = m.decode_into(s).map_err(|e| e.to_string()).and_then(|()| {
            angles_by_name(&s.joint_names, &s.q)
                .map(|q| (q, m.recv_utime))
                .map_err(|e| e.to_string())
        });
        match got {
            Ok((q, utime)) => {
                if let Some(seq) = &mut self.sequencer {
                    seq.observe(&q, utime);
                }
                self.joints = Some((q, utime));
            }
            Err(e) => self.fail(&format!("joint status on {}", m.channel), &e),
        }
    }

    /// The measured legs in the node's world frame, from a joint status newer than
    /// `stale_after_s` (internal gait only).
    pub(super) fn poses(&self, now: i64) -> Option<[planner_api::kinematics::LegPose; 2]> {
        let (q, utime) = self.joints?;
        if now.saturating_sub(utime) as f64 * 1e-6 > self.config.node.stale_after_s {
            return None;
        }
        self.sequencer.as_ref()?.poses(&q)
    }
}
