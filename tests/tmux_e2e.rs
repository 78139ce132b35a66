//! End to end in a real terminal: `celcap annotate` in tmux at 160x48; place a joint with the
//! keys, another with an SGR mouse click, nudge one, flip a bit, quit with `q`; check the exit
//! status and the saved session. Skipped (with a message) when tmux is not installed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use celcap::session::{BitSource, FrameSource, Session, SessionFile};
use celcap::tui::app::{Action, App};
use celcap::tui::keymap::Keymap;
use celcap::tui::store::MemoryStore;

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_celcap"))
}

fn have_tmux() -> bool {
    let ok = Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if ok && !null_is_a_device() {
        // tmux's server cannot start without it ("server exited unexpectedly").
        eprintln!("SKIPPED: /dev/null is not a character device (something replaced it with a file), so tmux cannot start");
        return false;
    }
    ok
}

#[cfg(unix)]
fn null_is_a_device() -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::metadata("/dev/null").is_ok_and(|m| m.file_type().is_char_device())
}

#[cfg(not(unix))]
fn null_is_a_device() -> bool {
    true
}

struct Tmux {
    socket: String,
    /// An empty configuration (the user's is not read).
    conf: PathBuf,
}

impl Tmux {
    fn cmd(&self, args: &[&str]) -> std::process::Output {
        Command::new("tmux")
            .args(["-L", &self.socket, "-f"])
            .arg(&self.conf)
            .args(args)
            .output()
            .expect("tmux runs")
    }

    fn capture(&self) -> String {
        String::from_utf8_lossy(&self.cmd(&["capture-pane", "-p", "-t", "e2e"]).stdout).into_owned()
    }

    fn wait_for(&self, what: &str) -> String {
        let t = Instant::now();
        loop {
            let s = self.capture();
            if s.contains(what) {
                return s;
            }
            if t.elapsed() > Duration::from_secs(30) {
                panic!("timed out waiting for {what:?}; the screen:\n{s}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn keys(&self, keys: &[&str]) {
        let mut a = vec!["send-keys", "-t", "e2e"];
        a.extend_from_slice(keys);
        assert!(self.cmd(&a).status.success());
    }

    fn literal(&self, text: &str) {
        assert!(self
            .cmd(&["send-keys", "-t", "e2e", "-l", text])
            .status
            .success());
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]);
    }
}

fn make_session(dir: &Path) -> PathBuf {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let pic =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/drawings/char1/texture.png");
    for i in 0..3 {
        std::fs::copy(&pic, frames.join(format!("f{i}.png"))).unwrap();
    }
    let path = dir.join("shot.yaml");
    std::fs::write(
        &path,
        "format: celcap-session/1\nskeleton: human\nsource:\n  frames: frames\n  fps: 12\n# end of celcap session\n",
    )
    .unwrap();
    path
}

#[test]
fn annotate_in_tmux_places_nudges_flips_and_quits() {
    if !have_tmux() {
        eprintln!("SKIPPED: tmux is not installed (the end-to-end terminal test needs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = make_session(dir.path());
    let rc = dir.path().join("rc");
    let conf = dir.path().join("tmux.conf");
    std::fs::write(&conf, "").unwrap();
    let tmux = Tmux {
        socket: format!("celcap-e2e-{}", std::process::id()),
        conf,
    };
    let script = format!(
        "cd '{}' && env XDG_CONFIG_HOME='{}' '{}' annotate shot.yaml; echo $? > '{}'; sleep 60",
        dir.path().display(),
        dir.path().display(),
        bin().display(),
        rc.display()
    );
    let o = tmux.cmd(&[
        "new-session",
        "-d",
        "-s",
        "e2e",
        "-x",
        "160",
        "-y",
        "48",
        &script,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tmux.wait_for("20 not placed yet");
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
    let t = Instant::now();
    while !rc.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "celcap did not quit: {}",
            tmux.capture()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(100));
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
        eprintln!("SKIPPED: tmux is not installed (the end-to-end terminal test needs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = make_session(dir.path());
    let rc = dir.path().join("rc");
    let pid = dir.path().join("pid");
    let conf = dir.path().join("tmux.conf");
    std::fs::write(&conf, "").unwrap();
    let tmux = Tmux {
        socket: format!("celcap-e2e-term-{}", std::process::id()),
        conf,
    };
    // The inner shell execs celcap, so the pid it writes is celcap's.
    let script = format!(
        "cd '{}' && env XDG_CONFIG_HOME='{}' sh -c 'echo $$ > pid; exec \"$0\" annotate shot.yaml' '{}'; echo $? > '{}'; echo AFTER; sleep 60",
        dir.path().display(),
        dir.path().display(),
        bin().display(),
        rc.display()
    );
    let o = tmux.cmd(&[
        "new-session",
        "-d",
        "-s",
        "e2e",
        "-x",
        "160",
        "-y",
        "48",
        &script,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tmux.wait_for("20 not placed yet");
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

/// Starts `celcap annotate shot.yaml` in a tmux session `e2e` at 160x48, exec'd from an inner
/// shell that writes its pid (so the pid is celcap's); `env` is put before the command, `after`
/// runs in the pane once celcap has exited (its status is in `$rc`). Returns the server, the
/// session path and the pid file.
fn start_annotate(dir: &Path, tag: &str, env: &str, after: &str) -> (Tmux, PathBuf, PathBuf) {
    let path = make_session(dir);
    let pid = dir.join("pid");
    let conf = dir.join("tmux.conf");
    std::fs::write(&conf, "").unwrap();
    let tmux = Tmux {
        socket: format!("celcap-e2e-{tag}-{}", std::process::id()),
        conf,
    };
    let script = format!(
        "cd '{}' && env XDG_CONFIG_HOME='{}' {env} sh -c 'echo $$ > pid; exec \"$0\" annotate shot.yaml' '{}'; rc=$?; {after}; sleep 60",
        dir.display(),
        dir.display(),
        bin().display(),
    );
    let o = tmux.cmd(&[
        "new-session",
        "-d",
        "-s",
        "e2e",
        "-x",
        "160",
        "-y",
        "48",
        &script,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tmux.wait_for("20 not placed yet");
    (tmux, path, pid)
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
        eprintln!("SKIPPED: tmux is not installed (the end-to-end terminal test needs it)");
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
    let alt = tmux.cmd(&["display", "-p", "-t", "e2e", "#{alternate_on}"]);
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
        eprintln!("SKIPPED: tmux is not installed (the end-to-end terminal test needs it)");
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
