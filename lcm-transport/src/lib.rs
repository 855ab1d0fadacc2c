//! Native LCM transports: `udpm://` multicast, `file://` event logs and `memq://`,
//! with liblcm's URLs and wire format. It moves bytes; the message types live in
//! `lcm-types`.
//!
//! So far: the event-log format ([`eventlog`]) and the udpm datagram format with its
//! fragment reassembly ([`udpm`]), without sockets.

pub mod eventlog;
pub mod socket;
pub mod udpm;
