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
//! A gait state in single support (`double_support` false) defers the next step. Without
//! any gait state the configuration's defaults are used and the status says so. Frames
//! older than `stale_after_s` and undecodable or invalid messages are counted and skipped.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lcm_transport::{Doorbell, Lcm, Received, SubscribeOptions, Subscription, escape, now_utime};
use lcm_types::exo::{DepthImageT, GaitStateT, JointTrajectoryT, PlannerStatusT, PointCloudT};
use perception::{PointCloud, analyze};
use planner_api::SwingPlanner;

use crate::config::Config;
use crate::messages;
use crate::pipeline::{GaitState, Step, plan_step};

/// Counters of the heartbeat.
#[derive(Debug, Clone, Default)]
struct Counters {
    received: i64,
    planned: i64,
    stale: i64,
    steps: i64,
    malformed: i64,
    last_error: String,
}

struct Node<'a> {
    config: &'a Config,
    lcm: &'a Lcm,
    planner: &'a dyn SwingPlanner,
    gait: Option<(GaitState, bool)>,
    current: Option<JointTrajectoryT>,
    step_end_utime: i64,
    counters: Counters,
    degraded: bool,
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
        match m
            .decode::<GaitStateT>()
            .map_err(anyhow::Error::from)
            .and_then(|g| {
                let double = g.double_support;
                messages::gait_from_msg(&g).map(|s| (s, double))
            }) {
            Ok(g) => self.gait = Some(g),
            Err(e) => self.fail(&format!("gait state on {}", m.channel), &e),
        }
    }

    /// The newest frame of either input, decoded to a cloud.
    fn take_frame(&mut self, clouds: &Subscription, depths: &Subscription) -> Option<(i64, PointCloud)> {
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
        let decoded = if is_cloud {
            m.decode::<PointCloudT>()
                .map_err(anyhow::Error::from)
                .and_then(|p| {
                    let utime = p.utime;
                    messages::cloud_from_msg(p).map(|c| (utime, c))
                })
        } else {
            m.decode::<DepthImageT>()
                .map_err(anyhow::Error::from)
                .and_then(|p| messages::cloud_from_depth(&p).map(|c| (p.utime, c)))
        };
        match decoded {
            Ok((utime, cloud)) => {
                self.counters.received += 1;
                let age_s = (now_utime() - utime) as f64 * 1e-6;
                if age_s > self.config.node.stale_after_s {
                    self.counters.stale += 1;
                    return None;
                }
                Some((utime, cloud))
            }
            Err(e) => {
                self.fail(&format!("frame on {}", m.channel), &e);
                None
            }
        }
    }

    fn process(&mut self, utime: i64, cloud: &PointCloud) {
        let c = self.config;
        let analysis = match analyze(cloud, &c.exo, &c.perception) {
            Ok(a) => a,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("perception: {e}");
                return;
            }
        };
        self.counters.planned += 1;
        self.publish(
            &c.lcm.footholds_channel,
            &messages::analysis_to_msg(&analysis, utime),
        );
        let now = now_utime();
        let ready = self.gait.is_none_or(|(_, double)| double);
        if now < self.step_end_utime || !ready {
            return;
        }
        let gait = self.gait.map_or(
            GaitState {
                swing: c.node.default_swing,
                support_heel_y_m: c.node.default_support_heel_y_m,
                goal_y_m: None,
            },
            |(g, _)| g,
        );
        let step = match plan_step(&analysis, &gait, c.pipeline(), self.planner) {
            Ok((step, _)) => step,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("planning: {e:#}");
                return;
            }
        };
        self.degraded = false;
        self.publish(
            &c.lcm.swing_plan_channel,
            &messages::step_to_plan_msg(&step, self.planner.name(), utime),
        );
        if let Step::Planned(safe) = &step {
            let kinematics = safe.kinematics();
            let start = now + (c.node.trajectory_lead_s * 1e6) as i64;
            let t = messages::trajectory_to_msg(&kinematics.joints, start);
            let duration = kinematics.joints.t_s.last().copied().unwrap_or(0.0);
            self.step_end_utime = start + (duration * 1e6) as i64;
            self.counters.steps += 1;
            self.publish(&c.lcm.joint_trajectory_channel, &t);
            self.current = Some(t);
        } else {
            self.counters.last_error = match &step {
                Step::Blocked { verdict } => format!("step not planned: swing track {verdict}"),
                Step::Infeasible { error, .. } => format!("step infeasible: {error}"),
                Step::Planned(_) => String::new(),
            };
        }
    }

    fn status(&self, subs: &[&Subscription]) -> PlannerStatusT {
        let k = &self.counters;
        PlannerStatusT {
            utime: now_utime(),
            state: if k.planned == 0 {
                PlannerStatusT::IDLE
            } else if self.degraded || self.gait.is_none() {
                PlannerStatusT::DEGRADED
            } else {
                PlannerStatusT::RUNNING
            },
            using_default_gait: self.gait.is_none(),
            frames_received: k.received,
            frames_planned: k.planned,
            frames_dropped: subs[..2].iter().map(|s| s.dropped() as i64).sum(),
            frames_stale: k.stale,
            steps_planned: k.steps,
            messages_malformed: k.malformed + self.lcm.stats().udpm.malformed as i64,
            last_error: if self.gait.is_none() && k.last_error.is_empty() {
                "no gait state received: using the [node] defaults".to_owned()
            } else {
                k.last_error.clone()
            },
        }
    }
}

/// The trajectory the repeater thread sends, and the planning loop's last sign of life.
struct Repeat {
    current: Option<JointTrajectoryT>,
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
    lcm.start()?;
    let mut node = Node {
        config,
        lcm,
        planner,
        gait: None,
        current: None,
        step_end_utime: i64::MIN,
        counters: Counters::default(),
        degraded: false,
    };
    eprintln!(
        "exoplan node: backend {}, frames on {} / {}, gait on {}",
        planner.name(),
        ch.point_cloud_channel,
        ch.depth_image_channel,
        ch.gait_state_channel
    );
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
                    && let Err(e) = lcm.publish_message(&ch.joint_trajectory_channel, &t)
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
            node.take_gait(&gaits);
            if let Some((utime, cloud)) = node.take_frame(&clouds, &depths) {
                node.process(utime, &cloud);
            }
            {
                let mut g = lock(&shared);
                g.loop_alive = Instant::now();
                if g.current != node.current {
                    g.current.clone_from(&node.current);
                }
            }
            if Instant::now() >= next_beat {
                let s = node.status(&[&clouds, &depths, &gaits]);
                node.publish(&ch.planner_status_channel, &s);
                next_beat = Instant::now() + heartbeat;
            }
        }
        done.store(true, Ordering::Relaxed);
    });
    Ok(())
}

#[cfg(test)]
mod tests;
