//! Shared oracles of the fuzz targets: decoding never panics, and whatever decodes
//! re-encodes to exactly the input (so no field is misread or silently altered).

use lcm_types::Message;

/// Decodes `data` as `M`; on success the re-encoding must equal the input.
pub fn decode_round_trip<M: Message>(data: &[u8]) {
    if let Ok(m) = M::decode(data) {
        let back = m.encode().expect("a decoded message must encode");
        assert_eq!(back, data, "{}: re-encoding differs from the input", M::NAME);
    }
}
