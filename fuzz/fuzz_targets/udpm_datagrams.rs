#![no_main]
//! The input is a sequence of datagrams, each prefixed by a 2-byte big-endian length; they
//! are parsed and fed to one reassembler with small limits. No panic, no unbounded
//! buffering, and every completed message has the size its fragments announced.
use lcm_transport::udpm::{self, Datagram, Limits, Reassembler};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let mut r = Reassembler::new(Limits {
        max_message: 1 << 20,
        max_partial: 4,
        max_buffered: 2 << 20,
    });
    let mut rest = data;
    while rest.len() >= 2 {
        let n = usize::from(u16::from_be_bytes([rest[0], rest[1]])).min(rest.len() - 2);
        let d = &rest[2..2 + n];
        rest = &rest[2 + n..];
        if let Ok(parsed) = udpm::parse(d) {
            let announced = match &parsed {
                Datagram::Short { payload, .. } => payload.len(),
                Datagram::Fragment { msg_size, .. } => *msg_size as usize,
            };
            if let Some((_, payload)) = r.push(parsed) {
                assert_eq!(payload.len(), announced);
            }
        }
        assert!(r.pending() <= 4);
    }
});
