#![no_main]
//! Any text as celcap-positions/1: an error or frames, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    let skel = celcap::skeleton::yaml::parse(include_str!("../../skeleton_plugins/human.yaml")).unwrap();
    let _ = celcap::formats::positions::parse(s, &skel);
});
