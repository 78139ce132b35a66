//! End to end in a real terminal: `celcap annotate` in tmux at 160x48; place a joint with the
//! keys, another with an SGR mouse click, nudge one, flip a bit, quit with `q`; check the exit
//! status and the saved session. Skipped (with a message) when tmux is not installed.

use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{bin, have_tmux, make_session, start_annotate, SESSION};

use celcap::session::{BitSource, FrameSource, Session, SessionFile};
use celcap::tui::app::{Action, App};
use celcap::tui::keymap::Keymap;
use celcap::tui::store::MemoryStore;

#[test]
fn annotate_in_tmux_places_nudges_flips_and_quits() {
    if !have_tmux() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rc = dir.path().join("rc");
    let (tmux, path, _) = start_annotate(
        dir.path(),
        "e2e",
        "",
        &format!("echo $rc > '{}'", rc.display()),
    );
    // Inside tmux the picture is in half blocks.
    let screen = tmux.wait_for("▀");
    assert!(screen.contains("frame 0/2"), "{screen}");

    // Keys: place Hips at the cursor (the picture's centre).
    tmux.keys(&["Enter"]);
    tmux.wait_for("19 not placed yet");
    // The mouse: an SGR click at column 61, row 21 (1-based) places Spine there.
    tmux.literal("\x1b[<0;61;21M");
    tmux.literal("\x1b[<0;61;21m");
    tmux.wait_for("18 not placed yet");
    // Back to Spine, nudge it two pixels right and one down, flip its bit.
    tmux.keys(&["BTab", "Right", "Right", "Down", "f"]);
    tmux.wait_for("Spine: ");
    tmux.keys(&["?"]);
    let help = tmux.wait_for("near/far");
    assert!(help.contains("undo") && help.contains("scale"), "{help}");
    // Any key closes the help (not Escape: Escape then q in quick succession reads as alt-q).
    tmux.keys(&["Space"]);
    let t = Instant::now();
    while tmux.capture().contains("any other key closes") {
        assert!(t.elapsed() < Duration::from_secs(30), "help did not close");
        std::thread::sleep(Duration::from_millis(100));
    }
    tmux.keys(&["q"]);
    tmux.wait_for_file(&rc);
    assert_eq!(std::fs::read_to_string(&rc).unwrap().trim(), "0");

    // Where the click lands, from the same layout.
    let sk = celcap::skeleton::load_skeleton("human").unwrap();
    let s = Session::new(SessionFile::new("human", FrameSource::default()), sk, 3);
    let mut probe = App::new(
        Box::new(MemoryStore::new(s, vec![dir.path().join("frames/f0.png")])),
        Keymap::defaults(),
    );
    probe.update(Action::Resize {
        width: 160,
        height: 48,
    });
    let click = probe.viewport().to_px(60, 20).unwrap();

    let saved = celcap::session::file::read(&path).unwrap();
    let hips = saved.mark(0, "Hips").expect("Hips saved");
    assert_eq!(hips.at, Some([254.0, 301.0]));
    let spine = saved.mark(0, "Spine").expect("Spine saved");
    let at = spine.at.unwrap();
    assert!(
        (at[0] - (click[0] + 2.0)).abs() < 2e-3,
        "{at:?} vs click {click:?}"
    );
    assert!(
        (at[1] - (click[1] + 1.0)).abs() < 2e-3,
        "{at:?} vs click {click:?}"
    );
    assert!(
        matches!(spine.depth, Some((_, BitSource::User))),
        "{spine:?}"
    );
    assert!(saved.is_key(0));
}

#[test]
fn annotate_without_a_terminal_exits_2_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = make_session(dir.path());
    let o = Command::new(bin())
        .arg("annotate")
        .arg(&path)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("terminal") && err.contains("shot.yaml"),
        "{err}"
    );
}

#[test]
fn sigterm_restores_the_terminal_and_saves_the_session() {
    if !have_tmux() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rc = dir.path().join("rc");
    let (tmux, path, pid) = start_annotate(
        dir.path(),
        "term",
        "",
        &format!("echo $rc > '{}'; echo AFTER", rc.display()),
    );
    tmux.keys(&["Enter"]);
    tmux.wait_for("19 not placed yet");
    let pid: String = std::fs::read_to_string(&pid).unwrap().trim().to_string();
    let st = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(st.success());
    let screen = tmux.wait_for("AFTER");
    // The alternate screen is gone: the UI's frame is no longer drawn.
    assert!(!screen.contains("not placed yet"), "{screen}");
    assert!(screen.contains("saved"), "{screen}");
    // The session file itself holds the edit (saved, not only journaled).
    let saved = celcap::session::file::read(&path).unwrap();
    assert_eq!(
        saved.mark(0, "Hips").and_then(|m| m.at),
        Some([254.0, 301.0])
    );
}

/// Whether a process has ended (gone, or a zombie nobody reaped yet).
fn has_ended(pid: &str) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        // "pid (comm) S ...": the state follows the last ')'.
        Ok(s) => s
            .rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
    }
}

#[test]
fn a_panic_restores_the_terminal_prints_the_message_and_saves_the_session() {
    if !have_tmux() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rc = dir.path().join("rc");
    let stty = dir.path().join("stty");
    let (tmux, path, _) = start_annotate(
        dir.path(),
        "panic",
        "CELCAP_TEST_PANIC=1",
        &format!(
            "stty -a > '{}'; echo $rc > '{}'; echo AFTER",
            stty.display(),
            rc.display()
        ),
    );
    tmux.keys(&["Enter"]);
    tmux.wait_for("19 not placed yet");
    // The test-only key that panics inside the running UI.
    tmux.keys(&["F12"]);
    let screen = tmux.wait_for("AFTER");
    let code: i32 = std::fs::read_to_string(&rc)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_ne!(code, 0, "{screen}");
    // The terminal is back: the alternate screen left (the UI's frame gone), the panic message
    // and the outcome on the normal screen, the line discipline cooked again.
    let alt = tmux.cmd(&["display", "-p", "-t", SESSION, "#{alternate_on}"]);
    assert_eq!(String::from_utf8_lossy(&alt.stdout).trim(), "0", "{screen}");
    assert!(!screen.contains("not placed yet"), "{screen}");
    assert!(
        screen.contains("panicked") && screen.contains("F12 panics on purpose"),
        "{screen}"
    );
    assert!(
        screen.contains("internal error") && screen.contains("the session was saved"),
        "{screen}"
    );
    let modes = std::fs::read_to_string(&stty).unwrap();
    let words: Vec<&str> = modes.split_whitespace().collect();
    assert!(
        words.contains(&"icanon") && words.contains(&"echo"),
        "raw mode left on: {modes}"
    );
    // The edit is in the session file itself.
    let saved = celcap::session::file::read(&path).unwrap();
    assert_eq!(
        saved.mark(0, "Hips").and_then(|m| m.at),
        Some([254.0, 301.0])
    );
}

#[test]
fn when_the_terminal_goes_away_celcap_exits_and_keeps_the_edit() {
    if !have_tmux() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (tmux, path, pid) = start_annotate(dir.path(), "gone", "", "true");
    tmux.keys(&["Enter"]);
    tmux.wait_for("19 not placed yet");
    let pid = std::fs::read_to_string(&pid).unwrap().trim().to_string();
    assert!(!has_ended(&pid));
    // The terminal goes away under it.
    let o = tmux.cmd(&["kill-server"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = Instant::now();
    while !has_ended(&pid) {
        assert!(
            t.elapsed() < Duration::from_secs(8),
            "celcap (pid {pid}) still runs {:?} after its terminal went away",
            t.elapsed()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // The edit is kept: the session as the next run sees it (file and journal) has it.
    let (s, _, _, _) = celcap::session::store::load_current(&path).unwrap();
    assert_eq!(
        s.file.mark(0, "Hips").and_then(|m| m.at),
        Some([254.0, 301.0])
    );
    // And the UI saw the hang-up itself and saved on its way out (the file holds the edit, the
    // lock is released): not the watchdog ending a loop stuck in a read that spins on EIO (it
    // leaves the edit to the journal).
    let saved = celcap::session::file::read(&path).unwrap();
    assert_eq!(
        saved.mark(0, "Hips").and_then(|m| m.at),
        Some([254.0, 301.0]),
        "the session file was not saved on the way out"
    );
    assert!(!celcap::session::store::lock_path(&path).exists());
}
