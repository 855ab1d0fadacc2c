#![no_main]
//! Whatever parses as an event log writes back to exactly the input.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(events) = lcm_transport::eventlog::parse(data) {
        let mut back = Vec::new();
        for e in &events {
            lcm_transport::eventlog::write(e, &mut back).expect("a parsed event must write");
        }
        assert_eq!(back, data);
    }
});
