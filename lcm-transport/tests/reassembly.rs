//! A partial message whose fragments were lost does not hold its buffer: once a newer
//! message of the same sender comes, wanted or not, the older partial is dropped and
//! counted. Hand-made datagrams from one socket, inside a private network namespace.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::net::{Ipv4Addr, UdpSocket};
use std::time::{Duration, Instant};

use lcm_transport::official::{assert_in_netns, run_inner_test};
use lcm_transport::{Lcm, SubscribeOptions, udpm};

const GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 76, 67);
const PORT: u16 = 7667;

/// Every wait ends by this deadline, with a message.
const DEADLINE: Duration = Duration::from_secs(30);

#[test]
fn a_newer_message_drops_the_older_partial_one() {
    run_inner_test("inner_partial_superseded", &[]);
}

/// Sends `datagram` (again each second: it may be lost) until the handle has counted
/// `datagrams` received.
fn send(tx: &UdpSocket, datagram: &[u8], lcm: &Lcm, datagrams: u64) {
    let start = Instant::now();
    while lcm.udpm_counters().datagrams < datagrams {
        assert!(start.elapsed() < DEADLINE, "datagram {datagrams} never came");
        tx.send_to(datagram, (GROUP, PORT)).unwrap();
        let sent = Instant::now();
        while lcm.udpm_counters().datagrams < datagrams && sent.elapsed() < Duration::from_secs(1) {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

#[test]
#[ignore = "sends multicast: run by a_newer_message_drops_the_older_partial_one in a namespace"]
fn inner_partial_superseded() {
    assert_in_netns();
    let lcm = Lcm::new(&format!("udpm://{GROUP}:{PORT}?ttl=0")).unwrap();
    let wanted = lcm.subscribe("WANTED", SubscribeOptions::default()).unwrap();
    let tx = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).unwrap();
    tx.set_multicast_ttl_v4(0).unwrap();
    tx.set_multicast_loop_v4(true).unwrap();
    let big = |channel: &str, seq: u32| udpm::encode(channel, &[seq as u8; 70_000], seq).unwrap();
    let short = |channel: &str, seq: u32| udpm::encode(channel, &[seq as u8; 10], seq).unwrap().remove(0);

    // An unwanted message's second fragment alone (the first, naming its channel, lost):
    // it is buffered, as nothing says yet whose it is.
    let five = big("OTHER", 5);
    send(&tx, &five[1], &lcm, 1);
    assert_eq!(lcm.udpm_counters().dropped, 0, "a partial, not dropped yet");
    // A newer unwanted message from the same sender: the partial is lost.
    send(&tx, &short("OTHER", 6), &lcm, 2);
    let c = lcm.udpm_counters();
    assert_eq!((c.dropped, c.unwanted, c.messages), (1, 1, 0), "{c:?}");

    // A wanted message's first fragment alone, then a newer wanted message delivered.
    let seven = big("WANTED", 7);
    send(&tx, &seven[0], &lcm, 3);
    assert_eq!(lcm.udpm_counters().dropped, 1);
    send(&tx, &short("WANTED", 8), &lcm, 4);
    let got = wanted.recv_timeout(DEADLINE).unwrap();
    assert_eq!(got.data.as_slice(), &[8; 10]);
    let c = lcm.udpm_counters();
    assert_eq!((c.dropped, c.messages), (2, 1), "{c:?}");
    // Message 7's late fragment starts a partial of its own (the first is gone with 7).
    send(&tx, &seven[1], &lcm, 5);
    assert!(wanted.try_recv().is_none(), "7 never completes");
}
