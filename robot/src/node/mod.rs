//! `exoplan node`, the planner process.
//!
//! Subscribes to point clouds, depth images and the gait state; for the latest frame
//! (older ones are dropped and counted, never queued) it runs perception and publishes the
//! foothold analysis. When no step is under way it plans the next one: the swing plan is
//! published whatever its outcome (blocked and infeasible steps say so and carry no
//! trajectory), and a planned step's joint trajectory is published to start
//! `trajectory_lead_s` later. The current trajectory is repeated at `trajectory_repeat_hz`
//! (by its own thread, while the planning loop is alive) so the controller's watchdog sees
//! a live planner; after its end the controller holds its last sample. A heartbeat
//! (`planner_status_t`) goes out at `status_rate_hz`.
//!
//! Who sequences the steps is `[gait] source`. With `internal` (the default) the node does
//! ([`sequencer`]): it reads the stance from the joint status, plans a step, waits until the
//! trajectory has ended and the measured legs are at its last sample, takes the landed heel
//! by FK (the support foot fixed on the floor), alternates the feet and plans the next step
//! after `double_support_s`, with the footstep policy and, with `[memory] enabled`, from
//! the terrain memory: every frame is fused into the map at the pelvis that odometry gives,
//! after the self-filter has removed the walker's own legs (`[memory] legs`) in their
//! measured pose. With `lcm` a gait state machine drives it: a gait state in single support
//! (`double_support` false) defers the next step, and a step is planned only from a gait
//! state newer than the last step's end (without any, once from the `[node]` defaults; the
//! status says so). Frames older than `stale_after_s` and undecodable or invalid messages
//! are counted and skipped.
//!
//! Each frame's messages, cloud and buffers are kept for the next (with the transport's
//! recycled receive buffers): in the steady state nothing is allocated between a datagram
//! and the footholds published; planning a step does allocate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use lcm_transport::{Doorbell, Lcm, Received, SubscribeOptions, Subscription, escape, now_utime};
use lcm_types::exo::{
    DepthImageT, FootholdAnalysisT, GaitStateT, JointStatusT, JointTrajectoryT, PlannerStatusT, PointCloudT,
    SwingPlanT,
};
use perception::memory::{MemorySettings, Odometry};
use perception::{FootholdAnalysis, PointCloud};
use planner_api::SwingPlanner;
use planner_api::kinematics::LegGeometry;

use gait::legs::angles_by_name;
use gait::pipeline::plan_step;
use gait::view::{Legs, View};
use gait::{FootstepOptions, GaitSource, GaitState, Step, choose_step};

use crate::config::Config;
use crate::messages;
use sequencer::Sequencer;

pub mod sequencer;

/// The receive buffer the node asks for when the URL names none (bytes; Linux books twice
/// this for data and its bookkeeping): an 848×480 `exo.point_cloud_t` is 4.4 MB, and a
/// frame's datagrams must fit while the node is busy.
pub const RECV_BUF_BYTES: usize = 4 << 20;

/// Counters of the heartbeat.
#[derive(Debug, Clone, Default)]
struct Counters {
    received: i64,
    planned: i64,
    stale: i64,
    steps: i64,
    malformed: i64,
    last_error: String,
    /// Incomplete fragmented messages already reported.
    incomplete_seen: u64,
}

struct Node<'a> {
    config: &'a Config,
    lcm: &'a Lcm,
    planner: &'a dyn SwingPlanner,
    gait: Option<(GaitState, bool, i64)>,
    /// `lcm`: a step was planned from the `[node]` defaults (only one is).
    defaults_used: bool,
    /// `internal`: the node's own gait.
    sequencer: Option<Sequencer>,
    /// The newest measured angles and their time.
    joints: Option<([f64; 6], i64)>,
    /// What the walker sees: the self-filter, perception over the frames (each frame's
    /// floor tried first in the next) and the terrain memory (`internal` with `[memory]
    /// enabled`).
    view: View,
    start_utime: i64,
    current: Option<Arc<JointTrajectoryT>>,
    step_end_utime: i64,
    counters: Counters,
    degraded: bool,
    /// Each frame's messages, clouds and buffers, kept for the next frame's: the steady
    /// state allocates nothing between a datagram and the footholds published.
    kept: Kept,
    /// The largest frame (bytes) whose buffers were reserved ([`FRAMES_HELD`] of them).
    reserved_bytes: usize,
    /// The internal gait has said it ignores the gait states on the bus.
    said_gait_ignored: bool,
}

/// Frames the node's handle holds at once at most from one stream: one being reassembled,
/// one waiting in its `latest()` subscription, one being decoded. Their buffers are
/// reserved at the first frame ([`Lcm::reserve_buffers`]), so that the node's memory is
/// taken then, not at the moment the three first coincide.
const FRAMES_HELD: usize = 3;

/// What the node keeps from frame to frame.
#[derive(Default)]
struct Kept {
    cloud_msg: PointCloudT,
    depth_msg: DepthImageT,
    gait_msg: GaitStateT,
    joints_msg: JointStatusT,
    footholds_msg: FootholdAnalysisT,
    status_msg: PlannerStatusT,
    /// The unsigned depths of a depth image.
    depths: Vec<u16>,
    /// The newest frame's cloud.
    cloud: PointCloud,
}

impl Node<'_> {
    fn fail(&mut self, what: &str, e: &dyn std::fmt::Display) {
        self.counters.malformed += 1;
        self.counters.last_error = format!("{what}: {e}");
        if (self.counters.malformed as u64).is_power_of_two() {
            eprintln!(
                "exoplan node: {} ({} so far)",
                self.counters.last_error, self.counters.malformed
            );
        }
    }

    fn publish<M: lcm_types::Message>(&mut self, channel: &str, m: &M) {
        if let Err(e) = self.lcm.publish_message(channel, m) {
            self.counters.last_error = format!("publishing on {channel}: {e}");
            eprintln!("exoplan node: {}", self.counters.last_error);
        }
    }

    fn take_gait(&mut self, sub: &Subscription) {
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
    fn ignore_gait(&mut self, sub: &Subscription) {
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
    fn take_frame(&mut self, clouds: &Subscription, depths: &Subscription) -> Option<i64> {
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
    fn take_joints(&mut self, sub: &Subscription) {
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
    fn poses(&self, now: i64) -> Option<[planner_api::kinematics::LegPose; 2]> {
        let (q, utime) = self.joints?;
        if now.saturating_sub(utime) as f64 * 1e-6 > self.config.node.stale_after_s {
            return None;
        }
        self.sequencer.as_ref()?.poses(&q)
    }

    fn process(&mut self, utime: i64) {
        let c = self.config;
        let now = now_utime();
        // With the internal gait the measured legs are known: the self-filter removes
        // them, and the frame is fused at the pelvis their odometry gives.
        let poses = self.poses(now);
        let pelvis = poses
            .zip(self.sequencer.as_ref())
            .map(|(p, seq)| (p, p[seq.swing().other().index()].hip.x));
        let seen = self.view.see(
            &self.kept.cloud,
            pelvis.as_ref().map(|(poses, pelvis_y_m)| Legs {
                poses,
                pelvis_y_m: *pelvis_y_m,
            }),
            pelvis.map(|(_, pelvis_y_m)| Odometry {
                pelvis_y_m,
                yaw_rad: 0.0,
                t_s: utime.saturating_sub(self.start_utime) as f64 * 1e-6,
            }),
            c.pipeline(),
            &c.memory,
        );
        let frame = match seen {
            Ok(a) => a,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("perception: {e}");
                return;
            }
        };
        self.counters.planned += 1;
        let mut footholds = std::mem::take(&mut self.kept.footholds_msg);
        messages::analysis_to_msg_into(&frame, utime, &mut footholds);
        self.publish(&c.lcm.footholds_channel, &footholds);
        self.kept.footholds_msg = footholds;
        if now >= self.step_end_utime {
            match c.gait.source {
                GaitSource::Internal => self.step_internal(&frame, utime, now),
                GaitSource::Lcm => self.step_lcm(&frame, utime, now),
            }
        }
        // Its buffers hold the next frame's analysis.
        self.view.recycle(frame);
    }

    /// The internal gait's next step, once the stance is known and double support is over.
    fn step_internal(&mut self, frame: &FootholdAnalysis, utime: i64, now: i64) {
        let c = self.config;
        let Some(stance) = self.sequencer.as_ref().and_then(|s| s.ready(now)) else {
            return;
        };
        // No step from a stance the joints no longer confirm (the controller silent).
        if self.poses(now).is_none() {
            self.counters.last_error = format!(
                "no joint status for over stale_after_s = {} s: no step planned",
                c.node.stale_after_s
            );
            return;
        }
        let analysis = match self.view.plan_view(frame, c.pipeline()) {
            Ok(a) => a,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("terrain memory: {e}");
                return;
            }
        };
        match choose_step(
            &analysis,
            &stance,
            c.pipeline(),
            self.planner,
            FootstepOptions::from(&c.gait),
        )
        .step
        {
            Ok(safe) => {
                self.degraded = false;
                let start = self.send(&Step::Planned(safe.clone()), utime, now);
                if let Some(seq) = &mut self.sequencer {
                    seq.started(&safe.kinematics().joints, start);
                }
            }
            Err(no) => {
                self.degraded = true;
                let blocked = no.is_blocked();
                self.publish(
                    &c.lcm.swing_plan_channel,
                    &SwingPlanT {
                        utime,
                        backend: self.planner.name().to_owned(),
                        status: if blocked {
                            SwingPlanT::BLOCKED
                        } else {
                            SwingPlanT::INFEASIBLE
                        },
                        reason: no.to_string(),
                        clearance_m: f64::NAN,
                        ..SwingPlanT::default()
                    },
                );
                self.counters.last_error = format!("step not planned ({}): {no}", no.status());
            }
        }
    }

    /// A gait state machine's step: from a gait state in double support newer than the
    /// last step's end, or once from the `[node]` defaults.
    fn step_lcm(&mut self, frame: &FootholdAnalysis, utime: i64, now: i64) {
        let c = self.config;
        let gait = match self.gait {
            Some((g, true, at)) if at >= self.step_end_utime => g,
            Some(_) => return,
            None if self.defaults_used => return,
            None => GaitState {
                swing: c.node.default_swing,
                support_heel_y_m: c.node.default_support_heel_y_m,
                goal_y_m: None,
            },
        };
        let step = match plan_step(frame, &gait, c.pipeline(), self.planner) {
            Ok((step, _)) => step,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("planning: {e:#}");
                return;
            }
        };
        self.degraded = false;
        self.send(&step, utime, now);
        // A step not planned is tried again on the next frame of the same gait state (or
        // of the defaults, until one is planned).
        if matches!(step, Step::Planned(_)) {
            self.defaults_used |= self.gait.is_none();
        } else {
            self.step_end_utime = i64::MIN;
        }
    }

    /// Publishes the swing plan and, for a planned step, its joint trajectory starting
    /// `trajectory_lead_s` from `now`; returns that start.
    fn send(&mut self, step: &Step, utime: i64, now: i64) -> i64 {
        let c = self.config;
        self.publish(
            &c.lcm.swing_plan_channel,
            &messages::step_to_plan_msg(step, self.planner.name(), utime),
        );
        let start = now + (c.node.trajectory_lead_s * 1e6) as i64;
        if let Step::Planned(safe) = step {
            let kinematics = safe.kinematics();
            let t = messages::trajectory_to_msg(&kinematics.joints, start);
            let duration = kinematics.joints.t_s.last().copied().unwrap_or(0.0);
            self.step_end_utime = gait::landing::end_utime(start, duration).unwrap_or(i64::MAX);
            self.counters.steps += 1;
            self.counters.last_error.clear();
            self.publish(&c.lcm.joint_trajectory_channel, &t);
            self.current = Some(Arc::new(t));
        } else {
            self.counters.last_error = match step {
                Step::Blocked { verdict } => format!("step not planned: swing track {verdict}"),
                Step::Infeasible { error, .. } => format!("step infeasible: {error}"),
                Step::Planned(_) => String::new(),
            };
        }
        start
    }

    /// New incomplete fragmented messages since the last heartbeat, reported with the fix.
    fn check_incomplete(&mut self) {
        let incomplete = self.lcm.udpm_counters().dropped;
        if incomplete > self.counters.incomplete_seen {
            let granted = self.lcm.recv_buffer().map_or(String::new(), |(_, g)| {
                format!(" (the kernel set a {}-byte receive buffer)", g / 2)
            });
            self.counters.last_error = format!(
                "{incomplete} fragmented messages never completed{granted}: frames larger than \
                 the receive buffer lose fragments; raise net.core.rmem_max and recv_buf_size in \
                 the URL, or send depth images (exo.depth_image_t) instead of clouds"
            );
            eprintln!("exoplan node: {}", self.counters.last_error);
            self.counters.incomplete_seen = incomplete;
        }
    }

    /// Why the node cannot step now, when it is waiting for something.
    fn waiting(&self) -> Option<&str> {
        match (&self.sequencer, &self.gait) {
            (Some(seq), _) => seq.waiting_for.as_deref(),
            (None, None) => Some("no gait state received: one step planned from the [node] defaults"),
            (None, Some(_)) => None,
        }
    }

    /// The heartbeat, into `m` (its string's buffer kept).
    fn status_into(&self, subs: &[&Subscription], m: &mut PlannerStatusT) {
        let k = &self.counters;
        let mut last_error = std::mem::take(&mut m.last_error);
        last_error.clear();
        last_error.push_str(match self.waiting() {
            Some(w) if k.last_error.is_empty() => w,
            _ => &k.last_error,
        });
        let udpm = self.lcm.udpm_counters();
        *m = PlannerStatusT {
            utime: now_utime(),
            state: if k.planned == 0 {
                PlannerStatusT::IDLE
            } else if self.degraded || self.waiting().is_some() {
                PlannerStatusT::DEGRADED
            } else {
                PlannerStatusT::RUNNING
            },
            using_default_gait: self.config.gait.source == GaitSource::Lcm && self.gait.is_none(),
            frames_received: k.received,
            frames_planned: k.planned,
            frames_dropped: subs[..2].iter().map(|s| s.dropped() as i64).sum(),
            frames_stale: k.stale,
            steps_planned: k.steps,
            messages_malformed: k.malformed + udpm.malformed as i64,
            messages_incomplete: udpm.dropped as i64,
            steps_landed: self.sequencer.as_ref().map_or(0, |s| s.landed() as i64),
            last_error,
        };
    }
}

/// The trajectory the repeater thread sends, and the planning loop's last sign of life.
struct Repeat {
    current: Option<Arc<JointTrajectoryT>>,
    loop_alive: Instant,
}

/// The repeater stops when the planning loop has not come round for this long: the
/// controller's watchdog must see a hung planner as a dead one.
const LOOP_STALL: Duration = Duration::from_secs(1);

fn lock(m: &Mutex<Repeat>) -> std::sync::MutexGuard<'_, Repeat> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Runs the node until `duration` passes (forever when `None`). The current trajectory is
/// repeated by its own thread, so a slow frame never starves the controller's watchdog.
pub fn run(
    config: &Config,
    lcm: &Lcm,
    planner: &dyn SwingPlanner,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    let start = Instant::now();
    run_until(config, lcm, planner, &|| {
        duration.is_some_and(|d| start.elapsed() >= d)
    })
}

/// Runs the node until `stop` says so: it is asked once per loop, at least every
/// `1/trajectory_repeat_hz` while no frame is being processed.
pub fn run_until(
    config: &Config,
    lcm: &Lcm,
    planner: &dyn SwingPlanner,
    stop: &(dyn Fn() -> bool + Sync),
) -> anyhow::Result<()> {
    let ch = &config.lcm;
    let bell = Doorbell::new();
    let latest = || SubscribeOptions::latest().with_doorbell(&bell);
    let clouds = lcm.subscribe(&escape(&ch.point_cloud_channel), latest())?;
    let depths = lcm.subscribe(&escape(&ch.depth_image_channel), latest())?;
    let gaits = lcm.subscribe(&escape(&ch.gait_state_channel), latest())?;
    let joints = lcm.subscribe(&escape(&ch.joint_status_channel), latest())?;
    lcm.start()?;
    let internal = config.gait.source == GaitSource::Internal;
    let mut node = Node {
        config,
        lcm,
        planner,
        gait: None,
        defaults_used: false,
        sequencer: internal.then(|| {
            Sequencer::new(
                LegGeometry::from(&config.exo),
                &config.gait,
                config.node.default_swing,
            )
        }),
        joints: None,
        view: View::new(&MemorySettings {
            // The lab's gait state machine keeps no odometry: no map to fuse into.
            enabled: internal && config.memory.enabled,
            ..config.memory.clone()
        })?,
        start_utime: now_utime(),
        current: None,
        step_end_utime: i64::MIN,
        counters: Counters::default(),
        degraded: false,
        kept: Kept::default(),
        reserved_bytes: 0,
        said_gait_ignored: false,
    };
    eprintln!(
        "exoplan node: backend {}, frames on {} / {}, {}",
        planner.name(),
        ch.point_cloud_channel,
        ch.depth_image_channel,
        match internal {
            true => format!(
                "internal gait from the joint status on {}, terrain memory {}",
                ch.joint_status_channel,
                if config.memory.enabled { "on" } else { "off" }
            ),
            false => format!("gait state on {}", ch.gait_state_channel),
        }
    );
    // Linux reports twice what it set (the bookkeeping share): set below asked means the
    // kernel's limit capped it.
    if let Some((asked, reported)) = lcm.recv_buffer()
        && reported / 2 < asked
    {
        eprintln!(
            "exoplan node: the kernel set a {}-byte receive buffer for the {asked} asked \
             (net.core.rmem_max caps it): a fragmented frame larger than about twice that \
             loses fragments. Raise the limit (`sysctl -w net.core.rmem_max={asked}`), or send \
             depth images",
            reported / 2
        );
    }
    if config.perception.pixel_pitch_rad == 0.0 && config.perception.min_voxel_density > 0.0 {
        eprintln!(
            "exoplan node: a point cloud does not carry its camera's pixel pitch, so the density \
             test against flying pixels runs on depth images only; set [perception] \
             pixel_pitch_rad (1/sqrt(fx*fy)) to run it on clouds"
        );
    }
    let start = Instant::now();
    let repeat = Duration::from_secs_f64(1.0 / config.node.trajectory_repeat_hz);
    let heartbeat = Duration::from_secs_f64(1.0 / config.node.status_rate_hz);
    let shared = Mutex::new(Repeat {
        current: None,
        loop_alive: start,
    });
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            while !done.load(Ordering::Relaxed) {
                let next = {
                    let g = lock(&shared);
                    (g.loop_alive.elapsed() < LOOP_STALL)
                        .then(|| g.current.clone())
                        .flatten()
                };
                if let Some(t) = next
                    && let Err(e) = lcm.publish_message(&ch.joint_trajectory_channel, &*t)
                {
                    eprintln!("exoplan node: repeating the trajectory failed: {e}");
                }
                std::thread::sleep(repeat);
            }
        });
        let mut next_beat = start;
        let mut rings = 0;
        while !stop() {
            rings = bell.wait(
                rings,
                next_beat.saturating_duration_since(Instant::now()).min(repeat),
            );
            if internal {
                node.take_joints(&joints);
                node.ignore_gait(&gaits);
            } else {
                node.take_gait(&gaits);
            }
            if let Some(utime) = node.take_frame(&clouds, &depths) {
                node.process(utime);
            }
            {
                let mut g = lock(&shared);
                g.loop_alive = Instant::now();
                let same = match (&g.current, &node.current) {
                    (Some(a), Some(b)) => Arc::ptr_eq(a, b),
                    (a, b) => a.is_none() && b.is_none(),
                };
                if !same {
                    g.current.clone_from(&node.current);
                }
            }
            if Instant::now() >= next_beat {
                node.check_incomplete();
                let mut s = std::mem::take(&mut node.kept.status_msg);
                node.status_into(&[&clouds, &depths, &gaits], &mut s);
                node.publish(&ch.planner_status_channel, &s);
                node.kept.status_msg = s;
                next_beat = Instant::now() + heartbeat;
            }
        }
        done.store(true, Ordering::Relaxed);
    });
    Ok(())
}
