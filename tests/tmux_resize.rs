//! Resize stress in a real terminal: `celcap annotate` in tmux at 160x48, a joint placed, then
//! about fifty resizes of the window to sizes down to 1x1 (and up to 300x100) with short pauses
//! and view keys (zoom, pan, orbit, frames, help) in between; back at 160x48 a nudge and `q`.
//! The process must exit 0, the pane never show a panic, and the saved session hold the edit.
//! Skipped (with a message) when tmux is not installed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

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
        String::from_utf8_lossy(&self.cmd(&["capture-pane", "-p", "-t", "rs"]).stdout).into_owned()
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
        let mut a = vec!["send-keys", "-t", "rs"];
        a.extend_from_slice(keys);
        assert!(self.cmd(&a).status.success());
    }

    fn resize(&self, w: u16, h: u16) {
        let (w, h) = (w.to_string(), h.to_string());
        let o = self.cmd(&["resize-window", "-t", "rs", "-x", &w, "-y", &h]);
        assert!(
            o.status.success(),
            "resize to {w}x{h}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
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

/// What a crash would leave on the pane: the panic message or the error the UI prints after one.
fn crashed(screen: &str) -> bool {
    screen.contains("panicked") || screen.contains("internal error")
}

#[test]
fn annotate_survives_a_storm_of_resizes_in_tmux() {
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
        socket: format!("celcap-resize-{}", std::process::id()),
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
        "rs",
        "-x",
        "160",
        "-y",
        "48",
        &script,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tmux.wait_for("20 not placed yet");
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
