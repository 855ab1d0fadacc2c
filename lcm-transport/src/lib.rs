//! Native LCM transports: `udpm://` multicast, `file://` event logs and `memq://`,
//! with liblcm's URLs and wire format. It moves bytes; the message types live in
//! `lcm-types`.
