//! A steady stream over udpm allocates nothing per message (dhat's counting allocator,
//! the receive thread counted too): an 848×480 cloud (4.9 MB in 75 fragments) and a small
//! message, published, reassembled, delivered to a subscription and decoded into kept
//! messages, round after round. Inside a private network namespace. A round in which a
//! datagram was lost (the message sent again, or a partial one dropped) is not counted,
//! and another is run: the lost message's buffer, held until its partial is dropped, is
//! not the steady state.
//!
//! Buffers reserved with [`Lcm::reserve_buffers`] take the frames held at once, however
//! many of them up to the reservation, without allocating.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::time::{Duration, Instant};

use lcm_transport::official::{assert_in_netns, run_inner_test};
use lcm_transport::{Lcm, Received, SubscribeOptions, Subscription};
use lcm_types::exo::{GaitStateT, PointCloudT};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

/// Room for a whole cloud's fragments while the receive thread drains them.
const URL: &str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";

/// Every wait ends by this deadline, with a message.
const DEADLINE: Duration = Duration::from_secs(60);

/// Rounds before counting: buffers grow on the first ones.
const WARM_ROUNDS: usize = 3;

/// Rounds counted.
const COUNTED_ROUNDS: usize = 5;

#[test]
fn a_steady_udpm_stream_allocates_nothing() {
    run_inner_test("inner_udpm_steady_state", &[]);
}

/// Publishes `m` (again each second: a datagram may be lost) until it comes back on
/// `sub`, decoded into `kept` with the same stamp; returns how many times it was sent.
fn round_trip<M: lcm_types::Message>(
    lcm: &Lcm,
    channel: &str,
    m: &M,
    sub: &Subscription,
    kept: &mut M,
    stamp: fn(&M) -> i64,
) -> usize {
    round_trip_held(lcm, channel, m, sub, kept, stamp).0
}

/// [`round_trip`], and the message received (its buffer held while it is).
fn round_trip_held<M: lcm_types::Message>(
    lcm: &Lcm,
    channel: &str,
    m: &M,
    sub: &Subscription,
    kept: &mut M,
    stamp: fn(&M) -> i64,
) -> (usize, Received) {
    let start = Instant::now();
    for sent in 1.. {
        assert!(start.elapsed() < DEADLINE, "{channel} never came back");
        lcm.publish_message(channel, m).unwrap();
        let asked = Instant::now();
        while asked.elapsed() < Duration::from_secs(1) {
            if let Some(r) = sub.recv_timeout(Duration::from_millis(50)) {
                r.decode_into(kept).unwrap();
                if stamp(kept) == stamp(m) {
                    return (sent, r);
                }
            }
        }
    }
    unreachable!("the loop returns or fails at the deadline")
}

/// A handle on [`URL`] with its latest-only subscriptions to `CLOUD` and `GAIT`, and an
/// 848×480 cloud to send.
fn stream() -> (Lcm, Subscription, Subscription, PointCloudT) {
    let lcm = Lcm::new(URL).unwrap();
    let clouds = lcm.subscribe("CLOUD", SubscribeOptions::latest()).unwrap();
    let gaits = lcm.subscribe("GAIT", SubscribeOptions::latest()).unwrap();
    let n: usize = 848 * 480;
    let cloud = PointCloudT {
        utime: 0,
        frame_id: "camera".into(),
        n: n as i32,
        points: (0..n).map(|i| [i as f32, 0.5, 2.0]).collect(),
    };
    (lcm, clouds, gaits, cloud)
}

/// Rounds with a lost datagram allowed before the test gives up.
const LOSSY_ROUNDS: usize = 20;

#[test]
#[ignore = "sends multicast: run by a_steady_udpm_stream_allocates_nothing in a namespace"]
fn inner_udpm_steady_state() {
    assert_in_netns();
    let _profiler = dhat::Profiler::builder().testing().build();
    let (lcm, clouds, gaits, mut cloud) = stream();
    let n = cloud.points.len();
    let mut gait = GaitStateT::default();
    let (mut kept_cloud, mut kept_gait) = (PointCloudT::default(), GaitStateT::default());
    let (mut per_round, mut counted, mut lossy) = ([0u64; COUNTED_ROUNDS], 0, 0);
    for k in 0.. {
        if counted == COUNTED_ROUNDS {
            break;
        }
        assert!(lossy <= LOSSY_ROUNDS, "datagrams lost in {lossy} rounds");
        let dropped = lcm.udpm_counters().dropped;
        let before = dhat::HeapStats::get().total_blocks;
        cloud.utime = k as i64 + 1;
        cloud.points[k % n][1] = -(k as f32);
        gait.utime = k as i64 + 1;
        let sent = round_trip(&lcm, "CLOUD", &cloud, &clouds, &mut kept_cloud, |m| m.utime)
            + round_trip(&lcm, "GAIT", &gait, &gaits, &mut kept_gait, |m| m.utime);
        let after = dhat::HeapStats::get().total_blocks;
        assert_eq!(kept_cloud, cloud, "round {k}: the cloud as sent");
        if sent > 2 || lcm.udpm_counters().dropped != dropped {
            lossy += 1;
        } else if k >= WARM_ROUNDS {
            per_round[counted] = after - before;
            counted += 1;
        }
    }
    assert_eq!(per_round, [0; COUNTED_ROUNDS], "allocations per round");
    // The reception counts alone are those of the whole stats, read between two reads.
    let early = lcm.udpm_counters();
    let s = lcm.stats();
    let late = lcm.udpm_counters();
    assert!(
        s.udpm.messages >= 2 * (WARM_ROUNDS + COUNTED_ROUNDS) as u64,
        "{s:?}"
    );
    assert!(
        (early.messages..=late.messages).contains(&s.udpm.messages)
            && (early.datagrams..=late.datagrams).contains(&s.udpm.datagrams),
        "{early:?} {s:?} {late:?}"
    );
}

#[test]
fn reserved_buffers_take_the_frames_held_at_once() {
    run_inner_test("inner_udpm_reserved_buffers", &[]);
}

/// Frames held at once in the reserved buffers.
const HELD: usize = 3;

#[test]
#[ignore = "sends multicast: run by reserved_buffers_take_the_frames_held_at_once in a namespace"]
fn inner_udpm_reserved_buffers() {
    assert_in_netns();
    let _profiler = dhat::Profiler::builder().testing().build();
    let (lcm, clouds, gaits, mut cloud) = stream();
    let bytes = lcm_types::Message::encode(&cloud).unwrap().len();
    let (mut kept_cloud, mut gait, mut kept_gait) = (
        PointCloudT::default(),
        GaitStateT::default(),
        GaitStateT::default(),
    );
    let mut stamp = 0;
    let mut next = |m: &mut i64| {
        stamp += 1;
        *m = stamp;
    };
    // Warm: the channels' names, the kept messages, a buffer of each size.
    next(&mut cloud.utime);
    round_trip(&lcm, "CLOUD", &cloud, &clouds, &mut kept_cloud, |m| m.utime);
    let mut lossy = 0;
    let allocated = loop {
        assert!(lossy <= LOSSY_ROUNDS, "datagrams lost in {lossy} tries");
        lcm.reserve_buffers(HELD, bytes);
        // The receive thread reserves between two messages:
        // done once two messages sent after the call have come back.
        for _ in 0..2 {
            next(&mut gait.utime);
            round_trip(&lcm, "GAIT", &gait, &gaits, &mut kept_gait, |m| m.utime);
        }
        // Each frame held (its message kept) while the next is reassembled.
        let mut held = Vec::with_capacity(HELD);
        let dropped = lcm.udpm_counters().dropped;
        let before = dhat::HeapStats::get().total_blocks;
        let mut sent = 0;
        for _ in 0..HELD {
            next(&mut cloud.utime);
            let (times, r) = round_trip_held(&lcm, "CLOUD", &cloud, &clouds, &mut kept_cloud, |m| m.utime);
            sent += times;
            held.push(r);
        }
        let after = dhat::HeapStats::get().total_blocks;
        let distinct =
            (0..HELD).all(|i| (0..i).all(|j| !std::sync::Arc::ptr_eq(&held[i].data, &held[j].data)));
        assert!(distinct, "{HELD} frames held in {HELD} buffers");
        drop(held);
        if sent > HELD || lcm.udpm_counters().dropped != dropped {
            lossy += 1;
            continue;
        }
        break after - before;
    };
    assert_eq!(allocated, 0, "allocations while {HELD} frames were held");
}
