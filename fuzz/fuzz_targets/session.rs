#![no_main]
//! Any text as a celcap-session/1 file: an error or a session that writes back and reads again.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    if let Ok(f) = celcap::session::file::parse(s) {
        let again = celcap::session::file::to_yaml(&f);
        assert!(celcap::session::file::parse(&again).is_ok());
    }
});
