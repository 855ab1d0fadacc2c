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

use lcm_transport::{Doorbell, Lcm, SubscribeOptions, escape, now_utime};
use lcm_types::exo::{
    DepthImageT, FootholdAnalysisT, GaitStateT, JointStatusT, JointTrajectoryT, PlannerStatusT, PointCloudT,
};
use perception::PointCloud;
use planner_api::SwingPlanner;
use planner_api::kinematics::LegGeometry;

use gait::view::View;
use gait::{GaitSource, GaitState};

use crate::config::Config;
use sequencer::Sequencer;

mod heartbeat;
mod inputs;
pub mod sequencer;
mod steps;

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
    pub(super) fn fail(&mut self, what: &str, e: &dyn std::fmt::Display) {
        self.counters.malformed += 1;
        self.counters.last_error = format!("{what}: {e}");
        if (self.counters.malformed as u64).is_power_of_two() {
            eprintln!(
                "exoplan node: {} ({} so far)",
                self.counters.last_error, self.counters.malformed
            );
        }
    }

    pub(super) fn publish<M: lcm_types::Message>(&mut self, channel: &str, m: &M) {
        if let Err(e) = self.lcm.publish_message(channel, m) {
            self.counters.last_error = format!("publishing on {channel}: {e}");
            eprintln!("exoplan node: {}", self.counters.last_error);
        }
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
        // A lab's gait state machine keeps no odometry: no map to fuse into.
        view: View::new(&config.memory.with(|m| m.enabled &= internal)?),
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
