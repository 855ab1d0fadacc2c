//! End to end over udpm, camera -> node -> pid as separate `exoplan` processes, each test
//! inside its own network namespace (`unshare -n`, loopback multicast; no packet leaves).
//! The processes find the bus through `LCM_DEFAULT_URL`. Waits are bounded and generous;
//! what is asserted is physics and safety, never timing luck.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use exoplan::config::Config;
use exoplan::pipeline::{self, GaitState, Step};
use lcm_transport::official::{INNER_TEST_TIMEOUT, Peer, Toolkit, assert_in_netns, run_inner_test_within};
use lcm_transport::{Lcm, SubscribeOptions, now_utime};
use lcm_types::Message;
use lcm_types::exo::{JointStatusT, JointTrajectoryT, PlannerStatusT};
use nalgebra::Vector2;
use planner_api::kinematics::{LegGeometry, LegPose, Side, fk};
use planner_api::referee::leg_clearance;
use world::Scenario;

const URL: &str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";
/// liblcm's default URL: no receive buffer asked for.
const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";
const WAIT: Duration = Duration::from_secs(90);
/// RMS tracking bound (rad): 0.01 rad on a 0.9 m leg moves the sole by at most 9 mm,
/// less than the 1 cm the planner's enlarged profile keeps from every obstacle face.
const RMS_BOUND_RAD: f64 = 0.01;

fn toolkit() -> &'static Toolkit {
    static T: OnceLock<Toolkit> = OnceLock::new();
    T.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("lcm-official");
        Toolkit::ensure(&dir, &Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm-types/lcm")).unwrap()
    })
}

/// One end-to-end test at a time: each runs three processes and a 30 Hz, 5 MB camera.
fn outer(inner: &str) {
    outer_within(inner, INNER_TEST_TIMEOUT);
}

/// [`outer`], the inner test killed after `timeout`.
fn outer_within(inner: &str, timeout: Duration) {
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = ONE.lock().unwrap_or_else(|p| p.into_inner());
    let env: Vec<(&str, PathBuf)> = toolkit().env().into_iter().collect();
    run_inner_test_within(inner, &env, timeout);
}

/// The soak's length (s): `EXO_SOAK_S`, 600 by default.
fn soak_s() -> u64 {
    std::env::var("EXO_SOAK_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600)
}

fn scenario_path(name: &str) -> String {
    format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// The configuration of every process here: the default, except that a step starts 1 s
/// after it is planned, so the simulated legs (which start straight) reach the first
/// step's lift-off pose and settle before it.
/// The camera's `--gait` stands in for a lab's gait state machine (`[gait] source = "lcm"`).
const TEST_CONFIG: &str = "[node]\ntrajectory_lead_s = 1.0\n[gait]\nsource = \"lcm\"\n";

/// A point cloud over LCM does not carry its camera's pixel pitch: the node is told the
/// rendering camera's (the D455 preset's), as a lab sets its own, so that it runs the
/// density test as the in-process pipeline does on the rendered cloud.
fn with_pixel_pitch(config: &str) -> String {
    let pitch = world::synth::Preset::D455.intrinsics().pixel_pitch_rad();
    format!("{config}[perception]\npixel_pitch_rad = {pitch}\n")
}

/// The step tests' controller waits 2 s for a repeat before it holds: a watchdog fault
/// during their step then means the node stopped repeating, not that two busy cores
/// delayed a datagram. (The watchdog test keeps the default 0.2 s.)
const STEP_TEST_CONFIG: &str =
    "[node]\ntrajectory_lead_s = 1.0\n[pid]\nwatchdog_s = 2.0\n[gait]\nsource = \"lcm\"\n";

/// The lowest joint-status rate the step tests accept, as a share of the configured one:
/// generous, so only a controller that stops publishing fails it.
const MIN_STATUS_RATE_SHARE: f64 = 0.25;

fn config_file(text: &str) -> PathBuf {
    let text = with_pixel_pitch(text);
    let p = std::env::temp_dir().join(format!(
        "exo-e2e-config-{}-{}.toml",
        std::process::id(),
        text.len()
    ));
    // Tests run in parallel and share the file: each writes its own and renames it into
    // place, so a peer never reads a half-written configuration.
    static WRITES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = p.with_extension(format!("{n}.tmp"));
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, &p).unwrap();
    p
}

fn exoplan(args: &[&str]) -> Peer {
    exoplan_env(args, &[])
}

fn exoplan_env(args: &[&str], env: &[(&str, &str)]) -> Peer {
    exoplan_with(TEST_CONFIG, args, env)
}

fn exoplan_with(config: &'static str, args: &[&str], env: &[(&str, &str)]) -> Peer {
    Peer(
        Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(args)
            .arg("--config")
            .arg(config_file(config))
            .env("LCM_DEFAULT_URL", URL)
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn camera(scenario: &str) -> Peer {
    exoplan_with(
        STEP_TEST_CONFIG,
        &[
            "camera",
            "--scenario",
            &scenario_path(scenario),
            "--gait",
            "--rate-hz",
            "30",
        ],
        &[],
    )
}

fn alive(p: &mut Peer) -> bool {
    p.0.try_wait().unwrap().is_none()
}

fn collect<M: lcm_types::Message>(sub: &lcm_transport::Subscription, until_utime: i64) -> Vec<M> {
    let mut out = Vec::new();
    while now_utime() < until_utime {
        if let Some(m) = sub.recv_timeout(Duration::from_millis(100)) {
            out.push(m.decode::<M>().unwrap());
        }
    }
    out
}

fn first<M: lcm_types::Message>(sub: &lcm_transport::Subscription, what: &str) -> M {
    let deadline = Instant::now() + WAIT;
    loop {
        assert!(Instant::now() < deadline, "no {what} within {WAIT:?}");
        if let Some(m) = sub.recv_timeout(Duration::from_millis(200)) {
            return m.decode::<M>().unwrap();
        }
    }
}

fn many() -> SubscribeOptions {
    SubscribeOptions {
        capacity: 100_000,
        ..SubscribeOptions::default()
    }
}

/// The step the node must have planned, computed here with the same configuration.
fn expected(
    scenario: Option<&str>,
    cloud_gait: GaitState,
) -> (pipeline::PipelineOutput, perception::PointCloud) {
    let config = Config::default();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let (cloud, gait) = match scenario {
        Some(name) => {
            let s = Scenario::load(Path::new(&scenario_path(name))).unwrap();
            let g = GaitState::from(&s.walker);
            (s.render().cloud, g)
        }
        None => (
            Scenario::load(Path::new(&scenario_path("thesis-a")))
                .unwrap()
                .render()
                .cloud,
            cloud_gait,
        ),
    };
    (
        pipeline::run(&cloud, &gait, config.pipeline(), planner.as_ref()).unwrap(),
        cloud,
    )
}

/// The true height profile of a scenario's track (`"left"` or `"right"`): its boxes whose
/// footprint reaches into the track, at 1 mm bins.
fn true_profile(name: &str, side: Side) -> planner_api::HeightProfile {
    let s = Scenario::load(Path::new(&scenario_path(name))).unwrap();
    // The walk's referee's world: the same boxes per track.
    let world = world::referee::World::new(&s, &Config::default().exo);
    match world.profile(side).unwrap() {
        Some(p) => p,
        None => {
            assert_eq!(name, "thesis-c", "{name}: no true box on the {side} track");
            planner_api::HeightProfile::empty(0.001).unwrap()
        }
    }
}

fn step_end(t: &JointTrajectoryT) -> i64 {
    t.utime + (t.t_s[t.t_s.len() - 1] * 1e6) as i64
}

/// The node's trajectory `t` is the step the in-process pipeline planned (`out`): the node
/// ran the same pipeline on the frame it received over LCM.
fn assert_planned_as_in_process<'a>(
    name: &str,
    t: &JointTrajectoryT,
    out: &'a pipeline::PipelineOutput,
) -> &'a planner_api::safe_step::SafeStep {
    let Step::Planned(step) = &out.step else {
        panic!("{name}: the step must be planned")
    };
    let kinematics = step.kinematics();
    assert_eq!(t.joint_names, kinematics.joints.names, "{name}: joints");
    assert_eq!(t.q.len(), kinematics.joints.q_rad.len(), "{name}: samples");
    for (a, b) in t.q.iter().zip(&kinematics.joints.q_rad) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() < 1e-9,
                "{name}: node's trajectory differs: {a:?} vs {b:?}"
            );
        }
    }
    step
}

fn step_over(name: &str) {
    let lcm = Lcm::new(URL).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let status = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    let _pid = exoplan_with(STEP_TEST_CONFIG, &["pid"], &[]);
    let _node = exoplan_with(STEP_TEST_CONFIG, &["node"], &[]);
    let _camera = camera(name);
    let t: JointTrajectoryT = first(&trajs, "joint trajectory");
    assert!(
        step_end(&t) - now_utime() < 60_000_000,
        "{name}: a step ending over a minute from now"
    );
    while status.try_recv().is_some() {}
    let statuses: Vec<JointStatusT> = collect(&status, step_end(&t) + 200_000);
    let (out, _) = expected(
        Some(name),
        GaitState {
            swing: Side::Right,
            support_heel_y_m: 0.0,
            goal_y_m: None,
        },
    );
    let step = assert_planned_as_in_process(name, &t, &out);
    let (kinematics, report) = (step.kinematics(), step.report());
    let side = kinematics.swing_side;
    let column = |s: &JointStatusT, joint: &str| {
        let k = s
            .joint_names
            .iter()
            .position(|n| *n == format!("{side}_{joint}"))
            .unwrap_or_else(|| panic!("{name}: no {side}_{joint} in the status"));
        s.q[k]
    };
    let geom = LegGeometry::from(&Config::default().exo);
    let during: Vec<&JointStatusT> = statuses
        .iter()
        .filter(|s| s.utime >= t.utime && s.utime <= step_end(&t))
        .collect();
    // The statuses over the whole collection: stamped in order, at the configured rate
    // (generously), so the step is seen throughout.
    assert!(
        statuses.windows(2).all(|w| w[1].utime > w[0].utime),
        "{name}: statuses out of order"
    );
    let rate_hz = Config::default().pid.status_rate_hz;
    let span_s = (statuses.last().unwrap().utime - statuses[0].utime) as f64 * 1e-6;
    let step_s = (step_end(&t) - t.utime) as f64 * 1e-6;
    assert!(
        statuses.len() as f64 >= MIN_STATUS_RATE_SHARE * rate_hz * span_s
            && during.len() as f64 >= MIN_STATUS_RATE_SHARE * rate_hz * step_s,
        "{name}: {} statuses over {span_s:.2} s, {} during the {step_s:.2} s step, at {rate_hz} Hz",
        statuses.len(),
        during.len()
    );
    let poses: Vec<(f64, LegPose)> = during
        .iter()
        .map(|s| {
            let ts = (s.utime - t.utime) as f64 * 1e-6;
            let (y, z) = kinematics.hip.eval(ts);
            let q = [column(s, "hip"), column(s, "knee"), column(s, "ankle")];
            (ts, fk(&geom, Vector2::new(y.pos, z.pos), q))
        })
        .collect();
    // Judged against the scenario's true boxes on each leg's track, not what perception
    // made of them: an underestimated box must fail this test.
    let measured = leg_clearance(poses.iter().map(|(t, p)| (*t, p)), &true_profile(name, side));
    let squares: Vec<f64> = during
        .iter()
        .flat_map(|s| s.tracking_error_rad.iter().map(|e| e * e))
        .collect();
    let rms = (squares.iter().sum::<f64>() / squares.len() as f64).sqrt();
    let worst = during
        .iter()
        .flat_map(|s| s.tracking_error_rad.iter().copied())
        .fold(0.0_f64, |m, e| m.max(e.abs()));
    println!(
        "FIGURE {name}: {} statuses in the step; tracking RMS {:.4} rad ({:.3}°), max {:.4} rad; leg clearance measured {:.1} mm, planned {:.1} mm; faults {:#x}",
        during.len(),
        rms,
        rms.to_degrees(),
        worst,
        measured.min_distance_m.unwrap() * 1e3,
        report.swing_leg.min_distance_m.unwrap() * 1e3,
        during.iter().fold(0, |f, s| f | s.fault_flags)
    );
    assert!(
        measured.min_distance_m.unwrap() >= 0.0,
        "{name}: measured leg hits the obstacle: {measured:?}"
    );
    // The measured swing sole stays out of the floor (level ankle), up to tracking error.
    let floor = planner_api::referee::floor_clearance(poses.iter().map(|(t, p)| (*t, p))).unwrap();
    assert!(
        floor.0 > -0.01,
        "{name}: the measured sole goes {:.1} mm into the floor",
        -floor.0 * 1e3
    );
    // The controller accepted every trajectory the node sent (none rejected).
    let last = statuses.last().expect("statuses");
    assert_eq!(last.commands_rejected, 0, "{name}: the pid rejected a trajectory");
    assert!(last.trajectories_received > 0);
    assert!(rms < RMS_BOUND_RAD, "{name}: RMS tracking error {rms} rad");
    assert!(
        during.iter().all(|s| s.fault_flags == 0),
        "{name}: faults during the step"
    );
}

#[test]
fn thesis_a_camera_node_pid() {
    outer("inner_thesis_a");
}

#[test]
#[ignore = "runs inside the network namespace made by thesis_a_camera_node_pid"]
fn inner_thesis_a() {
    assert_in_netns();
    step_over("thesis-a");
}

#[test]
fn thesis_e_camera_node_pid() {
    outer("inner_thesis_e");
}

#[test]
#[ignore = "runs inside the network namespace made by thesis_e_camera_node_pid"]
fn inner_thesis_e() {
    assert_in_netns();
    step_over("thesis-e");
}

/// Thesis (b) and (f) come close to (f: exceed) the 6 rad/s rate limit in a 1 s swing: the
/// node publishes them within it (f stretched in time), and the controller accepts and
/// follows them.
#[test]
fn thesis_b_camera_node_pid() {
    outer("inner_thesis_b");
}

#[test]
#[ignore = "runs inside the network namespace made by thesis_b_camera_node_pid"]
fn inner_thesis_b() {
    assert_in_netns();
    step_over("thesis-b");
}

#[test]
fn thesis_f_camera_node_pid() {
    outer("inner_thesis_f");
}

#[test]
#[ignore = "runs inside the network namespace made by thesis_f_camera_node_pid"]
fn inner_thesis_f() {
    assert_in_netns();
    step_over("thesis-f");
}

#[test]
fn killing_the_node_mid_step_leaves_the_pid_holding() {
    outer("inner_watchdog");
}

#[test]
#[ignore = "runs inside the network namespace made by killing_the_node_mid_step_leaves_the_pid_holding"]
fn inner_watchdog() {
    assert_in_netns();
    let lcm = Lcm::new(URL).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let status = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    let mut pid = exoplan(&["pid"]);
    let node = exoplan(&["node"]);
    let _camera = camera("thesis-a");
    let t: JointTrajectoryT = first(&trajs, "joint trajectory");
    while now_utime() < t.utime + 500_000 {
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(node); // SIGKILL, mid-swing
    let killed = now_utime();
    while status.try_recv().is_some() {}
    // Statuses until 2 s after the first watchdog fault (bounded by WAIT).
    let deadline = Instant::now() + WAIT;
    let mut after: Vec<JointStatusT> = Vec::new();
    let fault_at = loop {
        assert!(
            Instant::now() < deadline,
            "no watchdog fault within {WAIT:?} of the node's death"
        );
        if let Some(m) = status.recv_timeout(Duration::from_millis(100)) {
            let s: JointStatusT = m.decode().unwrap();
            let fault = s.fault_flags & JointStatusT::FAULT_WATCHDOG != 0;
            let utime = s.utime;
            after.push(s);
            if fault {
                break utime;
            }
        }
    };
    after.extend(collect::<JointStatusT>(&status, fault_at + 2_000_000));
    assert!(alive(&mut pid), "the pid died with the node");
    let fault = after
        .iter()
        .find(|s| s.fault_flags & JointStatusT::FAULT_WATCHDOG != 0)
        .unwrap();
    let reaction_s = (fault.utime - killed) as f64 * 1e-6;
    let late: Vec<&JointStatusT> = after
        .iter()
        .filter(|s| s.utime > fault.utime + 1_000_000)
        .collect();
    // A second of hold, at the configured status rate (generously).
    let rate_hz = Config::default().pid.status_rate_hz;
    assert!(
        late.len() as f64 >= MIN_STATUS_RATE_SHARE * rate_hz * 0.9,
        "only {} statuses in the second after the hold settled",
        late.len()
    );
    assert!(
        late.iter()
            .all(|s| s.fault_flags & JointStatusT::FAULT_WATCHDOG != 0)
    );
    let spread = (0..late[0].q.len())
        .map(|j| {
            let (lo, hi) = late.iter().fold((f64::MAX, f64::MIN), |(lo, hi), s| {
                (lo.min(s.q[j]), hi.max(s.q[j]))
            });
            hi - lo
        })
        .fold(0.0_f64, f64::max);
    let rate = late
        .iter()
        .flat_map(|s| s.qd.iter().copied())
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    let drift = (0..late[0].q.len())
        .map(|j| (late[0].q[j] - fault.q[j]).abs())
        .fold(0.0_f64, f64::max);
    println!(
        "FIGURE watchdog: fault {:.0} ms after the kill (timeout 200 ms); from 1 s after it: position spread {:.2e} rad, max rate {:.2e} rad/s; settling from the fault pose {:.4} rad",
        reaction_s * 1e3,
        spread,
        rate,
        drift
    );
    // The watchdog is 0.2 s; the bound leaves a second for a busy machine.
    let watchdog_s = Config::default().pid.watchdog_s;
    assert!(
        reaction_s < watchdog_s + 1.0,
        "watchdog reacted after {reaction_s} s (timeout {watchdog_s} s)"
    );
    assert!(
        spread < 1e-3 && rate < 1e-2,
        "the legs still move: spread {spread}, rate {rate}"
    );
    assert!(
        drift < 0.1,
        "the hold moved {drift} rad from where the fault found the legs"
    );
}

#[test]
fn garbage_on_every_channel_is_counted_and_survived() {
    outer("inner_garbage");
}

#[test]
#[ignore = "runs inside the network namespace made by garbage_on_every_channel_is_counted_and_survived"]
fn inner_garbage() {
    assert_in_netns();
    use rand::{Rng, SeedableRng};
    let lcm = Lcm::new(URL).unwrap();
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    let status = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let mut pid = exoplan(&["pid"]);
    let mut node = exoplan(&["node"]);
    let raw = std::net::UdpSocket::bind("0.0.0.0:0").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let channels = [
        "EXO_POINT_CLOUD",
        "EXO_DEPTH_IMAGE",
        "EXO_GAIT_STATE",
        "EXO_JOINT_TRAJECTORY",
        "EXO_FOOTHOLDS",
        "EXO_SWING_PLAN",
        "EXO_JOINT_STATUS",
        "EXO_PLANNER_STATUS",
    ];
    let deadline = Instant::now() + WAIT;
    let (node_bad, pid_bad) = loop {
        assert!(Instant::now() < deadline, "the counters never rose");
        for ch in channels {
            // Framed as LCM with garbage inside, then not LCM at all.
            let len = rng.random_range(0..3000);
            let junk: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            lcm.publish(ch, &junk).unwrap();
            let mut d: Vec<u8> = (0..rng.random_range(0..200)).map(|_| rng.random()).collect();
            if rng.random_bool(0.5) && d.len() > 4 {
                d[..4].copy_from_slice(&0x4c43_3033u32.to_be_bytes()); // LC03 with a broken header
            }
            raw.send_to(&d, "239.255.76.67:7667").unwrap();
        }
        std::thread::sleep(Duration::from_millis(300));
        // The garbage reaches these subscriptions too: keep what decodes.
        let p = std::iter::from_fn(|| planner.try_recv())
            .filter_map(|m| m.decode::<PlannerStatusT>().ok())
            .last();
        let s = std::iter::from_fn(|| status.try_recv())
            .filter_map(|m| m.decode::<JointStatusT>().ok())
            .last();
        if let (Some(p), Some(s)) = (p, s)
            && p.messages_malformed > 0
            && s.messages_malformed > 0
        {
            break (p, s);
        }
    };
    assert!(alive(&mut node) && alive(&mut pid), "a process died of garbage");
    // A well-formed but stale frame (10 s old) is counted and skipped.
    let cloud = Scenario::load(Path::new(&scenario_path("thesis-a")))
        .unwrap()
        .render()
        .cloud;
    let stale = exoplan::messages::cloud_to_msg(&cloud, now_utime() - 10_000_000, "camera_optical");
    let deadline = Instant::now() + WAIT;
    let stale_count = loop {
        assert!(Instant::now() < deadline, "the stale frame was never counted");
        lcm.publish_message("EXO_POINT_CLOUD", &stale).unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let p = std::iter::from_fn(|| planner.try_recv())
            .filter_map(|m| m.decode::<PlannerStatusT>().ok())
            .last();
        if let Some(p) = p
            && p.frames_stale > 0
        {
            assert_eq!(p.frames_planned, 0, "a stale frame was planned");
            break p.frames_stale;
        }
    };
    // And both still work: a camera now gets a trajectory through them.
    while trajs.try_recv().is_some() {}
    let _camera = camera("thesis-a");
    let t: JointTrajectoryT = first(&trajs, "joint trajectory after the garbage");
    // The step planned from the camera's first frame alone, as in process: nothing of the
    // garbage or the stale frame reached the node's gait, memory or plan.
    let (out, _) = expected(
        Some("thesis-a"),
        GaitState {
            swing: Side::Right,
            support_heel_y_m: 0.0,
            goal_y_m: None,
        },
    );
    assert_planned_as_in_process("garbage", &t, &out);
    assert!(alive(&mut node) && alive(&mut pid));
    println!(
        "FIGURE garbage: node counted {} malformed ({}), {} stale; pid {} malformed, {} rejected; both alive and planning",
        node_bad.messages_malformed,
        node_bad.last_error,
        stale_count,
        pid_bad.messages_malformed,
        pid_bad.commands_rejected
    );
}

#[test]
fn python_peer_drives_the_node() {
    outer("inner_python_peer");
}

#[test]
#[ignore = "runs inside the network namespace made by python_peer_drives_the_node"]
fn inner_python_peer() {
    assert_in_netns();
    let tk = Toolkit::from_env().unwrap();
    let config = Config::default();
    let default_gait = GaitState {
        swing: config.node.default_swing,
        support_heel_y_m: config.node.default_support_heel_y_m,
        goal_y_m: None,
    };
    let (out, cloud) = expected(None, default_gait);
    let dir = std::env::temp_dir().join(format!("exo-e2e-py-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let raw = dir.join("cloud.f32");
    let bytes: Vec<u8> = cloud
        .points
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&raw, bytes).unwrap();
    // An 848×480 frame: 4.4 MB, 70 datagrams.
    let k = world::synth::Preset::D455.intrinsics();
    assert_eq!((k.width, k.height), (848, 480));
    let bytes = exoplan::messages::cloud_to_msg(&cloud, 0, "camera_optical")
        .encode()
        .unwrap()
        .len();
    assert!(bytes > 4_000_000, "the cloud is {bytes} bytes");
    let lcm = Lcm::new(URL).unwrap();
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    // liblcm's default URL, no receive buffer named: the node asks for its own.
    let _node = exoplan_env(&["node"], &[("LCM_DEFAULT_URL", DEFAULT_URL)]);
    let mut peer = tk
        .python(&format!(
            r#"
import array, time, lcm, exo
a = array.array("f")
with open({raw:?}, "rb") as f:
    a.frombytes(f.read())
m = exo.point_cloud_t()
m.frame_id = "camera_optical"
m.n = len(a) // 3
m.points = [a[i:i + 3].tolist() for i in range(0, len(a), 3)]
lc = lcm.LCM("{DEFAULT_URL}")
got = []
lc.subscribe("EXO_JOINT_TRAJECTORY", lambda ch, data: got.append(exo.joint_trajectory_t.decode(data)))
while not got:
    m.utime = int(time.time() * 1e6)
    lc.publish("EXO_POINT_CLOUD", m.encode())
    lc.handle_timeout(500)
t = got[0]
print(t.n, ",".join(t.joint_names), " ".join(repr(v) for v in t.q[0]))
"#,
            raw = raw.display().to_string()
        ))
        .unwrap();
    let line = peer
        .stdout_lines()
        .unwrap()
        .recv_timeout(WAIT)
        .unwrap_or_else(|_| panic!("the Python peer printed no trajectory within {WAIT:?}"));
    let mut parts = line.split(' ');
    assert_eq!(parts.next(), Some("101"));
    assert_eq!(
        parts.next(),
        Some("left_hip,left_knee,right_hip,right_knee,left_ankle,right_ankle")
    );
    let q0: Vec<f64> = parts.map(|v| v.parse().unwrap()).collect();
    let Step::Planned(step) = &out.step else {
        panic!("the default-gait step must be planned")
    };
    let kinematics = step.kinematics();
    assert_eq!(q0.len(), kinematics.joints.q_rad[0].len());
    for (a, b) in q0.iter().zip(&kinematics.joints.q_rad[0]) {
        assert!((a - b).abs() < 1e-9, "{q0:?} vs {:?}", kinematics.joints.q_rad[0]);
    }
    let s: PlannerStatusT = first(&planner, "planner status");
    assert!(
        s.using_default_gait,
        "the status must say the defaults are in use"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    println!(
        "FIGURE python peer: {bytes}-byte clouds over liblcm's default URL; trajectory of {} samples, first {q0:?}; status: {}; incomplete messages {}",
        101, s.last_error, s.messages_incomplete
    );
}

/// A kernel limit below what the node asks for is said on stderr, with the fix.
#[test]
fn a_capped_receive_buffer_is_reported() {
    outer("inner_capped_buffer");
}

#[test]
#[ignore = "runs inside the network namespace made by a_capped_receive_buffer_is_reported"]
fn inner_capped_buffer() {
    assert_in_netns();
    let max: usize = std::fs::read_to_string("/proc/sys/net/core/rmem_max")
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    // More than the kernel sets.
    let asked = max + 1;
    let url = format!("udpm://239.255.76.67:7667?ttl=0&recv_buf_size={asked}");
    let mut node = Peer(
        Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(["node", "--duration-s", "1", "--url", &url, "--config"])
            .arg(config_file(TEST_CONFIG))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let deadline = Instant::now() + WAIT;
    while node.0.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the node did not stop after 1 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut err = String::new();
    std::io::Read::read_to_string(&mut node.0.stderr.take().unwrap(), &mut err).unwrap();
    println!("FIGURE capped buffer: rmem_max {max}, asked {asked}: {err}");
    assert!(
        err.contains(&format!("set a {max}-byte receive buffer for the {asked} asked"))
            && err.contains("net.core.rmem_max"),
        "{err}"
    );
}

/// Resident memory of a process (kB), from /proc.
fn rss_kb(p: &Peer) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{}/status", p.0.id())).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// RSS of node, pid and camera (kB) at a time from the soak's start (s).
type RssSample = (u64, u64, u64, u64);

/// What a soak saw: the frames on the bus, the node's last heartbeat once the camera
/// stopped and the node had taken everything, and what the test counted itself.
struct Soak {
    secs: u64,
    /// Point clouds delivered to the test's own subscription.
    frames_on_bus: u64,
    /// Fragmented messages that never completed here (a lost datagram).
    incomplete_here: u64,
    node: PlannerStatusT,
    steps: usize,
    trajectory_messages: u64,
    statuses: u64,
    /// Joint statuses with faults, keyed by flags and by whether a trajectory had been
    /// received yet (the pid holds with the watchdog flag until its first command).
    faults: std::collections::BTreeMap<(i32, bool), u64>,
    rss: Vec<RssSample>,
}

impl Soak {
    /// No datagram lost, here or at the node: then every frame on the bus reached both.
    fn lossless(&self) -> bool {
        self.incomplete_here == 0 && self.node.messages_incomplete == 0
    }

    /// The frames and steps, for the figures.
    fn frames(&self) -> String {
        let p = &self.node;
        format!(
            "{} frames on the bus ({:.1} Hz); the node received {}, planned {}, dropped {} for newer ones, {} stale; {} malformed, {} incomplete at the node, {} here; {} steps ({} trajectory messages); {} joint statuses ({:.1} Hz), faults ((flags, after the first trajectory): count) {:?}",
            self.frames_on_bus,
            self.frames_on_bus as f64 / self.secs as f64,
            p.frames_received,
            p.frames_planned,
            p.frames_dropped,
            p.frames_stale,
            p.messages_malformed,
            p.messages_incomplete,
            self.incomplete_here,
            self.steps,
            self.trajectory_messages,
            self.statuses,
            self.statuses as f64 / self.secs as f64,
            self.faults
        )
    }

    /// Every frame on the bus planned, replaced by a newer one or skipped as stale, and
    /// steps planned from them; no fault while commanded. Holds only for a lossless run.
    fn assert_accounted(&self) {
        let p = &self.node;
        assert_eq!(p.messages_malformed, 0, "{}", self.frames());
        assert_eq!(
            (p.frames_planned + p.frames_dropped + p.frames_stale) as u64,
            self.frames_on_bus,
            "planned + dropped + stale is not the frames on the bus: {}",
            self.frames()
        );
        // Every frame taken was planned or stale: none failed perception.
        assert_eq!(
            p.frames_received,
            p.frames_planned + p.frames_stale,
            "{} ({})",
            self.frames(),
            p.last_error
        );
        assert!(p.frames_planned > 0, "no frame planned: {}", self.frames());
        assert!(
            self.steps > 0 && p.steps_planned > 0,
            "no step planned: {}",
            self.frames()
        );
        // The camera is counted, not assumed: at least half its 30 Hz reached the bus.
        assert!(
            self.frames_on_bus as f64 >= 0.5 * 30.0 * self.secs as f64,
            "the camera published at {:.1} Hz: {}",
            self.frames_on_bus as f64 / self.secs as f64,
            self.frames()
        );
        assert!(
            self.faults.keys().all(|(_, commanded)| !commanded),
            "faults while commanded: {}",
            self.frames()
        );
    }
}

/// Camera at 30 Hz -> node -> pid for `secs`, memory sampled every 10 s; then the camera
/// is stopped and the node's heartbeat read once it has taken every frame.
fn soak_run(secs: u64) -> Soak {
    let lcm = Lcm::new(URL).unwrap();
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let status = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    // Counts every cloud on the bus and holds at most two (each is 4.9 MB).
    let frames = lcm
        .subscribe(
            "EXO_POINT_CLOUD",
            SubscribeOptions {
                capacity: 2,
                ..SubscribeOptions::default()
            },
        )
        .unwrap();
    // glibc's defaults, no allocator settings. Perception keeps every buffer of a frame
    // (the node hands each analysis back), and what a frame still allocates anew (the
    // received and decoded message, the cloud, the messages sent) has the same sizes frame
    // after frame, which glibc's heaps reuse once warm: RSS settles in the first minute.
    let pid = exoplan(&["pid"]);
    let node = exoplan(&["node"]);
    let camera = exoplan(&[
        "camera",
        "--scenario",
        &scenario_path("thesis-a"),
        "--gait",
        "--rate-hz",
        "30",
    ]);
    let start = Instant::now();
    let mut rss = Vec::new();
    let (mut trajectory_messages, mut steps, mut statuses) = (0u64, std::collections::BTreeSet::new(), 0u64);
    let mut faults = std::collections::BTreeMap::new();
    let mut drain = |steps: &mut std::collections::BTreeSet<i64>| {
        while let Some(m) = trajs.try_recv() {
            trajectory_messages += 1;
            steps.insert(m.decode::<JointTrajectoryT>().unwrap().utime);
        }
        while let Some(m) = status.try_recv() {
            statuses += 1;
            let st = m.decode::<JointStatusT>().unwrap();
            if st.fault_flags != 0 {
                *faults
                    .entry((st.fault_flags, st.trajectories_received > 0))
                    .or_default() += 1;
            }
        }
    };
    while start.elapsed() < Duration::from_secs(secs) {
        let next = Duration::from_secs(10 * (rss.len() as u64 + 1)).min(Duration::from_secs(secs));
        std::thread::sleep(next.saturating_sub(start.elapsed()));
        rss.push((
            start.elapsed().as_secs(),
            rss_kb(&node),
            rss_kb(&pid),
            rss_kb(&camera),
        ));
        drain(&mut steps);
    }
    drop(camera);
    // The node has taken every frame once two heartbeats agree on its frame counts and
    // the bus has been quiet since before the first of them.
    let quiet = Instant::now();
    let deadline = quiet + WAIT;
    let mut previous: Option<PlannerStatusT> = None;
    let node_status = loop {
        assert!(Instant::now() < deadline, "the node's heartbeat never settled");
        let Some(m) = planner.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        let p: PlannerStatusT = m.decode().unwrap();
        let settled = previous.as_ref().is_some_and(|q| {
            q.utime > now_utime() - quiet.elapsed().as_micros() as i64
                && (q.frames_received, q.frames_dropped) == (p.frames_received, p.frames_dropped)
        });
        if settled {
            break p;
        }
        previous = Some(p);
    };
    drain(&mut steps);
    Soak {
        secs,
        frames_on_bus: frames.received(),
        incomplete_here: lcm.udpm_counters().dropped,
        node: node_status,
        steps: steps.len(),
        trajectory_messages,
        statuses,
        faults,
        rss,
    }
}

/// How often a soak is run again when a datagram was lost, here or at the node (a lost
/// fragment loses its frame at one end only, and the count no longer adds up).
const SOAK_ATTEMPTS: usize = 3;

/// [`soak_run`] until a run loses no datagram.
fn lossless_soak(secs: u64) -> Soak {
    for attempt in 1..=SOAK_ATTEMPTS {
        let soak = soak_run(secs);
        if soak.lossless() {
            return soak;
        }
        println!(
            "soak attempt {attempt} lost a datagram, run again: {}",
            soak.frames()
        );
    }
    panic!("{SOAK_ATTEMPTS} soaks in a row lost a datagram");
}

/// The CI-sized soak: 40 s of camera -> node -> pid, every frame on the bus accounted for.
const SHORT_SOAK_S: u64 = 40;

#[test]
fn a_short_soak_plans_or_drops_every_frame_on_the_bus() {
    outer_within(
        "inner_short_soak",
        Duration::from_secs((SHORT_SOAK_S + 60) * SOAK_ATTEMPTS as u64),
    );
}

#[test]
#[ignore = "runs inside the network namespace made by a_short_soak_plans_or_drops_every_frame_on_the_bus"]
fn inner_short_soak() {
    assert_in_netns();
    let soak = lossless_soak(SHORT_SOAK_S);
    println!("FIGURE short soak {SHORT_SOAK_S} s: {}", soak.frames());
    soak.assert_accounted();
}

/// The soak: camera at 30 Hz -> node -> pid for `EXO_SOAK_S` seconds (default 600):
/// memory flat, every frame planned or replaced by a newer one, no fault while commanded.
/// `EXO_SOAK_S=600 cargo test --release --test e2e -- --exact soak --ignored --nocapture`
#[test]
#[ignore = "a 10-minute soak; run by hand"]
fn soak() {
    // Its length plus the processes' start and the figures, for each attempt.
    outer_within(
        "inner_soak",
        Duration::from_secs((soak_s() + 120) * SOAK_ATTEMPTS as u64),
    );
}

#[test]
#[ignore = "runs inside the network namespace made by soak"]
fn inner_soak() {
    assert_in_netns();
    let secs = soak_s();
    assert!(secs >= 10, "a soak samples every 10 s: EXO_SOAK_S >= 10");
    let soak = lossless_soak(secs);
    let samples = &soak.rss;
    // "Flat" compares the peak of the second half with the peak of the first half.
    let half = samples.len() / 2;
    let peak = |range: &[RssSample], f: fn(&RssSample) -> u64| range.iter().map(f).max().unwrap_or(0);
    let first = (
        peak(&samples[..half], |s| s.1),
        peak(&samples[..half], |s| s.2),
        peak(&samples[..half], |s| s.3),
    );
    let end = (
        peak(&samples[half..], |s| s.1),
        peak(&samples[half..], |s| s.2),
        peak(&samples[half..], |s| s.3),
    );
    // The first sample from one minute on (the last one in a shorter soak), and the
    // peak from there.
    let from = samples
        .iter()
        .position(|s| s.0 >= 60)
        .unwrap_or(samples.len() - 1);
    let settled = samples[from];
    let settled_peak = peak(&samples[from..], |s| s.1);
    println!(
        "FIGURE soak {secs} s: peak RSS first half -> second half: node {} -> {} kB, pid {} -> {} kB, camera {} -> {} kB; node at {} s {} kB, peak from then {} kB; {}; RSS (s, node, pid, camera kB) every minute {:?}",
        first.0,
        end.0,
        first.1,
        end.1,
        first.2,
        end.2,
        settled.0,
        settled.1,
        settled_peak,
        soak.frames(),
        samples.iter().step_by(6).collect::<Vec<_>>()
    );
    soak.assert_accounted();
    // The node holds several 4.9 MB frame buffers at once (receive, queue, decode,
    // perception), so its RSS at a sampling instant varies by frames: allowed two frames
    // (10 MB) of slack, which a leak of 600 bytes a frame would exceed in 10 minutes.
    assert!(end.0 <= first.0 + 10_000, "node memory grew: {samples:?}");
    // And from the end of the first minute on, not only between the halves: growth early
    // in the first half (a partial frame held for each lost fragment) counts too.
    assert!(
        settled_peak <= settled.1 + 10_000,
        "node memory grew after the first minute: {samples:?}"
    );
    assert!(end.1 <= first.1 + first.1 / 10, "pid memory grew: {samples:?}");
}

#[test]
fn a_blocked_step_is_published_as_such_never_as_a_trajectory() {
    outer("inner_blocked");
}

#[test]
#[ignore = "runs inside the network namespace made by a_blocked_step_is_published_as_such_never_as_a_trajectory"]
fn inner_blocked() {
    assert_in_netns();
    use lcm_types::exo::SwingPlanT;
    // Experiment (a) with its box raised to 24 cm: at or above the 20 cm limit.
    let text = std::fs::read_to_string(scenario_path("thesis-a"))
        .unwrap()
        .replace("height_m = 0.17", "height_m = 0.24");
    assert!(text.contains("height_m = 0.24"));
    let path = std::env::temp_dir().join(format!("exo-e2e-blocked-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let lcm = Lcm::new(URL).unwrap();
    let plans = lcm.subscribe("EXO_SWING_PLAN", many()).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let _node = exoplan(&["node"]);
    let _camera = exoplan(&["camera", "--scenario", path.to_str().unwrap(), "--gait"]);
    let first: SwingPlanT = first(&plans, "swing plan");
    assert_eq!(first.status, SwingPlanT::BLOCKED, "{first:?}");
    assert_eq!(first.n, 0);
    // Three more plans (the node plans every frame in double support): every one
    // blocked, no trajectory at all.
    let mut later: Vec<SwingPlanT> = Vec::new();
    let deadline = Instant::now() + WAIT;
    while later.len() < 3 {
        assert!(
            Instant::now() < deadline,
            "only {} more plans within {WAIT:?}",
            later.len()
        );
        if let Some(m) = plans.recv_timeout(Duration::from_millis(200)) {
            later.push(m.decode().unwrap());
        }
    }
    assert!(
        later.iter().all(|p| p.status == SwingPlanT::BLOCKED && p.n == 0),
        "{later:?}"
    );
    assert!(
        trajs.try_recv().is_none(),
        "a trajectory was published into a blocked track"
    );
    std::fs::remove_file(&path).unwrap();
    println!(
        "FIGURE blocked: {} plans, all BLOCKED ({}), no trajectory",
        later.len() + 1,
        first.reason
    );
}

#[test]
fn depth_images_are_perceived_by_the_node() {
    outer("inner_depth");
}

#[test]
#[ignore = "runs inside the network namespace made by depth_images_are_perceived_by_the_node"]
fn inner_depth() {
    assert_in_netns();
    use lcm_types::exo::FootholdAnalysisT;
    let dir = format!(
        "{}/../shared/data/real/polylidar_d435_basement",
        env!("CARGO_MANIFEST_DIR")
    );
    let lcm = Lcm::new(URL).unwrap();
    let footholds = lcm.subscribe("EXO_FOOTHOLDS", many()).unwrap();
    let _node = exoplan(&["node"]);
    let _camera = exoplan(&[
        "camera",
        "--depth",
        &format!("{dir}/depth_00000003_1580908154939.png"),
        "--intrinsics",
        &format!("{dir}/camera_intrinsic_rgb_424.json"),
        "--rate-hz",
        "10",
    ]);
    let f: FootholdAnalysisT = first(&footholds, "foothold analysis of a depth image");
    // The folder's README: this floor is 0.783 m below the camera.
    assert!(
        (f.camera_height_m - 0.783).abs() < 0.01,
        "camera height {}",
        f.camera_height_m
    );
    println!(
        "FIGURE depth: a 424x240 D435 depth image over LCM -> camera height {:.4} m (README 0.783), {} obstacles, verdicts {:?}",
        f.camera_height_m, f.num_obstacles, f.verdict
    );
}
