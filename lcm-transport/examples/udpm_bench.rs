//! udpm latency and throughput on loopback, ours beside the official LCM 1.5.3 (liblcm
//! through its Python bindings) in the same run, inside a private network namespace.
//!
//! `cargo run --release -p lcm-transport --features official-lcm --example udpm_bench [ROUNDS]`
//!
//! Latency: ping-pong between two handles (separate sockets, through the kernel), one-way
//! = round trip / 2, for 1 KB and 5 MB messages. Throughput: 1 KB messages streamed one way
//! as fast as the sender can, counted at the receiver (lost ones are reported, not retried).

#![allow(clippy::unwrap_used, clippy::print_stdout)] // a benchmark program: panics report

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lcm_transport::official::{Toolkit, in_netns};
use lcm_transport::{Lcm, SubscribeOptions};

const URL: &str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";
const FIVE_MB: usize = 5 << 20;

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    if std::env::var_os(lcm_transport::official::NETNS_MARK).is_some() {
        inside(rounds);
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tk = Toolkit::ensure(&root.join("target/tmp/lcm-official"), &root.join("lcm-types/lcm")).unwrap();
    let env: Vec<(&str, PathBuf)> = tk.env().into_iter().collect();
    let exe = std::env::current_exe().unwrap();
    let out = in_netns(&exe, &[&rounds.to_string()], &env).unwrap();
    print!("{}", String::from_utf8_lossy(&out.stdout));
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success());
}

fn inside(rounds: usize) {
    println!(
        "| implementation | 1 KB one-way median | 1 KB p99 | 5 MB one-way median | 5 MB MB/s | 1 KB stream msg/s | stream loss |"
    );
    println!("|---|---|---|---|---|---|---|");
    let (l1, p99) = rust_ping(1024, rounds);
    let (l5, _) = rust_ping(FIVE_MB, (rounds / 50).max(5));
    let (rate, loss) = rust_stream(20_000);
    row("exoplan lcm-transport", l1, p99, l5, rate, loss);
    let tk = Toolkit::from_env().unwrap();
    let out = std::process::Command::new(&tk.python)
        .args(["-c", PYTHON, URL, &rounds.to_string()])
        .env("PYTHONPATH", &tk.pytypes)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<f64> = text.split_whitespace().filter_map(|s| s.parse().ok()).collect();
    assert!(
        v.len() == 5,
        "python: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    row("liblcm 1.5.3 (Python bindings)", v[0], v[1], v[2], v[3], v[4]);
}

fn row(name: &str, l1: f64, p99: f64, l5: f64, rate: f64, loss: f64) {
    println!(
        "| {name} | {:.1} µs | {:.1} µs | {:.2} ms | {:.0} | {:.0} | {:.2} % |",
        l1 * 1e6,
        p99 * 1e6,
        l5 * 1e3,
        FIVE_MB as f64 / l5 / 1e6,
        rate,
        loss * 100.0
    );
}

/// Median and p99 one-way latency (s) over `rounds` ping-pongs of `size` bytes.
fn rust_ping(size: usize, rounds: usize) -> (f64, f64) {
    let a = Lcm::new(URL).unwrap();
    let b = Arc::new(Lcm::new(URL).unwrap());
    let pong = a.subscribe("PONG", SubscribeOptions::latest()).unwrap();
    let ping = b.subscribe("PING", SubscribeOptions::latest()).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (b2, stop2) = (Arc::clone(&b), Arc::clone(&stop));
    let echo = std::thread::spawn(move || {
        while !stop2.load(Ordering::Relaxed) {
            if let Some(m) = ping.recv_timeout(Duration::from_millis(100)) {
                b2.publish("PONG", &m.data).unwrap();
            }
        }
    });
    let mut payload = vec![0u8; size];
    let mut rtts = Vec::with_capacity(rounds);
    for i in 0..rounds + 10 {
        payload[..8].copy_from_slice(&(i as u64).to_be_bytes());
        let t = Instant::now();
        // A lost datagram is retried after 1 s; the retry's time counts.
        let got = loop {
            a.publish("PING", &payload).unwrap();
            if let Some(m) = pong.recv_timeout(Duration::from_secs(1))
                && m.data[..8] == payload[..8]
            {
                break m;
            }
        };
        assert_eq!(got.data.len(), size);
        if i >= 10 {
            rtts.push(t.elapsed().as_secs_f64() / 2.0);
        }
    }
    stop.store(true, Ordering::Relaxed);
    echo.join().unwrap();
    rtts.sort_by(f64::total_cmp);
    (rtts[rtts.len() / 2], rtts[rtts.len() * 99 / 100])
}

/// Messages per second and the fraction lost, streaming `n` 1 KB messages.
fn rust_stream(n: usize) -> (f64, f64) {
    let tx = Lcm::new(URL).unwrap();
    let rx = Lcm::new(URL).unwrap();
    let sub = rx
        .subscribe(
            "STREAM",
            SubscribeOptions {
                capacity: n,
                ..SubscribeOptions::default()
            },
        )
        .unwrap();
    let payload = vec![7u8; 1024];
    let t = Instant::now();
    for _ in 0..n {
        tx.publish("STREAM", &payload).unwrap();
    }
    let sent = t.elapsed().as_secs_f64();
    // Let the receive thread drain what the kernel queued.
    let mut last = 0;
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let now = sub.received();
        if now == last {
            break;
        }
        last = now;
    }
    (n as f64 / sent, 1.0 - last as f64 / n as f64)
}

const PYTHON: &str = r#"
import sys, time, threading, lcm
url, rounds = sys.argv[1], int(sys.argv[2])
a, b = lcm.LCM(url), lcm.LCM(url)
stop = False
def echo(ch, data):
    b.publish("PONG", data)
b.subscribe("PING", echo)
def serve():
    while not stop:
        b.handle_timeout(100)
t = threading.Thread(target=serve); t.start()
got = []
a.subscribe("PONG", lambda ch, data: got.append(data))
def ping(size, n):
    out = []
    for i in range(n + 10):
        p = i.to_bytes(8, "big") + bytes(size - 8)
        t0 = time.perf_counter()
        while True:
            del got[:]
            a.publish("PING", p)
            deadline = time.perf_counter() + 1.0
            while not got and time.perf_counter() < deadline:
                a.handle_timeout(100)
            if got and got[-1][:8] == p[:8]:
                break
        if i >= 10:
            out.append((time.perf_counter() - t0) / 2)
    out.sort()
    return out[len(out) // 2], out[len(out) * 99 // 100]
l1, p99 = ping(1024, rounds)
l5, _ = ping(5 << 20, max(rounds // 50, 5))
stop = True; t.join()
n = 20000
count = [0]
rx = lcm.LCM(url)
rx.subscribe("STREAM", lambda ch, data: count.__setitem__(0, count[0] + 1))
def drain():
    idle = 0
    while idle < 3:
        idle = 0 if rx.handle_timeout(200) > 0 else idle + 1
d = threading.Thread(target=drain); d.start()
payload = bytes(1024)
t0 = time.perf_counter()
for _ in range(n):
    a.publish("STREAM", payload)
rate = n / (time.perf_counter() - t0)
d.join()
print(l1, p99, l5, rate, 1 - count[0] / n)
"#;
