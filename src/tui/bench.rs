//! `celcap bench-tui` (hidden): the terminal UI's speed figures, on a generated shot of 2000
//! 1920x1080 PNG frames in a temporary folder. Measures
//! - opening the session to the first painted screen (and to the first screen with the picture),
//! - resident memory at its peak,
//! - bytes written to the terminal for one joint nudge at 160x48 with the picture in half blocks,
//! - keystroke to painted screen as the UI does it (the edit written to the journal, the shot
//!   re-solved, the screen diffed and written), then what the journal's fsync after the paint
//!   costs (the loop does it before reading the next key), and for comparison the old order
//!   (fsync before the paint);
//! - the same with the session in memory (the UI's own cost).

use std::cell::Cell;
use std::io::Write;
use std::path::Path;
use std::rc::Rc;
use std::time::{Duration, Instant};

use ratatui::backend::CrosstermBackend;
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};

use super::app::{Action, App};
use super::commands::CommandId;
use super::images::{Encoder, Images};
use super::keymap::Keymap;
use super::view::{self, Painter};
use crate::error::{Error, Result};
use crate::session::{FrameSource, JointMark, SessionFile, SessionStore};

/// Counts the bytes written to the "terminal".
#[derive(Clone, Default)]
pub struct Counter(pub Rc<Cell<usize>>);

impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.set(self.0.get() + buf.len());
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A terminal of a fixed size that writes to a byte counter.
pub fn counting_terminal(w: u16, h: u16) -> Result<(Terminal<CrosstermBackend<Counter>>, Counter)> {
    let c = Counter::default();
    let t = Terminal::with_options(
        CrosstermBackend::new(c.clone()),
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, w, h)),
        },
    )
    .map_err(|e| Error::Other(format!("terminal: {e}")))?;
    Ok((t, c))
}

/// A test picture: a paper-like gradient with some strokes, so it compresses like a drawing scan.
pub fn test_picture(w: u32, h: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        let base = 235 - ((x + y) % 97) as u8 / 8;
        let stroke = (x as i64 - w as i64 / 2).abs() < 6 || ((x * 7 + y * 3) % 311) < 3;
        if stroke {
            image::Rgb([40, 40, 60])
        } else {
            image::Rgb([base, base, base.saturating_sub(8)])
        }
    })
}

/// Writes `n` frames (one PNG, linked `n` times) and a session naming them; returns its path.
pub fn make_shot(dir: &Path, n: usize, w: u32, h: u32) -> Result<std::path::PathBuf> {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).map_err(|e| Error::io(&frames, e))?;
    let first = frames.join("f0000.png");
    test_picture(w, h)
        .save(&first)
        .map_err(|e| Error::Other(format!("{}: {e}", first.display())))?;
    for i in 1..n {
        let p = frames.join(format!("f{i:04}.png"));
        if std::fs::hard_link(&first, &p).is_err() {
            std::fs::copy(&first, &p).map_err(|e| Error::io(&p, e))?;
        }
    }
    let mut file = SessionFile::new(
        "human",
        FrameSource {
            frames: Some("frames".into()),
            fps: 24.0,
            ..FrameSource::default()
        },
    );
    // The rest pose on frame 0, so there is something to solve and draw.
    let sk = crate::skeleton::load_skeleton("human")?;
    let rest = sk.rest_positions();
    let ppu = h as f64 / 2.5;
    let fa = file.frames.entry(0).or_default();
    fa.key = true;
    for (j, p) in rest.iter().enumerate() {
        fa.joints.insert(
            sk.name(j).to_string(),
            JointMark::at(w as f64 / 2.0 + p.x * ppu, h as f64 * 0.45 - p.y * ppu),
        );
    }
    let path = dir.join("shot.yaml");
    drop(SessionStore::create(&path, file)?);
    Ok(path)
}

/// Peak resident memory of this process, in MB (Linux).
pub fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = l.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

pub fn run(frames: usize) -> Result<String> {
    let tmp = std::env::temp_dir().join(format!("celcap-bench-tui-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    let out = (|| -> Result<String> {
        let t = Instant::now();
        let path = make_shot(&tmp, frames, 1920, 1080)?;
        let gen = t.elapsed();
        let mut report = format!(
            "shot: {frames} frames of 1920x1080 PNG ({} KB each), generated in {:.1} s\n",
            std::fs::metadata(tmp.join("frames/f0000.png"))
                .map(|m| m.len() / 1024)
                .unwrap_or(0),
            gen.as_secs_f64()
        );

        // Open to first paint.
        let t0 = Instant::now();
        let (mut store, _) = SessionStore::open(&path)?;
        // As `celcap annotate` opens it.
        store.set_deferred_sync(true)?;
        let mut app = App::new(Box::new(store), Keymap::defaults());
        app.update(Action::Resize {
            width: 160,
            height: 48,
        });
        let mut painter = Painter::new(Images::threaded(), Encoder::halfblocks());
        let (mut term, bytes) = counting_terminal(160, 48)?;
        let draw = |term: &mut Terminal<CrosstermBackend<Counter>>,
                    app: &mut App,
                    painter: &mut Painter|
         -> Result<()> {
            app.load_dims();
            term.draw(|f| view::draw(f, app, painter))
                .map(|_| ())
                .map_err(|e| Error::Other(format!("terminal: {e}")))
        };
        draw(&mut term, &mut app, &mut painter)?;
        let first_paint = t0.elapsed();
        // Until the picture is on screen.
        let first = app.store.frame_image(0);
        while first
            .as_ref()
            .is_some_and(|p| painter.images.get(p).is_none())
            && t0.elapsed() < Duration::from_secs(20)
        {
            std::thread::sleep(Duration::from_millis(1));
        }
        draw(&mut term, &mut app, &mut painter)?;
        let picture_paint = t0.elapsed();
        report += &format!(
            "open to first paint: {:.1} ms; to the first paint with the picture: {:.1} ms\n",
            first_paint.as_secs_f64() * 1e3,
            picture_paint.as_secs_f64() * 1e3
        );

        // Nudges: bytes and keystroke to paint.
        let right =
            CommandId::by_name("nudge_right").ok_or_else(|| Error::Other("no nudge".into()))?;
        let left =
            CommandId::by_name("nudge_left").ok_or_else(|| Error::Other("no nudge".into()))?;
        // Let the prefetch settle so it does not compete.
        std::thread::sleep(Duration::from_millis(500));
        draw(&mut term, &mut app, &mut painter)?;
        // A full repaint: what a fresh terminal gets.
        let full = {
            let (mut fresh, fresh_bytes) = counting_terminal(160, 48)?;
            draw(&mut fresh, &mut app, &mut painter)?;
            fresh_bytes.0.get()
        };
        let mean = |v: &[Duration]| v.iter().sum::<Duration>().as_secs_f64() * 1e3 / v.len() as f64;
        let pct = |v: &[Duration], p: f64| {
            let mut v = v.to_vec();
            v.sort();
            v[((v.len() - 1) as f64 * p) as usize].as_secs_f64() * 1e3
        };
        let stats = |v: &[Duration]| {
            format!(
                "mean {:.2} ms, median {:.2} ms, 95th percentile {:.2} ms",
                mean(v),
                pct(v, 0.5),
                pct(v, 0.95)
            )
        };
        // Warm up (caches, the solver's buffers), unmeasured.
        for i in 0..40 {
            app.update(Action::Command(if i % 2 == 0 { right } else { left }));
            draw(&mut term, &mut app, &mut painter)?;
            app.store.sync()?;
        }
        // Two orders, interleaved keystroke by keystroke so the machine's load falls on both
        // alike: as the UI does it (the store defers the fsync: the edit is written to the
        // journal, the screen painted, then the journal fsynced before the next key is read), and
        // for comparison the old order (written and fsynced, then painted).
        let mut sizes = Vec::new();
        let mut times = Vec::new();
        let mut updates = Vec::new();
        let mut syncs = Vec::new();
        let mut rounds = Vec::new();
        let mut before = Vec::new();
        for i in 0..400 {
            let cmd = if i % 2 == 0 { right } else { left };
            let b0 = bytes.0.get();
            let t = Instant::now();
            if (i / 2) % 2 == 0 {
                app.update(Action::Command(cmd));
                let tu = t.elapsed();
                draw(&mut term, &mut app, &mut painter)?;
                let tp = t.elapsed();
                app.store.sync()?;
                let tr = t.elapsed();
                rounds.push(tr);
                syncs.push(tr - tp);
                times.push(tp);
                updates.push(tu);
                sizes.push(bytes.0.get() - b0);
            } else {
                app.update(Action::Command(cmd));
                app.store.sync()?;
                draw(&mut term, &mut app, &mut painter)?;
                before.push(t.elapsed());
            }
        }
        sizes.sort();
        report += &format!(
            "full repaint at 160x48: {full} bytes\n\
             one nudge at 160x48 (half blocks): median {} bytes, max {} bytes\n\
             keystroke to painted screen with the journal (the edit written, its fsync after the paint): {} \
             (of which the edit, journal write and re-solve: mean {:.2} ms)\n\
             the journal fsync after the paint: {}; paint and fsync, until the next key is read: {}\n\
             for comparison, keystroke to painted screen with the fsync before the paint: {}\n",
            sizes[sizes.len() / 2],
            sizes[sizes.len() - 1],
            stats(&times),
            mean(&updates),
            stats(&syncs),
            stats(&rounds),
            stats(&before),
        );
        // The same with the session in memory: what the UI itself costs, without the journal's
        // fsync (the disk's share).
        {
            let session = app.session().clone();
            let images: Vec<std::path::PathBuf> = (0..session.frame_count.min(8))
                .filter_map(|f| app.store.frame_image(f))
                .collect();
            let mut mem = App::new(
                Box::new(super::store::MemoryStore::new(session, images)),
                Keymap::defaults(),
            );
            mem.update(Action::Resize {
                width: 160,
                height: 48,
            });
            draw(&mut term, &mut mem, &mut painter)?;
            let mut times = Vec::new();
            let mut sizes = Vec::new();
            let mut updates = Vec::new();
            for i in 0..200 {
                let b0 = bytes.0.get();
                let t = Instant::now();
                mem.update(Action::Command(if i % 2 == 0 { right } else { left }));
                updates.push(t.elapsed());
                draw(&mut term, &mut mem, &mut painter)?;
                times.push(t.elapsed());
                sizes.push(bytes.0.get() - b0);
            }
            sizes.sort();
            report += &format!(
                "keystroke to painted screen without the journal (session in memory): {} (of which the edit and re-solve: mean {:.2} ms); median {} bytes\n",
                stats(&times),
                mean(&updates),
                sizes[sizes.len() / 2],
            );
        }
        report += &format!(
            "peak resident memory: {}\n",
            peak_rss_mb().map_or("unknown".into(), |m| format!("{m:.0} MB"))
        );
        app.store.save()?;
        Ok(report)
    })();
    let _ = std::fs::remove_dir_all(&tmp);
    out
}
