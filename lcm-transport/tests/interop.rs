//! Interop with the official LCM 1.5.3 over udpm, inside private network namespaces
//! (`unshare -n`, loopback up with multicast, 224.0.0.0/4 routed to it: no packet leaves).
//! The toolkit (`lcm==1.5.3` from PyPI in a venv under the target directory, Python types
//! of our schemas from its lcm-gen) is made by the test itself. Lost datagrams are retried
//! by republishing until the peer answers (generous timeouts), never by relaxing a check.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use lcm_transport::official::{
    Peer, Toolkit, assert_in_netns, expect_line_within, output_within, run_inner_test,
};
use lcm_transport::{Lcm, SubscribeOptions, eventlog};
use lcm_types::Message;
use lcm_types::exo::*;

const URL: &str = "udpm://239.255.76.67:7667?ttl=0";
/// liblcm asks for this much receive buffer (the kernel caps it at net.core.rmem_max and
/// doubles it), so a 5 MB burst of fragments fits while its receive thread drains it.
const BIG_BUF_URL: &str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";
const WAIT: Duration = Duration::from_secs(60);

fn toolkit() -> &'static Toolkit {
    static T: OnceLock<Toolkit> = OnceLock::new();
    T.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("lcm-official");
        let schemas = Path::new(env!("CARGO_MANIFEST_DIR")).join("../lcm-types/lcm");
        Toolkit::ensure(&dir, &schemas).unwrap()
    })
}

fn outer(inner: &str, extra: &[(&str, PathBuf)]) {
    let mut env: Vec<(&str, PathBuf)> = toolkit().env().into_iter().collect();
    env.extend(extra.iter().cloned());
    run_inner_test(inner, &env);
}

fn inside() -> Toolkit {
    Toolkit::from_env().expect("run by the outer test, which passes the toolkit down")
}

/// The six joints of the exoskeleton, as the schemas' users name them.
fn joint_names() -> Vec<String> {
    [
        "left_hip",
        "left_knee",
        "right_hip",
        "right_knee",
        "left_ankle",
        "right_ankle",
    ]
    .map(String::from)
    .to_vec()
}

fn lines(peer: &mut Peer) -> Receiver<String> {
    peer.stdout_lines().unwrap()
}

fn expect_line(rx: &Receiver<String>, want: &str) {
    expect_line_within(rx, want, WAIT);
}

fn obstacle(i: u8) -> ObstacleT {
    ObstacleT {
        distance_m: 0.15 + f64::from(i),
        length_m: 0.17,
        width_m: 0.3,
        height_m: 0.05 * f64::from(i + 1),
        on_left: i == 0,
        on_right: true,
    }
}

/// One message of every `exo` type, every field set to something non-default (NaN where
/// the schema says a field may be NaN).
fn samples() -> Vec<(&'static str, Vec<u8>)> {
    let traj_n = 7;
    vec![
        ("point_cloud_t", sample_cloud(1000).encode().unwrap()),
        (
            "depth_image_t",
            DepthImageT {
                utime: 11,
                frame_id: "camera_depth_optical_frame".into(),
                width: 4,
                height: 2,
                fx: 421.5,
                fy: 420.25,
                cx: 212.0,
                cy: 120.5,
                depth_scale_m: 0.001,
                n: 8,
                depth: vec![0, 1, 1000, 2500, -1, i16::MIN, i16::MAX, 65_000_u16 as i16],
            }
            .encode()
            .unwrap(),
        ),
        (
            "gait_state_t",
            GaitStateT {
                utime: 12,
                swing_side: GaitStateT::RIGHT,
                support_heel_y_m: 0.235,
                double_support: true,
                imu_pitch_rad: -0.05,
                imu_roll_rad: 0.01,
                goal_y_m: f64::NAN,
            }
            .encode()
            .unwrap(),
        ),
        ("obstacle_t", obstacle(1).encode().unwrap()),
        (
            "foothold_analysis_t",
            FootholdAnalysisT {
                utime: 13,
                plane: [0.0, -0.86, -0.5, 1.0],
                tilt_rad: 1.047,
                camera_height_m: 1.0,
                max_height_m: [0.17, f64::NAN],
                min_dist_m: [0.15, f64::NAN],
                foothold_y_m: [0.52, 0.3],
                score: [0.9, 1.0],
                verdict: [FootholdAnalysisT::OBSTACLE, FootholdAnalysisT::FREE],
                num_obstacles: 2,
                obstacles: vec![obstacle(0), obstacle(2)],
                stage_time_s: [1e-3, 2e-3, 1e-5, 3e-4, 1e-4, 4e-3],
            }
            .encode()
            .unwrap(),
        ),
        (
            "swing_plan_t",
            SwingPlanT {
                utime: 14,
                backend: "qp".into(),
                status: SwingPlanT::OPTIMAL,
                reason: "ünïcode ok".into(),
                num_params: 2,
                param_names: vec!["height_m".into(), "mult".into()],
                param_values: vec![0.339, 2.19],
                clearance_m: 0.012,
                iterations: 9,
                solve_time_s: 3.5e-5,
                n: 3,
                t_s: vec![0.0, 0.5, 1.0],
                y_m: vec![0.0, 0.3, 0.6],
                z_m: vec![0.0, 0.33, 0.0],
                vy_mps: vec![0.0, 0.9, 0.0],
                vz_mps: vec![0.0, -0.1, 0.0],
            }
            .encode()
            .unwrap(),
        ),
        (
            "joint_trajectory_t",
            JointTrajectoryT {
                utime: 15,
                num_joints: 6,
                joint_names: joint_names(),
                n: traj_n,
                t_s: (0..traj_n).map(|i| f64::from(i) * 0.01).collect(),
                q: (0..traj_n)
                    .map(|i| vec![0.1, -0.2, 0.3, f64::from(i), 0.4, -0.4])
                    .collect(),
                qd: (0..traj_n)
                    .map(|i| vec![-0.1, 0.2, -0.3, -f64::from(i), 0.0, 2.0])
                    .collect(),
            }
            .encode()
            .unwrap(),
        ),
        (
            "joint_command_t",
            JointCommandT {
                utime: 16,
                q: [0.1, 0.2, 0.3, 0.4],
                qd: [1.0, 2.0, 3.0, 4.0],
                tau_ff_nm: [-1.0, -2.0, 0.5, 0.25],
                kp: [300.0; 4],
                kd: [5.0, 6.0, 7.0, 8.0],
            }
            .encode()
            .unwrap(),
        ),
        (
            "joint_status_t",
            JointStatusT {
                utime: 17,
                num_joints: 6,
                joint_names: joint_names(),
                q: vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                qd: vec![0.01, 0.02, 0.03, 0.04, 0.05, 0.06],
                tau_nm: vec![10.0, -20.0, 30.0, -40.0, 5.0, -5.0],
                tracking_error_rad: vec![1e-3, -2e-3, 3e-3, -4e-3, 5e-3, -6e-3],
                fault_flags: JointStatusT::FAULT_WATCHDOG | JointStatusT::FAULT_LIMIT,
                trajectories_received: 12,
                commands_rejected: 1,
                messages_malformed: 3,
            }
            .encode()
            .unwrap(),
        ),
        (
            "planner_status_t",
            PlannerStatusT {
                utime: 18,
                state: PlannerStatusT::DEGRADED,
                using_default_gait: true,
                frames_received: 1 << 40,
                frames_planned: 99,
                frames_dropped: 3,
                frames_stale: 4,
                steps_planned: 5,
                messages_malformed: 2,
                messages_incomplete: 6,
                steps_landed: 7,
                last_error: "point cloud: no finite points".into(),
            }
            .encode()
            .unwrap(),
        ),
        (
            "sim_status_t",
            SimStatusT {
                utime: 19,
                outcome: SimStatusT::COLLIDED,
                steps: 3,
                pelvis_y_m: 1.25,
                pelvis_z_m: 0.74,
                heel_y_m: [1.1, 1.4],
                heel_z_m: [0.0, 0.02],
                support_side: 1,
                collision_ticks: 12,
                min_leg_clearance_m: f64::NAN,
                frames_published: 1 << 33,
                messages_malformed: 8,
                reason: "step 3: the right shank went 4.0 mm into the box".into(),
            }
            .encode()
            .unwrap(),
        ),
    ]
}

fn sample_cloud(n: usize) -> PointCloudT {
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| [i as f32 * 0.001, -0.5, 1.0 + i as f32 * 1e-4])
        .collect();
    PointCloudT {
        utime: 1_234_567,
        frame_id: "camera_optical".into(),
        n: points.len() as i32,
        points,
    }
}

/// Python: decode with the lcm-gen class named by the channel (`T_<type>`), re-encode,
/// publish the re-encoding on `ECHO_<channel>`, and print the decoded fields once.
const ECHO_PEER: &str = r#"
import json, math, lcm, exo
lc = lcm.LCM(URL)
seen = set()
def dump(v):
    if hasattr(v, "__slots__"):
        return {k: dump(getattr(v, k)) for k in v.__slots__}
    if isinstance(v, (list, tuple)):
        return [dump(x) for x in v]
    if isinstance(v, bytes):
        return list(v)
    if isinstance(v, float) and math.isnan(v):
        return "NaN"
    return v
def h(ch, data):
    cls = getattr(exo, ch[2:])
    m = cls.decode(data)
    back = m.encode()
    lc.publish("ECHO_" + ch, back)
    if ch not in seen:
        seen.add(ch)
        print(json.dumps({"ch": ch, "same": back == data, "fp": cls._get_packed_fingerprint().hex(), "fields": dump(m)}))
lc.subscribe("T_.*", h)
print("ready")
while True:
    lc.handle_timeout(100)
"#;

#[test]
fn every_exo_type_through_python_and_back() {
    outer("inner_every_type", &[]);
}

#[test]
#[ignore = "runs inside the network namespace made by every_exo_type_through_python_and_back"]
fn inner_every_type() {
    assert_in_netns();
    let tk = inside();
    let lcm = Lcm::new(URL).unwrap();
    let echoes = lcm.subscribe("ECHO_T_.*", SubscribeOptions::default()).unwrap();
    let mut peer = tk.python(&ECHO_PEER.replace("URL", &format!("{URL:?}"))).unwrap();
    let rx = lines(&mut peer);
    expect_line(&rx, "ready");
    let sent: BTreeMap<String, Vec<u8>> = samples()
        .into_iter()
        .map(|(t, b)| (format!("T_{t}"), b))
        .collect();
    let mut echoed = BTreeSet::new();
    let mut dumps: BTreeMap<String, serde_json::Value> = BTreeMap::new();
    let deadline = Instant::now() + WAIT;
    while echoed.len() < sent.len() || dumps.len() < sent.len() {
        assert!(
            Instant::now() < deadline,
            "echoed {echoed:?}, dumped {:?}",
            dumps.keys()
        );
        for (ch, bytes) in &sent {
            if !echoed.contains(ch) {
                lcm.publish(ch, bytes).unwrap();
            }
        }
        let until = Instant::now() + Duration::from_millis(300);
        while let Some(m) = echoes.recv_timeout(until.saturating_duration_since(Instant::now())) {
            let ch = m.channel.trim_start_matches("ECHO_").to_owned();
            assert_eq!(&*m.data, &sent[&ch][..], "{ch}: Python's re-encoding differs");
            echoed.insert(ch);
        }
        while let Ok(l) = rx.try_recv() {
            let v: serde_json::Value = serde_json::from_str(&l).unwrap();
            dumps.insert(v["ch"].as_str().unwrap().to_owned(), v);
        }
    }
    for (ch, v) in &dumps {
        assert_eq!(v["same"], true, "{ch}");
        let bytes = &sent[ch];
        assert_eq!(v["fp"].as_str().unwrap(), hex(&bytes[..8]), "{ch}: fingerprint");
    }
    // Field-level spot checks on what Python decoded (the byte-exact re-encoding above
    // already implies every field).
    let f = |ch: &str| &dumps[ch]["fields"];
    assert_eq!(f("T_depth_image_t")["depth"][5], i64::from(i16::MIN));
    assert_eq!(f("T_foothold_analysis_t")["max_height_m"][1], "NaN");
    assert_eq!(f("T_foothold_analysis_t")["obstacles"][1]["height_m"], 0.05 * 3.0);
    assert_eq!(f("T_swing_plan_t")["reason"], "ünïcode ok");
    assert_eq!(f("T_joint_trajectory_t")["joint_names"][3], "right_knee");
    assert_eq!(f("T_joint_trajectory_t")["q"][6][3], 6.0);
    assert_eq!(f("T_gait_state_t")["double_support"], true);
    assert_eq!(f("T_planner_status_t")["frames_received"], 1_i64 << 40);
    assert_eq!(f("T_point_cloud_t")["n"], 1000);
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Clouds of 437 000 points: 5.2 MB, 81 fragments.
const BIG: usize = 437_000;

#[test]
fn python_publishes_rust_decodes() {
    outer("inner_python_to_rust", &[("EXO_LCM_POINTS", "3".into())]);
}

#[test]
fn five_mb_cloud_python_to_rust() {
    outer(
        "inner_python_to_rust",
        &[("EXO_LCM_POINTS", BIG.to_string().into())],
    );
}

#[test]
#[ignore = "runs inside the network namespace made by python_publishes_rust_decodes"]
fn inner_python_to_rust() {
    assert_in_netns();
    let tk = inside();
    let n: usize = std::env::var("EXO_LCM_POINTS").unwrap().parse().unwrap();
    let lcm = Lcm::new(BIG_BUF_URL).unwrap();
    let sub = lcm
        .subscribe("EXO_POINT_CLOUD", SubscribeOptions::latest())
        .unwrap();
    let _peer = tk
        .python(&format!(
            r#"
import time, lcm, exo
lc = lcm.LCM("{URL}")
m = exo.point_cloud_t()
m.utime = 42
m.frame_id = "from_python"
m.n = {n}
m.points = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]] + [[-1.5, 0.25, 1e-3]] * ({n} - 2)
data = m.encode()
for _ in range(300):
    lc.publish("EXO_POINT_CLOUD", data)
    time.sleep(0.2)
"#
        ))
        .unwrap();
    let m = sub.recv_timeout(WAIT).expect("no message from Python");
    let msg: PointCloudT = m.decode().unwrap();
    assert_eq!(
        (msg.utime, msg.frame_id.as_str(), msg.n as usize),
        (42, "from_python", n)
    );
    assert_eq!(msg.points[1], [4.0, 5.0, 6.0]);
    assert_eq!(msg.points[n - 1], [-1.5, 0.25, 1e-3]);
    let s = lcm.stats();
    assert_eq!(s.udpm.malformed, 0);
    println!("FIGURE received {} bytes; {:?}", m.data.len(), s.udpm);
}

#[test]
fn five_mb_cloud_rust_to_python() {
    outer("inner_big_rust_to_python", &[]);
}

#[test]
#[ignore = "runs inside the network namespace made by five_mb_cloud_rust_to_python"]
fn inner_big_rust_to_python() {
    assert_in_netns();
    let tk = inside();
    let mut peer = tk
        .python(&format!(
            r#"
import hashlib, lcm, exo
lc = lcm.LCM("{BIG_BUF_URL}")
done = []
def h(ch, data):
    m = exo.point_cloud_t.decode(data)
    print(m.n, m.frame_id, list(m.points[-1]), hashlib.sha256(data).hexdigest())
    done.append(1)
lc.subscribe("EXO_POINT_CLOUD", h)
print("ready")
while not done:
    lc.handle_timeout(100)
"#
        ))
        .unwrap();
    let rx = lines(&mut peer);
    expect_line(&rx, "ready");
    let msg = sample_cloud(BIG);
    let bytes = msg.encode().unwrap();
    assert!(bytes.len() > 5_000_000);
    let lcm = Lcm::new(URL).unwrap();
    // A handle that listens elsewhere skips the cloud's fragments instead of buffering them.
    let bystander = Lcm::new(URL).unwrap();
    let _other = bystander.subscribe("OTHER", SubscribeOptions::default()).unwrap();
    let deadline = Instant::now() + WAIT;
    let got = loop {
        assert!(
            Instant::now() < deadline,
            "the Python subscriber never got the cloud"
        );
        lcm.publish("EXO_POINT_CLOUD", &bytes).unwrap();
        if let Ok(l) = rx.recv_timeout(Duration::from_millis(1000)) {
            break l;
        }
    };
    let last = msg.points[BIG - 1];
    let want = format!(
        "{BIG} camera_optical [{}, {}, {}] {}",
        f64::from(last[0]),
        f64::from(last[1]),
        f64::from(last[2]),
        sha256_hex(&bytes)
    );
    assert_eq!(got, want);
    // The bystander's receive thread counts what it skipped: wait for it, bounded.
    let deadline = Instant::now() + WAIT;
    while bystander.stats().udpm.unwanted == 0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let b = bystander.stats().udpm;
    println!("FIGURE bystander: {b:?}");
    assert!(b.unwanted >= 1, "{b:?}");
    assert_eq!((b.messages, b.dropped), (0, 0), "{b:?}");
}

/// SHA-256 by the system's `sha256sum` (one digest per test; not worth a crate).
fn sha256_hex(bytes: &[u8]) -> String {
    let p = std::env::temp_dir().join(format!("exo-sha-{}", std::process::id()));
    std::fs::write(&p, bytes).unwrap();
    let out = output_within(Command::new("sha256sum").arg(&p), WAIT).unwrap();
    std::fs::remove_file(&p).unwrap();
    String::from_utf8(out.stdout)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .to_owned()
}

#[test]
fn lcm_logger_records_rust_traffic() {
    outer("inner_logger", &[]);
}

#[test]
#[ignore = "runs inside the network namespace made by lcm_logger_records_rust_traffic"]
fn inner_logger() {
    assert_in_netns();
    let tk = inside();
    let dir = tempdir("logger");
    let log = dir.join("rust.lcmlog");
    let _logger = Peer(
        Command::new(tk.bin.join("lcm-logger"))
            .args(["-q", "-f", "--flush-interval=10", &format!("--lcm-url={URL}")])
            .arg(&log)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let sent: Vec<(String, Vec<u8>)> = samples()
        .into_iter()
        .map(|(t, b)| (format!("T_{t}"), b))
        .collect();
    let lcm = Lcm::new(URL).unwrap();
    let started_us = lcm_transport::now_utime();
    // Publish every message until the log holds each at least once (a datagram may be
    // lost; the logger gives no acknowledgement, so the log itself is polled).
    let deadline = Instant::now() + WAIT;
    let events = loop {
        assert!(
            Instant::now() < deadline,
            "lcm-logger did not record every message"
        );
        for (ch, b) in &sent {
            lcm.publish(ch, b).unwrap();
        }
        std::thread::sleep(Duration::from_millis(300));
        let Ok(bytes) = std::fs::read(&log) else { continue };
        // The logger may be mid-record; parse the complete records only.
        let events = parse_complete(&bytes);
        let have: BTreeSet<&str> = events.iter().map(|e| e.channel.as_str()).collect();
        if sent.iter().all(|(ch, _)| have.contains(ch.as_str())) {
            break events;
        }
    };
    for (k, e) in events.iter().enumerate() {
        let (_, want) = sent.iter().find(|(ch, _)| *ch == e.channel).unwrap();
        assert_eq!(&e.data, want, "{}", e.channel);
        assert_eq!(e.event_number, k as i64);
    }
    // liblcm stamps each message with its receive time; seen here, two datagrams sent
    // back to back were stamped 29 µs out of order (kernel receive timestamps). The log
    // must still be in time order to within a millisecond and inside this test's run.
    const REORDER_US: i64 = 1_000;
    let window = (started_us - 1_000_000)..=(lcm_transport::now_utime() + 1_000_000);
    for e in &events {
        assert!(
            window.contains(&e.timestamp_us),
            "{} stamped {} outside {window:?}",
            e.channel,
            e.timestamp_us
        );
    }
    let backwards: Vec<String> = events
        .windows(2)
        .filter(|w| w[0].timestamp_us > w[1].timestamp_us + REORDER_US)
        .map(|w| {
            format!(
                "#{} {} at {} then #{} {} at {}",
                w[0].event_number,
                w[0].channel,
                w[0].timestamp_us,
                w[1].event_number,
                w[1].channel,
                w[1].timestamp_us
            )
        })
        .collect();
    assert!(backwards.is_empty(), "timestamps go backwards: {backwards:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn parse_complete(bytes: &[u8]) -> Vec<eventlog::Event> {
    match eventlog::parse(bytes) {
        Ok(e) => e,
        Err(eventlog::LogError::Truncated { offset, .. }) => eventlog::parse(&bytes[..offset]).unwrap(),
        Err(e) => panic!("lcm-logger wrote a malformed log: {e}"),
    }
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("exo-interop-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn lcm_logplayer_replays_our_log_to_python() {
    outer("inner_logplayer", &[]);
}

#[test]
#[ignore = "runs inside the network namespace made by lcm_logplayer_replays_our_log_to_python"]
fn inner_logplayer() {
    assert_in_netns();
    let tk = inside();
    let dir = tempdir("logplayer");
    let log = dir.join("ours.lcmlog");
    let sent = samples();
    {
        let w = Lcm::new(&format!("file://{}?mode=w", log.display())).unwrap();
        for (t, b) in &sent {
            w.publish(&format!("T_{t}"), b).unwrap();
        }
    }
    let mut peer = tk
        .python(&format!(
            r#"
import hashlib, lcm, exo, sys
lc = lcm.LCM("{URL}")
want = {n}
got = {{}}
def h(ch, data):
    cls = getattr(exo, ch[2:])
    if ch not in got:
        got[ch] = cls.decode(data).encode() == data
        print(ch, got[ch])
lc.subscribe("T_.*", h)
print("ready")
while len(got) < want:
    lc.handle_timeout(100)
print("done")
"#,
            n = sent.len()
        ))
        .unwrap();
    let rx = lines(&mut peer);
    expect_line(&rx, "ready");
    let mut got = BTreeSet::new();
    let deadline = Instant::now() + WAIT;
    'replay: loop {
        assert!(Instant::now() < deadline, "Python got only {got:?}");
        let ok = output_within(
            Command::new(tk.bin.join("lcm-logplayer"))
                .args(["-s", "10", &format!("--lcm-url={URL}")])
                .arg(&log),
            WAIT,
        )
        .unwrap()
        .status
        .success();
        assert!(ok, "lcm-logplayer failed on our log");
        while let Ok(l) = rx.recv_timeout(Duration::from_millis(500)) {
            if l == "done" {
                break 'replay;
            }
            let (ch, same) = l.split_once(' ').unwrap();
            assert_eq!(same, "True", "{ch}: Python decoded it differently");
            got.insert(ch.to_owned());
        }
    }
    let want: BTreeSet<String> = sent.iter().map(|(t, _)| format!("T_{t}")).collect();
    assert_eq!(got, want);
    std::fs::remove_dir_all(&dir).unwrap();
}
