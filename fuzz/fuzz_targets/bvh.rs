#![no_main]
//! Any text as a BVH file (skeleton and motion): an error or data, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = std::str::from_utf8(data) {
        if let Ok(d) = celcap::skeleton::bvh::parse(s, "fuzz") {
            for f in 0..d.frame_count().min(4) {
                let _ = d.world_positions(f);
            }
        }
    }
});
