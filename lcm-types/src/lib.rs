//! exoplan's LCM messages: the `.lcm` schemas in `lcm/` are the source of truth for
//! every language; this crate holds their Rust types, encoding, decoding and
//! fingerprints, byte for byte as lcm-gen 1.5.3 makes them. No I/O.
//!
//! The Rust types are generated at build time from the schemas (`build.rs`, with the
//! parser, lcm-gen's fingerprint and the code generator in [`schema`]), so they cannot
//! drift from what C++ and Python stacks generate with lcm-gen from the same files.

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub mod codec;
pub mod schema;

pub use codec::{DecodeError, EncodeError, Message};

/// The `exo` package.
#[allow(clippy::all, missing_docs)]
pub mod exo {
    include!(concat!(env!("OUT_DIR"), "/exo.rs"));
}

/// The test schemas of the official LCM reference vectors (`tests/fixtures`).
#[doc(hidden)]
#[allow(clippy::all, missing_docs)]
pub mod rtest {
    include!(concat!(env!("OUT_DIR"), "/rtest.rs"));
}
