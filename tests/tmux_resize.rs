//! Resize stress in a real terminal: `celcap annotate` in tmux at 160x48, a joint placed, then
//! about fifty resizes of the window to sizes down to 1x1 (and up to 300x100) with short pauses
//! and view keys (zoom, pan, orbit, frames, help) in between; back at 160x48 a nudge and `q`.
//! The process must exit 0, the pane never show a panic, and the saved session hold the edit.
//! Skipped (with a message) when tmux is not installed.

use std::time::Duration;

mod common;
use common::{have_tmux, start_annotate};

/// What a crash would leave on the pane: the panic message or the error the UI prints after one.
fn crashed(screen: &str) -> bool {
    screen.contains("panicked") || screen.contains("internal error")
}

#[test]
fn annotate_survives_a_storm_of_resizes_in_tmux() {
    if !have_tmux() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rc = dir.path().join("rc");
    let (tmux, path, _) = start_annotate(
        dir.path(),
        "resize",
        "",
        &format!("echo $rc > '{}'", rc.display()),
    );
    // Place Hips at the cursor (the picture's centre, 254, 301).
    tmux.keys(&["Enter"]);
    tmux.wait_for("19 not placed yet");

    // Sizes: the extremes, then a deterministic scatter (a small LCG) over 1..300 x 1..100.
    let mut sizes: Vec<(u16, u16)> = vec![
        (1, 1),
        (1, 48),
        (160, 1),
        (300, 100),
        (2, 2),
        (1, 100),
        (300, 1),
        (59, 11),
        (61, 13),
        (3, 3),
    ];
    let mut x: u32 = 12345;
    while sizes.len() < 50 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let w = 1 + (x >> 16) % 300;
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let h = 1 + (x >> 16) % 100;
        sizes.push((w as u16, h as u16));
    }
    // Keys that change only the view (never the session or the selected joint); `?` opens the
    // help and the next key closes it (and does nothing else).
    let view_keys = [
        "z", "Z", "H", "L", "J", "K", "a", "d", "w", "s", "v", ".", ",", "?", "End", "Home",
    ];
    for (i, &(w, h)) in sizes.iter().enumerate() {
        tmux.resize(w, h);
        std::thread::sleep(Duration::from_millis(20 + (i as u64 % 4) * 15));
        if i % 3 == 0 {
            tmux.keys(&[view_keys[i % view_keys.len()]]);
        }
        if i % 5 == 0 {
            let s = tmux.capture();
            assert!(!crashed(&s), "after resizing to {w}x{h}:\n{s}");
            assert!(!rc.exists(), "celcap exited at {w}x{h}:\n{s}");
        }
    }

    // Back to 160x48: out of any help (`v` closes it, or resets the 3D view), first frame, no
    // zoom; then select Hips (placed) and nudge it one pixel right.
    tmux.resize(160, 48);
    tmux.keys(&["v"]);
    std::thread::sleep(Duration::from_millis(200));
    tmux.keys(&["Home", "Z", "Z", "Z", "Z", "Z", "Z"]);
    let screen = tmux.wait_for("19 not placed yet");
    assert!(screen.contains("frame 0/2"), "{screen}");
    assert!(!crashed(&screen), "{screen}");
    tmux.keys(&["BTab"]);
    tmux.wait_for("Hips");
    tmux.keys(&["Right"]);
    tmux.wait_for("Hips at 255.0, 301.0");
    tmux.keys(&["q"]);
    tmux.wait_for_file(&rc);
    let screen = tmux.capture();
    assert!(!crashed(&screen), "{screen}");
    assert_eq!(
        std::fs::read_to_string(&rc).unwrap().trim(),
        "0",
        "{screen}"
    );

    let saved = celcap::session::file::read(&path).unwrap();
    assert_eq!(
        saved.mark(0, "Hips").and_then(|m| m.at),
        Some([255.0, 301.0]),
        "the nudge is saved"
    );
}
