#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    exoplan_fuzz::decode_round_trip::<lcm_types::exo::SimStatusT>(data);
});
