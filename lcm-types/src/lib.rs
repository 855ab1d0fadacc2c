//! exoplan's LCM messages: the `.lcm` schemas in `lcm/` are the source of truth for
//! every language; this crate holds their Rust types, encoding, decoding and
//! fingerprints, byte for byte as lcm-gen 1.5.3 makes them. No I/O.
