//! The node's steady state allocates nothing per frame (dhat's counting allocator, every
//! thread counted): from the message published over `memq://` to the footholds it
//! publishes, through decoding, perception, the self-filter and the terrain memory, with
//! the trajectory repeated and the heartbeat going out meanwhile. Each case first has the
//! node plan a long step (planning allocates; it happens once a step), then counts frames
//! that arrive while the step is under way. Each frame's count runs from the footholds of
//! the frame before to its own: the end of the frame before (its fusion into the map, its
//! buffers handed back) falls into it.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use exoplan::config::{Config, GaitSource};
use lcm_transport::recycle::KEPT_BUFFERS;
use lcm_transport::{Lcm, SubscribeOptions, Subscription, escape, now_utime};
use lcm_types::exo::{FootholdAnalysisT, GaitStateT, JointStatusT, PlannerStatusT};
use perception::io::DepthImage;
use planner_api::kinematics::JOINT_NAMES;
use robot::camera::Frame;
use world::Scenario;
use world::synth::Preset;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

/// Every wait ends by this deadline, with a message.
const DEADLINE: Duration = Duration::from_secs(120);

/// Frames after the step's start before counting: buffers grow on the first ones.
const WARM_FRAMES: usize = 3;

/// Frames counted.
const COUNTED_FRAMES: usize = 5;

/// The test's step (s): every frame here arrives while it is under way.
const STEP_S: f64 = 30.0;

fn config(source: GaitSource) -> Config {
    let mut c = Config::default();
    c.exo = c
        .exo
        .with(|s| {
            s.step_duration_s = STEP_S;
            s.max_step_duration_s = STEP_S;
        })
        .unwrap();
    c.node = c
        .node
        .with(|s| {
            s.trajectory_lead_s = 0.5;
            s.trajectory_repeat_hz = 20.0;
            s.status_rate_hz = 20.0;
            s.stale_after_s = 30.0;
        })
        .unwrap();
    c.gait = c.gait.with(|s| s.source = source).unwrap();
    c.perception = c
        .perception
        .with(|s| s.pixel_pitch_rad = Preset::D455Small.intrinsics().pixel_pitch_rad())
        .unwrap();
    c
}

/// The thesis's view (a) from the small D455, as a cloud or as a depth image.
fn frame(depth: bool) -> Frame {
    let mut s = Scenario::from_toml(include_str!("../scenarios/thesis-a.toml"), "thesis-a").unwrap();
    s.camera.preset = Preset::D455Small;
    let cloud = s.render().cloud;
    match depth {
        false => Frame::cloud(&cloud, "camera"),
        true => {
            let k = Preset::D455Small.intrinsics();
            Frame::depth(&DepthImage::from_cloud(&cloud, &k), &k, "camera").unwrap()
        }
    }
}

/// Standing on straight legs.
fn standing() -> JointStatusT {
    let n = JOINT_NAMES.len();
    JointStatusT {
        num_joints: n as i32,
        joint_names: JOINT_NAMES.iter().map(|s| (*s).to_owned()).collect(),
        q: vec![0.0; n],
        qd: vec![0.0; n],
        tau_nm: vec![0.0; n],
        tracking_error_rad: vec![0.0; n],
        ..JointStatusT::default()
    }
}

/// Feeds the node one frame stamped now (with a gait state in double support, or the
/// standing joints) and waits for its footholds, decoded into `kept`.
struct Feeder<'a> {
    lcm: &'a Lcm,
    c: &'a Config,
    frame: Frame,
    gait: GaitStateT,
    joints: JointStatusT,
    footholds: Subscription,
    kept: FootholdAnalysisT,
    status: Subscription,
}

impl Feeder<'_> {
    /// Publishes the frame (again every [`RESEND`], as the node may not listen yet) until
    /// its footholds come back; returns how many times it was sent.
    fn feed(&mut self) -> usize {
        let start = Instant::now();
        for sent in 1.. {
            if start.elapsed() > DEADLINE {
                let s = self.status.latest().map(|m| m.decode::<PlannerStatusT>());
                panic!("no footholds for the frame by the deadline; the node's status: {s:?}");
            }
            let now = self.publish();
            let asked = Instant::now();
            while asked.elapsed() < RESEND {
                if let Some(m) = self.footholds.recv_timeout(Duration::from_millis(50)) {
                    m.decode_into(&mut self.kept).unwrap();
                    if self.kept.utime == now {
                        return sent;
                    }
                }
            }
        }
        unreachable!("the loop returns or fails at the deadline")
    }

    /// Publishes the gait state or the joints, then the frame, stamped now; returns the
    /// stamp.
    fn publish(&mut self) -> i64 {
        let (c, now) = (&self.c.lcm, now_utime());
        match self.c.gait.source {
            GaitSource::Lcm => {
                self.gait.utime = now;
                self.lcm
                    .publish_message(&c.gait_state_channel, &self.gait)
                    .unwrap();
            }
            GaitSource::Internal => {
                self.joints.utime = now;
                self.lcm
                    .publish_message(&c.joint_status_channel, &self.joints)
                    .unwrap();
            }
        }
        match &mut self.frame {
            Frame::Cloud(m) => {
                m.utime = now;
                self.lcm.publish_message(&c.point_cloud_channel, m).unwrap();
            }
            Frame::Depth(m) => {
                m.utime = now;
                self.lcm.publish_message(&c.depth_image_channel, m).unwrap();
            }
        }
        now
    }
}

/// How long a frame's footholds are waited for before it is sent again.
const RESEND: Duration = Duration::from_secs(2);

/// Frames sent again allowed before the test gives up.
const RESENT_FRAMES: usize = 10;

struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Runs the node with `c` on `frame`s: feeds frames until it has planned a step, then
/// returns the heap blocks allocated during each counted frame.
fn blocks_per_frame(c: &Config, frame: Frame) -> [u64; COUNTED_FRAMES] {
    let lcm = Lcm::new("memq://").unwrap();
    let planner = exoplan::Registry::with_builtins().build(&c.planner).unwrap();
    let stop = AtomicBool::new(false);
    let mut gait = exoplan::messages::gait_to_msg(
        &exoplan::pipeline::GaitState {
            swing: c.node.default_swing,
            support_heel_y_m: c.node.default_support_heel_y_m,
            goal_y_m: None,
        },
        0,
    );
    gait.double_support = true;
    let mut feeder = Feeder {
        lcm: &lcm,
        c,
        frame,
        gait,
        joints: standing(),
        footholds: lcm
            .subscribe(&escape(&c.lcm.footholds_channel), SubscribeOptions::latest())
            .unwrap(),
        kept: FootholdAnalysisT::default(),
        status: lcm
            .subscribe(&escape(&c.lcm.planner_status_channel), SubscribeOptions::latest())
            .unwrap(),
    };
    let trajectories = lcm
        .subscribe(
            &escape(&c.lcm.joint_trajectory_channel),
            SubscribeOptions::latest(),
        )
        .unwrap();
    std::thread::scope(|scope| {
        scope.spawn(|| robot::node::run_until(c, &lcm, planner.as_ref(), &|| stop.load(Ordering::Relaxed)));
        let _stop_on_exit = StopOnDrop(&stop);
        let start = Instant::now();
        while trajectories.try_recv().is_none() {
            assert!(
                start.elapsed() < DEADLINE,
                "the node planned no step by the deadline"
            );
            feeder.feed();
        }
        // Nobody holds the repeated trajectory from now on.
        drop(trajectories);
        // Two kinds of frame are not the steady state; they are not counted, and another is
        // fed. A frame sent twice (the node slower than RESEND) leaves two in flight. And
        // the transport's pool of message buffers grows (a buffer and its `Arc`) whenever
        // more messages than ever before are held at once, as when the heartbeat goes out
        // while the last status, the frame's footholds and the next gait state are unread.
        // That happens at most `KEPT_BUFFERS` times; a buffer made and not kept is counted.
        // The pool's size is read on both sides of the heap's count: a buffer is made and
        // kept under the pool's lock, so any growth whose blocks a frame counts shows.
        let pool = || lcm.kept_buffers().unwrap();
        let boundary = || {
            let early = pool();
            let blocks = dhat::HeapStats::get().total_blocks;
            (early, blocks, pool())
        };
        let (mut per_frame, mut counted, mut resent, mut grown) = ([0; COUNTED_FRAMES], 0, 0, 0);
        let (mut kept, mut before, _) = boundary();
        for k in 0.. {
            if counted == COUNTED_FRAMES {
                break;
            }
            assert!(resent <= RESENT_FRAMES, "{resent} frames had to be sent again");
            assert!(grown <= KEPT_BUFFERS, "the pool grew in {grown} frames");
            let sent = feeder.feed();
            let (early, after, late) = boundary();
            if sent > 1 {
                resent += 1;
            } else if late != kept {
                grown += 1;
            } else if k >= WARM_FRAMES {
                per_frame[counted] = after - before;
                counted += 1;
            }
            (kept, before) = (early, after);
        }
        println!("frames not counted: {resent} sent again, {grown} in which the pool grew");
        assert!(
            feeder.kept.num_obstacles > 0,
            "the frame's obstacles were clustered and published"
        );
        per_frame
    })
}

#[test]
fn the_node_allocates_nothing_per_frame_in_the_steady_state() {
    let _profiler = dhat::Profiler::builder().testing().build();
    // A gait state machine's node on point clouds.
    let lcm_gait = config(GaitSource::Lcm);
    let got = blocks_per_frame(&lcm_gait, frame(false));
    assert_eq!(
        got, [0; COUNTED_FRAMES],
        "gait over LCM, point clouds: allocations per frame"
    );
    // The internal gait on depth images: the self-filter removes the legs, and every frame
    // goes into the terrain memory.
    let mut internal = config(GaitSource::Internal);
    internal.memory = internal
        .memory
        .with(|s| {
            s.enabled = true;
            s.legs = true;
        })
        .unwrap();
    let got = blocks_per_frame(&internal, frame(true));
    assert_eq!(
        got, [0; COUNTED_FRAMES],
        "internal gait, depth images: allocations per frame"
    );
}
