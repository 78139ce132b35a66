#![no_main]
//! Any text as COCO JSON, an OpenPose frame, or an AnimatedDrawings char_cfg.yaml: never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    let _ = celcap::formats::coco::parse(s);
    let _ = celcap::formats::openpose::parse_frame(s);
    let _ = celcap::formats::char_cfg::parse(s);
});
