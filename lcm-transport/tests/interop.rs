//! Interop with the official LCM 1.5.3 over udpm, inside a private network namespace
//! (`unshare -n`, loopback up with multicast, 224.0.0.0/4 routed to it: no packet leaves).
//! The test installs `lcm==1.5.3` from PyPI into a venv under the target directory and
//! generates Python types for our schemas with its lcm-gen. Lost datagrams are retried by
//! republishing until the peer answers (generous timeouts), never by relaxing a check.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use lcm_transport::socket::{Publisher, Receiver, UdpmUrl};
use lcm_types::Message;
use lcm_types::exo::PointCloudT;

const URL: &str = "udpm://239.255.76.67:7667?ttl=0";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("lcm-interop")
}

/// The venv with the official LCM, and the Python types of our schemas.
fn toolkit() -> &'static (PathBuf, PathBuf) {
    static T: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    T.get_or_init(|| {
        let venv = root().join("venv");
        let py = venv.join("bin/python");
        if !venv.join("bin/lcm-gen").exists() {
            let ok = Command::new("python3")
                .args(["-m", "venv"])
                .arg(&venv)
                .status()
                .unwrap()
                .success();
            assert!(ok, "python3 -m venv failed");
            let ok = Command::new(&py)
                .args(["-m", "pip", "install", "--quiet", "lcm==1.5.3"])
                .status()
                .unwrap()
                .success();
            assert!(ok, "pip install lcm==1.5.3 failed");
        }
        let types = root().join("py");
        std::fs::create_dir_all(&types).unwrap();
        let schemas: Vec<PathBuf> =
            std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../lcm-types/lcm"))
                .unwrap()
                .map(|e| e.unwrap().path())
                .collect();
        let ok = Command::new(venv.join("bin/lcm-gen"))
            .arg("-p")
            .arg("--ppath")
            .arg(&types)
            .args(&schemas)
            .status()
            .unwrap()
            .success();
        assert!(ok, "lcm-gen failed");
        (py, types)
    })
}

/// Runs `inner` (an ignored test of this binary) inside a fresh network namespace, with
/// clouds of `points` points.
fn in_netns(inner: &str, points: usize) {
    let (py, types) = toolkit();
    let exe = std::env::current_exe().unwrap();
    let script = format!(
        "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec '{}' --exact {inner} --ignored --nocapture --test-threads 1",
        exe.display()
    );
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", &script])
        .env("EXO_LCM_PYTHON", py)
        .env("EXO_LCM_PYTYPES", types)
        .env("EXO_LCM_POINTS", points.to_string())
        .output()
        .expect("unshare");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success() && text.contains("1 passed"),
        "{inner} in netns failed:\n{text}"
    );
}

/// A Python peer, killed when the test ends however it ends.
struct Peer(std::process::Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn python(code: &str) -> Peer {
    Peer(
        Command::new(std::env::var("EXO_LCM_PYTHON").unwrap())
            .args(["-u", "-c", code])
            .env("PYTHONPATH", std::env::var("EXO_LCM_PYTYPES").unwrap())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn points() -> usize {
    std::env::var("EXO_LCM_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000)
}

fn sample_cloud() -> PointCloudT {
    let points: Vec<Vec<f32>> = (0..points())
        .map(|i| vec![i as f32 * 0.001, -0.5, 1.0 + i as f32 * 1e-4])
        .collect();
    PointCloudT {
        utime: 1_234_567,
        frame_id: "camera_optical".into(),
        n: points.len() as i32,
        points,
    }
}

#[test]
fn rust_publishes_python_decodes() {
    in_netns("inner_rust_to_python", 1000);
}

#[test]
fn python_publishes_rust_decodes() {
    in_netns("inner_python_to_rust", 3);
}

#[test]
#[ignore = "runs inside the network namespace made by rust_publishes_python_decodes"]
fn inner_rust_to_python() {
    let mut child = python(&format!(
        r#"
import json, lcm, exo
lc = lcm.LCM("{URL}")
done = []
def h(ch, data):
    m = exo.point_cloud_t.decode(data)
    print(json.dumps({{"utime": m.utime, "frame": m.frame_id, "n": m.n, "first": list(m.points[0]), "last": list(m.points[-1])}}))
    done.append(1)
lc.subscribe("EXO_POINT_CLOUD", h)
print("ready")
while not done:
    lc.handle_timeout(100)
"#
    ));
    let mut lines = BufReader::new(child.0.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let msg = sample_cloud();
    let bytes = msg.encode().unwrap();
    let mut publisher = Publisher::new(&UdpmUrl::parse(URL).unwrap()).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in lines {
            let _ = tx.send(l.unwrap());
        }
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    let got = loop {
        assert!(Instant::now() < deadline, "the Python subscriber never answered");
        publisher.publish("EXO_POINT_CLOUD", &bytes).unwrap();
        if let Ok(line) = rx.recv_timeout(Duration::from_millis(200)) {
            break line;
        }
    };
    let v: serde_json::Value = serde_json::from_str(&got).unwrap();
    assert_eq!(v["utime"], 1_234_567);
    assert_eq!(v["frame"], "camera_optical");
    assert_eq!(v["n"], msg.n);
    let last: Vec<f64> = v["last"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let want = &msg.points[msg.points.len() - 1];
    for (a, b) in last.iter().zip(want) {
        assert_eq!(*a as f32, *b);
    }
    drop(child);
}

#[test]
#[ignore = "runs inside the network namespace made by python_publishes_rust_decodes"]
fn inner_python_to_rust() {
    let n = points();
    let mut receiver =
        Receiver::new(&UdpmUrl::parse(&format!("{URL}&recv_buf_size=16777216")).unwrap()).unwrap();
    let child = python(&format!(
        r#"
import time, lcm, exo
lc = lcm.LCM("{URL}")
m = exo.point_cloud_t()
m.utime = 42
m.frame_id = "from_python"
m.n = {n}
m.points = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]] + [[-1.5, 0.25, 1e-3]] * ({n} - 2)
for _ in range(300):
    lc.publish("EXO_POINT_CLOUD", m.encode())
    time.sleep(0.1)
"#
    ));
    let deadline = Instant::now() + Duration::from_secs(30);
    let msg = loop {
        assert!(Instant::now() < deadline, "no message from Python");
        if let Some((ch, data)) = receiver.recv(Duration::from_secs(1)).unwrap() {
            assert_eq!(ch, "EXO_POINT_CLOUD");
            break PointCloudT::decode(&data).unwrap();
        }
    };
    drop(child);
    assert_eq!(
        (msg.utime, msg.frame_id.as_str(), msg.n as usize),
        (42, "from_python", n)
    );
    assert_eq!(msg.points[1], vec![4.0, 5.0, 6.0]);
    assert_eq!(msg.points[n - 1], vec![-1.5, 0.25, 1e-3]);
}
