//! The closed loop over udpm: `exoplan sim` (the world: camera frames from the moving
//! pelvis, the referee) + `exoplan node` (the internal gait) + `exoplan pid` (the joints),
//! three processes in real time inside a private network namespace. What is asserted is
//! the walk's outcome and physics: from single frames, checked against the in-process
//! `walk` of the same course; with the terrain memory, every landed heel against the
//! course's true boxes (eq. 2.10). Every wait is bounded.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{PERCEPTION_ALLOWANCE_M, thesis_gaps};
use exoplan::config::Config;
use lcm_transport::official::{Peer, assert_in_netns, run_inner_test};
use lcm_transport::{Lcm, SubscribeOptions, now_utime};
use lcm_types::exo::{JointStatusT, JointTrajectoryT, PlannerStatusT, SimStatusT};
use planner_api::kinematics::Side;
use world::Scenario;
use world::walk::{self, Outcome};

const URL: &str = "udpm://239.255.76.67:7667?ttl=0";
/// A whole course walks in well under this, on a busy 2-core machine too.
const WAIT: Duration = Duration::from_secs(240);

/// The legs stay out of the sim's frames and the node's self-filter: from a standing start
/// with an empty map, the legs hide the near field in front of the feet (see the README).
const CONFIG: &str = "[memory]\nlegs = false\n";

/// Each step planned from one frame: the loop and the in-process walk then see the same
/// frame at each double support and agree to the millimetre. (With the terrain memory the
/// maps differ — frames at the sim's rate from the measured hip, against `walk`'s — and a
/// foothold near a tie moves by a candidate: two-boxes-one-track's fifth heel lands
/// 1.5–3.5 cm from the in-process walk's over runs.)
const SINGLE_FRAME: &str = "[memory]\nlegs = false\nenabled = false\n";

fn outer(inner: &str) {
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = ONE.lock().unwrap_or_else(|p| p.into_inner());
    run_inner_test(inner, &[]);
}

/// A subscription that keeps every message of a walk.
fn many() -> SubscribeOptions {
    SubscribeOptions {
        capacity: 100_000,
        ..SubscribeOptions::default()
    }
}

fn course(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/courses/{name}.toml"))
}

fn config_file(text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("exo-loop-{}-{}.toml", std::process::id(), text.len()));
    let tmp = p.with_extension("tmp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, &p).unwrap();
    p
}

fn exoplan(args: &[&str], config: &Path, stdout: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_exoplan"))
        .args(args)
        .arg("--config")
        .arg(config)
        .env("LCM_DEFAULT_URL", URL)
        .stdin(Stdio::null())
        .stdout(stdout)
        .spawn()
        .unwrap()
}

/// Waits for `child` to exit within `WAIT`; its stdout, parsed as `walk --json`'s document.
fn outcome(mut child: Child, what: &str) -> (bool, serde_json::Value) {
    let deadline = Instant::now() + WAIT;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut out = String::new();
            std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut out).unwrap();
            return (status.success(), serde_json::from_str(&out).unwrap());
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what}: the sim did not end within {WAIT:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The in-process walk of the course with the same configuration: its landed heels.
fn walk_heels(path: &Path, config: &Config) -> Vec<(String, f64)> {
    let scenario = Scenario::load(path).unwrap();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let report = walk::run(
        &scenario,
        config,
        planner.as_ref(),
        config.gait.footstep_options(&config.memory),
    )
    .unwrap();
    assert_eq!(
        report.outcome,
        Outcome::Finished,
        "{}: the in-process walk must finish",
        path.display()
    );
    heels(&serde_json::to_value(&report).unwrap())
}

fn heels(report: &serde_json::Value) -> Vec<(String, f64)> {
    report["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| Some((s["side"].as_str()?.to_owned(), s["heel_y_m"].as_f64()?)))
        .collect()
}

/// The closed loop on the course at `path` with the configuration `text`: the sim's exit
/// status, its report and the wall time (s).
fn loop_walk(path: &Path, text: &str) -> (bool, serde_json::Value, f64) {
    let file = config_file(text);
    let scenario = path.to_str().unwrap();
    let _pid = Peer(exoplan(&["pid", "--scenario", scenario], &file, Stdio::null()));
    let _node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let started = Instant::now();
    let sim = exoplan(&["sim", "--scenario", scenario, "--json"], &file, Stdio::piped());
    let (ok, report) = outcome(sim, &path.display().to_string());
    (ok, report, started.elapsed().as_secs_f64())
}

/// The loop finished cleanly, its heels within 2 cm of `want`'s, in real time.
fn assert_walked_as(
    name: &str,
    (ok, report, wall_s): &(bool, serde_json::Value, f64),
    want: &[(String, f64)],
) {
    let got = heels(report);
    println!(
        "FIGURE closed loop {name}: {} in {wall_s:.1} s wall, {} collisions, least leg clearance {:?} m; heels over LCM {:?}; in-process walk {:?}",
        report["outcome"], report["collisions"], report["min_leg_clearance_m"], got, want
    );
    assert!(ok, "{name}: the sim's exit status is a failure: {report}");
    assert_eq!(report["outcome"], "finished", "{name}: {report}");
    assert_eq!(report["collisions"], 0, "{name}: {report}");
    assert_eq!(
        got.len(),
        want.len(),
        "{name}: steps over LCM {got:?}, in process {want:?}"
    );
    for ((side_a, a), (side_b, b)) in got.iter().zip(want) {
        assert_eq!(side_a, side_b, "{name}: {got:?} vs {want:?}");
        assert!(
            (a - b).abs() < 0.02,
            "{name}: a heel {:.1} cm from the in-process walk's",
            (a - b).abs() * 100.0
        );
    }
    // Real time: the steps took at least their trajectories' duration each.
    let step_s = Config::default().exo.step_duration_s;
    assert!(
        *wall_s >= got.len() as f64 * step_s,
        "{name}: {} steps in {wall_s:.1} s is faster than real time",
        got.len()
    );
}

/// The loop finished cleanly, in real time, and every landed heel keeps eq. 2.10's distance
/// from the true boxes on its track: judged against the course itself, not another run
/// (with the terrain memory, frames at the sim's rate from the measured hip make the map,
/// and a foothold near a tie may move by a candidate between runs).
fn assert_walked_safely(name: &str, (ok, report, wall_s): &(bool, serde_json::Value, f64), path: &Path) {
    let got = heels(report);
    println!(
        "FIGURE closed loop {name}: {} in {wall_s:.1} s wall, {} collisions; heels over LCM {got:?}",
        report["outcome"], report["collisions"]
    );
    assert!(ok, "{name}: the sim's exit status is a failure: {report}");
    assert_finished_safely(name, report, path);
    let step_s = Config::default().exo.step_duration_s;
    assert!(
        *wall_s >= got.len() as f64 * step_s,
        "{name}: {} steps in {wall_s:.1} s is faster than real time",
        got.len()
    );
}

/// The sim's report: finished with no collision, the feet alternating and each landing
/// ahead of the other, and every landed heel at eq. 2.10's distance from the true boxes of
/// its track.
fn assert_finished_safely(name: &str, report: &serde_json::Value, path: &Path) {
    let config = Config::default();
    let scenario = Scenario::load(path).unwrap();
    let truth = world::referee::World::new(&scenario, &config.exo);
    let got = heels(report);
    assert_eq!(report["outcome"], "finished", "{name}: {report}");
    assert_eq!(report["collisions"], 0, "{name}: {report}");
    for w in got.windows(2) {
        assert!(
            w[1].0 != w[0].0 && w[1].1 > w[0].1,
            "{name}: a step that does not alternate or pass the other foot: {got:?}"
        );
    }
    let mut judged = 0;
    for (side, heel) in &got {
        let side = match side.as_str() {
            "left" => Side::Left,
            "right" => Side::Right,
            other => panic!("{name}: a step of side {other}"),
        };
        for (gap, min, near_y_m) in thesis_gaps(&truth, &config.exo, side, *heel) {
            judged += 1;
            assert!(
                gap >= min - PERCEPTION_ALLOWANCE_M,
                "{name}: the {side} foot lands {gap:.3} m from the box at {near_y_m:.3} m, eq. 2.10 asks {min:.3} m"
            );
        }
    }
    assert!(
        judged > 0,
        "{name}: no landed heel on a track with a box: {got:?}"
    );
}

fn closed_loop(name: &str) {
    let config = Config::from_toml(SINGLE_FRAME, "test").unwrap();
    let path = course(name);
    let want = walk_heels(&path, &config);
    assert_walked_as(name, &loop_walk(&path, SINGLE_FRAME), &want);
}

/// At 40° the box being stepped over is out of view at take-off: the node plans from its
/// terrain memory (odometry from the joint status) and the loop finishes as the in-process
/// walk does; with the memory off the sim reports the collision and fails.
#[test]
fn the_node_plans_from_its_terrain_memory_over_lcm() {
    outer("inner_memory");
}

#[test]
#[ignore = "runs inside the network namespace made by the_node_plans_from_its_terrain_memory_over_lcm"]
fn inner_memory() {
    assert_in_netns();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/memory/two-boxes-40deg.toml");
    assert_walked_safely("two-boxes-40deg", &loop_walk(&path, CONFIG), &path);
    let blind = format!("{CONFIG}enabled = false\n");
    let (ok, report, _) = loop_walk(&path, &blind);
    println!(
        "FIGURE closed loop two-boxes-40deg without memory: {} ({}), {} collisions",
        report["outcome"], report["reason"], report["collisions"]
    );
    assert!(!ok, "without memory the sim claims a clean walk: {report}");
    assert_eq!(report["outcome"], "collided", "{report}");
    assert!(
        report["reason"].as_str().unwrap().contains("into the box"),
        "{report}"
    );
}

#[test]
fn sim_node_and_pid_walk_two_boxes_on_one_track() {
    outer("inner_two_boxes");
}

#[test]
#[ignore = "runs inside the network namespace made by sim_node_and_pid_walk_two_boxes_on_one_track"]
fn inner_two_boxes() {
    assert_in_netns();
    closed_loop("two-boxes-one-track");
}

#[test]
fn sim_node_and_pid_walk_alternating_tracks() {
    outer("inner_alternating");
}

#[test]
#[ignore = "runs inside the network namespace made by sim_node_and_pid_walk_alternating_tracks"]
fn inner_alternating() {
    assert_in_netns();
    closed_loop("alternating-tracks");
}

fn step_end(t: &JointTrajectoryT) -> i64 {
    t.utime + (t.t_s[t.t_s.len() - 1] * 1e6) as i64
}

/// The node killed between steps: the pid holds the legs within its watchdog period, the
/// sim sees no collision; a new node reads the stance from the joints and the walk
/// finishes from where it stood.
#[test]
fn a_node_killed_mid_walk_and_restarted_resumes_the_walk() {
    outer("inner_restart");
}

#[test]
#[ignore = "runs inside the network namespace made by a_node_killed_mid_walk_and_restarted_resumes_the_walk"]
fn inner_restart() {
    assert_in_netns();
    // A long double support leaves a wide window to kill the node in.
    let text = format!("{CONFIG}[gait]\ndouble_support_s = 1.5\n");
    let file = config_file(&text);
    let path = course("two-boxes-one-track");
    let scenario = path.to_str().unwrap();
    let lcm = Lcm::new(URL).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let joints = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    let sims = lcm.subscribe("EXO_SIM_STATUS", many()).unwrap();
    let _pid = Peer(exoplan(&["pid", "--scenario", scenario], &file, Stdio::null()));
    let node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let sim = exoplan(
        &["sim", "--scenario", scenario, "--json", "--stall-s", "30"],
        &file,
        Stdio::piped(),
    );
    // The second step's trajectory; the node dies 0.7 s after it ends (the legs have
    // landed, the next step is 1.5 s of double support away).
    let deadline = Instant::now() + WAIT;
    let mut starts = std::collections::BTreeSet::new();
    let mut first_step: Option<JointTrajectoryT> = None;
    let second = loop {
        assert!(Instant::now() < deadline, "no second step within {WAIT:?}");
        if let Some(m) = trajs.recv_timeout(Duration::from_millis(100)) {
            let t: JointTrajectoryT = m.decode().unwrap();
            starts.insert(t.utime);
            if starts.len() == 1 {
                first_step = Some(t.clone());
            } else if starts.len() == 2 && t.utime == *starts.last().unwrap() {
                break t;
            }
        }
    };
    while now_utime() < step_end(&second) + 700_000 {
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(node); // SIGKILL
    let killed = now_utime();
    // Two seconds without a node: the pid holds (its watchdog fault), nothing moves into a box.
    while now_utime() < killed + 2_000_000 {
        std::thread::sleep(Duration::from_millis(50));
    }
    let after: Vec<JointStatusT> = std::iter::from_fn(|| joints.try_recv())
        .map(|m| m.decode::<JointStatusT>().unwrap())
        .filter(|s| s.utime > killed)
        .collect();
    let newer: Vec<i64> = std::iter::from_fn(|| trajs.try_recv())
        .map(|m| m.decode::<JointTrajectoryT>().unwrap().utime)
        .filter(|&u| u > second.utime)
        .collect();
    assert!(
        newer.is_empty(),
        "a third step started before the kill: {newer:?}"
    );
    let fault = after
        .iter()
        .find(|s| s.fault_flags & JointStatusT::FAULT_WATCHDOG != 0)
        .expect("the pid never held after the node's death");
    let reaction_s = (fault.utime - killed) as f64 * 1e-6;
    let watchdog_s = Config::default().pid.watchdog_s;
    // The hold comes one watchdog period after the last trajectory, which came before
    // the kill; the bound leaves half a second for a busy machine's scheduling.
    assert!(
        reaction_s <= watchdog_s + 0.5,
        "the pid held {reaction_s:.3} s after the kill (watchdog {watchdog_s} s)"
    );
    let during: Vec<SimStatusT> = std::iter::from_fn(|| sims.try_recv())
        .map(|m| m.decode::<SimStatusT>().unwrap())
        .collect();
    let last = during.last().expect("no sim status while the node was dead");
    assert_eq!(last.outcome, SimStatusT::WALKING);
    assert_eq!(last.collision_ticks, 0, "a collision while the node was dead");
    assert_eq!(last.steps, 2, "the sim counts {} steps landed", last.steps);
    // A new node: it reads the stance from the joint status and walks on.
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    let _node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let (ok, report) = outcome(sim, "restart");
    let status: Vec<PlannerStatusT> = std::iter::from_fn(|| planner.try_recv())
        .map(|m| m.decode::<PlannerStatusT>().unwrap())
        .collect();
    println!(
        "FIGURE restart: pid held {:.0} ms after the kill; the sim {} with {} collisions after {} steps; heels {:?}; the new node landed {:?} steps",
        reaction_s * 1e3,
        report["outcome"],
        report["collisions"],
        heels(&report).len(),
        heels(&report),
        status.last().map(|s| s.steps_landed)
    );
    assert!(ok, "{report}");
    // The walk went on from where the legs stood: the feet kept alternating and passing
    // each other, every heel at eq. 2.10's distance from the true boxes.
    assert_finished_safely("restart", &report, &path);
    assert!(heels(&report).len() > 2, "no step after the restart: {report}");
    assert!(
        status.last().is_some_and(|s| s.steps_landed >= 1),
        "the new node landed no step"
    );
    // The new node's first step starts where the second step left the legs, joint by
    // joint (a node that planned from its default stance would start elsewhere).
    let third: JointTrajectoryT = std::iter::from_fn(|| trajs.try_recv())
        .map(|m| m.decode::<JointTrajectoryT>().unwrap())
        .find(|t| t.utime > second.utime)
        .expect("the new node published no trajectory");
    let jump_rad = joint_jump_rad(&second, &third);
    println!(
        "FIGURE restart: the new node's first step starts {:.2}° from where the second step ended (the second from the first's end: {:.2}°)",
        jump_rad.to_degrees(),
        joint_jump_rad(first_step.as_ref().unwrap(), &second).to_degrees()
    );
    assert!(
        jump_rad < RESUME_TOLERANCE_RAD,
        "the new node's first step starts {:.1}° from the legs' pose",
        jump_rad.to_degrees()
    );
}

/// How far a resumed walk's first sample may be from the last step's end (rad): the
/// pid's tracking error at the hold, and the landed heels read back from it.
const RESUME_TOLERANCE_RAD: f64 = 0.02;

/// The largest difference between `a`'s last sample and `b`'s first, joint by joint name.
fn joint_jump_rad(a: &JointTrajectoryT, b: &JointTrajectoryT) -> f64 {
    let end = a.q.last().unwrap();
    let start = &b.q[0];
    a.joint_names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let j = b
                .joint_names
                .iter()
                .position(|n| n == name)
                .unwrap_or_else(|| panic!("no {name} in the new node's trajectory"));
            (end[i] - start[j]).abs()
        })
        .fold(0.0, f64::max)
}

/// Decodable messages whose content is wrong, on the joint status, trajectory, plan and
/// gait channels.
fn bad_content(lcm: &Lcm, c: &exoplan::config::LcmConfig, rng: &mut impl rand::Rng) {
    let names: Vec<String> = planner_api::kinematics::JOINT_NAMES
        .iter()
        .map(|n| (*n).to_owned())
        .collect();
    let stamp = [0, i64::MIN, i64::MAX, now_utime()][rng.random_range(0..4)];
    let status = JointStatusT {
        utime: stamp,
        num_joints: 6,
        joint_names: names.clone(),
        q: vec![f64::NAN; 6],
        qd: vec![0.0; 6],
        tau_nm: vec![0.0; 6],
        tracking_error_rad: vec![0.0; 6],
        ..JointStatusT::default()
    };
    lcm.publish_message(&c.joint_status_channel, &status).unwrap();
    let short = JointStatusT {
        num_joints: 2,
        joint_names: names[..2].to_vec(),
        q: vec![0.1, 0.2],
        qd: vec![0.0; 2],
        tau_nm: vec![0.0; 2],
        tracking_error_rad: vec![0.0; 2],
        ..status
    };
    lcm.publish_message(&c.joint_status_channel, &short).unwrap();
    // A million-second step, an empty one, and one stamped at the end of time; their
    // angles are NaN, so that no controller would follow them (a well-formed trajectory is
    // a command, not garbage).
    for (utime, t_s) in [
        (stamp, vec![0.0, 1e6]),
        (stamp, vec![]),
        (i64::MAX, vec![0.0, 1.0]),
    ] {
        let q = f64::NAN;
        let n = t_s.len();
        let t = JointTrajectoryT {
            utime,
            num_joints: 6,
            joint_names: names.clone(),
            n: n as i32,
            t_s,
            q: vec![vec![q; 6]; n],
            qd: vec![vec![0.0; 6]; n],
        };
        lcm.publish_message(&c.joint_trajectory_channel, &t).unwrap();
    }
    let plan = lcm_types::exo::SwingPlanT {
        utime: stamp,
        status: 77,
        backend: "no such backend".into(),
        clearance_m: f64::NAN,
        ..lcm_types::exo::SwingPlanT::default()
    };
    lcm.publish_message(&c.swing_plan_channel, &plan).unwrap();
    let gait = lcm_types::exo::GaitStateT {
        utime: stamp,
        swing_side: 9,
        support_heel_y_m: f64::INFINITY,
        double_support: true,
        ..lcm_types::exo::GaitStateT::default()
    };
    lcm.publish_message(&c.gait_state_channel, &gait).unwrap();
}

/// Garbage on every channel while the loop walks, the sim's included, and fragmented
/// messages that never complete: each process counts what it could not use, and the walk
/// still finishes without collision.
#[test]
fn garbage_on_every_channel_during_a_walk_is_counted_and_survived() {
    outer("inner_garbage_walk");
}

#[test]
#[ignore = "runs inside the network namespace made by garbage_on_every_channel_during_a_walk_is_counted_and_survived"]
fn inner_garbage_walk() {
    assert_in_netns();
    use rand::{Rng, SeedableRng};
    let file = config_file(CONFIG);
    let path = course("two-boxes-one-track");
    let scenario = path.to_str().unwrap();
    let lcm = Lcm::new(URL).unwrap();
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    let joints = lcm.subscribe("EXO_JOINT_STATUS", many()).unwrap();
    let sims = lcm.subscribe("EXO_SIM_STATUS", many()).unwrap();
    let _pid = Peer(exoplan(&["pid", "--scenario", scenario], &file, Stdio::null()));
    let _node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let mut sim = exoplan(&["sim", "--scenario", scenario, "--json"], &file, Stdio::piped());
    let raw = std::net::UdpSocket::bind("0.0.0.0:0").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let c = Config::default().lcm.into_inner();
    let c_channels = c.clone();
    let channels = [
        c.point_cloud_channel,
        c.depth_image_channel,
        c.gait_state_channel,
        c.footholds_channel,
        c.swing_plan_channel,
        c.joint_trajectory_channel,
        c.joint_status_channel,
        c.planner_status_channel,
        world::sim::SIM_STATUS_CHANNEL.to_owned(),
    ];
    let deadline = Instant::now() + WAIT;
    let mut seq = 1_000_000u32;
    while sim.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the sim did not end within {WAIT:?}");
        for ch in &channels {
            let junk: Vec<u8> = (0..rng.random_range(0..2000)).map(|_| rng.random()).collect();
            lcm.publish(ch, &junk).unwrap();
        }
        // Well-formed messages with bad content: joints that do not add up, a NaN angle,
        // stamps at the ends of time, a step of a million seconds, rows shorter than the
        // names, an empty trajectory.
        bad_content(&lcm, &c_channels, &mut rng);
        // A 100 kB depth image whose second fragment is lost: superseded by the next.
        seq += 1;
        let payload: Vec<u8> = (0..100_000).map(|_| rng.random()).collect();
        let datagrams = lcm_transport::udpm::encode(&channels[1], &payload, seq).unwrap();
        for (i, d) in datagrams.iter().enumerate() {
            if i != 1 {
                raw.send_to(d, "239.255.76.67:7667").unwrap();
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let (ok, report) = outcome(sim, "garbage");
    let decoded = |sub: &lcm_transport::Subscription| -> Vec<lcm_transport::Received> {
        std::iter::from_fn(|| sub.try_recv()).collect()
    };
    let node: Vec<PlannerStatusT> = decoded(&planner).iter().filter_map(|m| m.decode().ok()).collect();
    let pid: Vec<JointStatusT> = decoded(&joints).iter().filter_map(|m| m.decode().ok()).collect();
    let sim_status: Vec<SimStatusT> = decoded(&sims).iter().filter_map(|m| m.decode().ok()).collect();
    let (n, p, s) = (
        node.last().unwrap(),
        pid.last().unwrap(),
        sim_status.last().unwrap(),
    );
    let incomplete = node.iter().map(|s| s.messages_incomplete).max().unwrap_or(0);
    let said = node.iter().find(|s| s.last_error.contains("never completed"));
    println!(
        "FIGURE garbage during a walk: the sim {} ({} collisions), counted {} malformed; node {} malformed, {} incomplete ({:?}); pid {} malformed",
        report["outcome"],
        report["collisions"],
        s.messages_malformed,
        n.messages_malformed,
        incomplete,
        said.map(|s| &s.last_error),
        p.messages_malformed
    );
    // What the node said besides the garbage: its frames and its other errors.
    let mut errors: Vec<&str> = node
        .iter()
        .map(|s| s.last_error.as_str())
        .filter(|e| !e.contains("never completed") && !e.contains("fingerprint"))
        .collect();
    errors.dedup();
    assert!(
        ok && report["outcome"] == "finished" && report["collisions"] == 0,
        "{report}\nnode: {} frames received, {} planned, {} replaced, {} stale, {} steps; last errors {:?}",
        n.frames_received,
        n.frames_planned,
        n.frames_dropped,
        n.frames_stale,
        n.steps_planned,
        &errors[errors.len().saturating_sub(8)..]
    );
    assert_eq!(s.outcome, SimStatusT::FINISHED);
    assert!(s.messages_malformed > 0 && n.messages_malformed > 0 && p.messages_malformed > 0);
    // The well-formed trajectories with NaN angles decode, so no malformed counter sees
    // them: the pid must have refused them as commands, while following the node's.
    assert!(
        p.commands_rejected > 0 && p.trajectories_received > 0,
        "the pid rejected {} trajectories and followed {}",
        p.commands_rejected,
        p.trajectories_received
    );
    assert!(incomplete > 0, "no incomplete message counted");
    assert!(
        said.is_some_and(|s| s.last_error.contains("recv_buf_size")),
        "the fix is not named"
    );
}

/// The node killed mid-swing: the pid holds the legs where they are (a foot in the air)
/// and the sim sees no collision; a restarted node reads a foot in the air, says so and
/// plans nothing; the sim stops the walk, without a collision.
#[test]
fn a_node_killed_mid_swing_is_not_resumed_from_a_foot_in_the_air() {
    outer("inner_kill_mid_swing");
}

#[test]
#[ignore = "runs inside the network namespace made by a_node_killed_mid_swing_is_not_resumed_from_a_foot_in_the_air"]
fn inner_kill_mid_swing() {
    assert_in_netns();
    // The restarted node's heartbeat names one thing: a fragment lost on a busy machine
    // (counted as incomplete) names the receive buffer instead of the stance. Such a run
    // is run again; what it asserts is never relaxed.
    for attempt in 1..=3 {
        match kill_mid_swing() {
            Ok(()) => return,
            Err(lost) => println!("mid-swing kill, attempt {attempt}: {lost}; again"),
        }
    }
    panic!("three mid-swing kills in a row lost a datagram");
}

/// One run of [`inner_kill_mid_swing`]; `Err` when a datagram was lost before the
/// restarted node could say why it plans nothing.
fn kill_mid_swing() -> Result<(), String> {
    let file = config_file(CONFIG);
    let path = course("two-boxes-one-track");
    let scenario = path.to_str().unwrap();
    let lcm = Lcm::new(URL).unwrap();
    let trajs = lcm.subscribe("EXO_JOINT_TRAJECTORY", many()).unwrap();
    let sims = lcm.subscribe("EXO_SIM_STATUS", many()).unwrap();
    let _pid = Peer(exoplan(&["pid", "--scenario", scenario], &file, Stdio::null()));
    let node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let sim = exoplan(
        &["sim", "--scenario", scenario, "--json", "--stall-s", "6"],
        &file,
        Stdio::piped(),
    );
    // The first step, killed 0.45 s into its swing: the swing foot is up.
    let t: JointTrajectoryT = trajs
        .recv_timeout(WAIT)
        .unwrap_or_else(|| panic!("no trajectory within {WAIT:?}"))
        .decode()
        .unwrap();
    while now_utime() < t.utime + 450_000 {
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(node);
    let planner = lcm.subscribe("EXO_PLANNER_STATUS", many()).unwrap();
    std::thread::sleep(Duration::from_secs(1));
    let _node = Peer(exoplan(&["node"], &file, Stdio::null()));
    let (ok, report) = outcome(sim, "mid-swing kill");
    let status: Vec<PlannerStatusT> = std::iter::from_fn(|| planner.try_recv())
        .map(|m| m.decode::<PlannerStatusT>().unwrap())
        .collect();
    let heels_up = std::iter::from_fn(|| sims.try_recv())
        .map(|m| m.decode::<SimStatusT>().unwrap())
        .map(|s| (s.heel_z_m[0] - s.heel_z_m[1]).abs())
        .last()
        .unwrap();
    let last = status.last().expect("no heartbeat from the restarted node");
    println!(
        "FIGURE mid-swing kill: the sim {} ({}), {} collisions; the feet {:.1} cm apart in height at the end; the new node: {} steps, \"{}\"",
        report["outcome"],
        report["reason"],
        report["collisions"],
        heels_up * 100.0,
        last.steps_planned,
        last.last_error
    );
    assert!(!ok);
    assert_eq!(report["outcome"], "stopped", "{report}");
    assert_eq!(report["collisions"], 0, "{report}");
    assert!(
        report["reason"].as_str().unwrap().contains("did not come down"),
        "{report}"
    );
    assert!(heels_up > 0.02, "the swing foot came down: {heels_up} m");
    assert_eq!(
        last.steps_planned, 0,
        "the new node planned from a foot in the air"
    );
    if !last.last_error.contains("not both feet") && last.messages_incomplete > 0 {
        return Err(last.last_error.clone());
    }
    assert!(last.last_error.contains("not both feet"), "{}", last.last_error);
    Ok(())
}
