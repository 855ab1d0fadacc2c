//! Native LCM transports: `udpm://` multicast, `file://` event logs and `memq://`,
//! with liblcm's URLs and wire format. It moves bytes; the message types live in
//! `lcm-types`.
//!
//! - [`Lcm`] is the handle a process opens on a URL ([`url`]): publish bytes or typed
//!   messages, subscribe to channel patterns with bounded, drop-oldest queues ([`queue`]).
//! - [`udpm`] is the datagram format with its bounded, overflow-safe reassembly;
//!   [`socket`] puts it on multicast sockets.
//! - [`recycle`] keeps message buffers and channel names, so a steady stream of messages
//!   is received, delivered and published without allocating.
//! - [`eventlog`] reads and writes the event logs of lcm-logger and lcm-logplayer.

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub mod eventlog;
mod lcm;
#[cfg(feature = "official-lcm")]
pub mod official;
pub mod queue;
pub mod recycle;
pub mod socket;
pub mod udpm;
pub mod url;

pub use lcm::{Lcm, Stats, TransportError, now_utime};
pub use queue::{Doorbell, Overflow, Received, SubscribeOptions, Subscription};
pub use url::{Url, UrlError};

/// A channel name as a pattern that matches exactly it.
pub fn escape(channel: &str) -> String {
    regex::escape(channel)
}
