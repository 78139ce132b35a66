//! What several test files share: for the terminal tests, `celcap annotate` started in a tmux
//! server of its own (an empty configuration, a socket named after the test), driven with
//! send-keys and read with capture-pane; for the hostile-picture tests, PNG chunks written by hand.

#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The tmux session every test runs in.
pub const SESSION: &str = "e2e";

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_celcap"))
}

/// Whether tmux can run here; says why not when it cannot.
pub fn have_tmux() -> bool {
    let ok = Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("SKIPPED: tmux is not installed (the end-to-end terminal test needs it)");
    } else if !null_is_a_device() {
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

pub struct Tmux {
    socket: String,
    /// An empty configuration (the user's is not read).
    conf: PathBuf,
}

impl Tmux {
    pub fn cmd(&self, args: &[&str]) -> std::process::Output {
        Command::new("tmux")
            .args(["-L", &self.socket, "-f"])
            .arg(&self.conf)
            .args(args)
            .output()
            .expect("tmux runs")
    }

    pub fn capture(&self) -> String {
        String::from_utf8_lossy(&self.cmd(&["capture-pane", "-p", "-t", SESSION]).stdout)
            .into_owned()
    }

    pub fn wait_for(&self, what: &str) -> String {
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

    /// Waits until `file` exists (what the pane's script writes once celcap has exited).
    pub fn wait_for_file(&self, file: &Path) {
        let t = Instant::now();
        while !file.exists() {
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "celcap did not quit: {}",
                self.capture()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        std::thread::sleep(Duration::from_millis(100));
    }

    pub fn keys(&self, keys: &[&str]) {
        let mut a = vec!["send-keys", "-t", SESSION];
        a.extend_from_slice(keys);
        assert!(self.cmd(&a).status.success());
    }

    pub fn literal(&self, text: &str) {
        assert!(self
            .cmd(&["send-keys", "-t", SESSION, "-l", text])
            .status
            .success());
    }

    pub fn resize(&self, w: u16, h: u16) {
        let (w, h) = (w.to_string(), h.to_string());
        let o = self.cmd(&["resize-window", "-t", SESSION, "-x", &w, "-y", &h]);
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

/// A three-frame `human` session over copies of a real drawing, in `dir`.
pub fn make_session(dir: &Path) -> PathBuf {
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

/// Starts `celcap annotate shot.yaml` on [`make_session`]'s session in a tmux session at
/// 160x48, exec'd from an inner shell that writes its pid to `dir/pid` (so the pid is
/// celcap's); `env` is put before the command, `after` runs in the pane once celcap has exited
/// (its status is in `$rc`). Waits for the first screen. Returns the server, the session path
/// and the pid file.
pub fn start_annotate(dir: &Path, tag: &str, env: &str, after: &str) -> (Tmux, PathBuf, PathBuf) {
    let path = make_session(dir);
    let pid = dir.join("pid");
    let conf = dir.join("tmux.conf");
    std::fs::write(&conf, "").unwrap();
    let tmux = Tmux {
        socket: format!("celcap-{tag}-{}", std::process::id()),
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
        SESSION,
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

/// Appends a PNG chunk: length, type, data, CRC-32 of type and data.
pub fn png_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    out.extend(kind);
    out.extend(data);
    let mut crc = 0xffff_ffffu32;
    for &b in kind.iter().chain(data) {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    out.extend((!crc).to_be_bytes());
}
