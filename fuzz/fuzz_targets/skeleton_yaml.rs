#![no_main]
//! Any text as a YAML skeleton plugin: an error or a valid skeleton, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = std::str::from_utf8(data) {
        if let Ok(sk) = celcap::skeleton::yaml::parse(s) {
            assert!(sk.validate().is_ok());
            let _ = sk.all_rigid_triples();
        }
    }
});
