//! Hostile frame pictures: a truncated PNG, a decompression bomb (a PNG that claims 60000 x 60000
//! pixels), a JPEG that is not one. Reading them is an error naming the file, exit 2, no panic,
//! and no attempt to allocate what the header claims.

use std::io::Write;

use assert_cmd::Command;

mod common;
use common::png_chunk;

fn bomb_png() -> Vec<u8> {
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut ihdr = Vec::new();
    ihdr.extend(60_000u32.to_be_bytes());
    ihdr.extend(60_000u32.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8-bit RGBA
    png_chunk(&mut png, b"IHDR", &ihdr);
    // A tiny deflate stream of zeros: the header alone claims 14 GB.
    png_chunk(
        &mut png,
        b"IDAT",
        &[0x78, 0x9c, 0x63, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01],
    );
    png_chunk(&mut png, b"IEND", &[]);
    png
}

fn session_over(dir: &std::path::Path, picture: &str, bytes: &[u8]) -> std::path::PathBuf {
    std::fs::File::create(dir.join(picture))
        .unwrap()
        .write_all(bytes)
        .unwrap();
    let s = dir.join("shot.yaml");
    std::fs::write(
        &s,
        format!(
            "format: celcap-session/1\nskeleton: human\nsource:\n  frames: {picture}\n  fps: 24.0\nframes:\n  0:\n    key: true\n    joints:\n      Hips: 100.0 100.0\n      Spine: 100.0 80.0\n# end of celcap session\n"
        ),
    )
    .unwrap();
    s
}

#[test]
fn hostile_pictures_are_refused_cleanly() {
    let real = std::fs::read("tests/data/drawings/char1/texture.png").unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("bomb.png", bomb_png()),
        ("truncated.png", real[..real.len() / 3].to_vec()),
        (
            "notreally.jpg",
            b"\xff\xd8\xff\xe0 this is not a JPEG".to_vec(),
        ),
        ("empty.png", Vec::new()),
    ];
    for (name, bytes) in cases {
        let dir = tempfile::tempdir().unwrap();
        let s = session_over(dir.path(), name, &bytes);
        let out = dir.path().join("out.png");
        let o = Command::cargo_bin("celcap")
            .unwrap()
            .arg("render")
            .arg(&s)
            .args(["--side-by-side", "--frames", "0", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: the message names the picture: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

/// The terminal UI reads the same pictures (headers for the layout, then the decode): each of
/// the corpus's bad pictures draws as a message in the frame view, never a panic.
#[test]
fn hostile_pictures_in_the_terminal_ui_show_an_error() {
    use celcap::session::{FrameSource, Session, SessionFile};
    use celcap::tui::app::{Action, App};
    use celcap::tui::images::{Encoder, Images};
    use celcap::tui::keymap::Keymap;
    use celcap::tui::store::MemoryStore;
    use celcap::tui::view::{self, Painter};
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad/images");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 6);
    for picture in files {
        let sk = celcap::skeleton::load_skeleton("human").unwrap();
        let file = SessionFile::new(
            "human",
            FrameSource {
                frame_count: Some(1),
                ..FrameSource::default()
            },
        );
        let store = MemoryStore::new(Session::new(file, sk, 1), vec![picture.clone()]);
        let mut app = App::new(Box::new(store), Keymap::defaults());
        let mut painter = Painter::new(Images::synchronous(), Encoder::halfblocks());
        for (w, h) in [(200, 60), (40, 12), (1, 1)] {
            app.update(Action::Resize {
                width: w,
                height: h,
            });
            app.load_dims();
            let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
            t.draw(|f| view::draw(f, &app, &mut painter)).unwrap();
            if w == 200 {
                let text: String = t
                    .backend()
                    .buffer()
                    .content()
                    .iter()
                    .map(|c| c.symbol())
                    .collect();
                assert!(
                    text.contains("cannot read the picture"),
                    "{}: {text}",
                    picture.display()
                );
            }
        }
    }
}
