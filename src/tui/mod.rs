//! The terminal workflow, `celcap annotate SESSION`: step through frames, place and nudge joints,
//! near/far bits, root depth, segment scales, a live 3D preview.
//!
//! Layers: [`app`] is the state and a pure `update(state, Action)`; [`commands`] the command
//! table that makes the keymap ([`keymap`]) and the help; [`view`] draws; [`images`] decodes and
//! caches pictures; this module owns the terminal (raw mode, alternate screen, mouse), restoring
//! it on every exit, a panic or SIGHUP/SIGTERM included, and saving the session first.

pub mod app;
pub mod bench;
pub mod commands;
pub mod images;
pub mod keymap;
pub mod store;
pub mod view;

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ratatui::crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, Event, KeyEventKind, MouseButton, MouseEventKind,
};
use ratatui::crossterm::terminal::{
    disable_raw_mode, enable_raw_mode, EnterAlternateScreen, LeaveAlternateScreen,
};
use ratatui::crossterm::{cursor, execute};
use ratatui_image::picker::{cap_parser::QueryStdioOptions, Picker, ProtocolType};

use crate::error::{Error, InputError, Result};
use app::{Action, App};
use images::{Encoder, Images};
use keymap::{Key, Keymap};
use store::Store;
use view::Painter;

/// How pictures are sent to the terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Graphics {
    /// Ask the terminal (briefly); half blocks inside tmux or when it does not answer.
    #[default]
    Auto,
    Halfblocks,
    Kitty,
    Sixel,
    Iterm2,
}

impl std::str::FromStr for Graphics {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Ok(match s {
            "auto" => Graphics::Auto,
            "halfblocks" => Graphics::Halfblocks,
            "kitty" => Graphics::Kitty,
            "sixel" => Graphics::Sixel,
            "iterm2" => Graphics::Iterm2,
            o => {
                return Err(format!(
                    "unknown graphics '{o}' (auto, halfblocks, kitty, sixel, iterm2)"
                ))
            }
        })
    }
}

/// Options of [`run`].
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub graphics: Graphics,
    /// The key file (default: `$XDG_CONFIG_HOME/celcap/keys.yaml`).
    pub keys: Option<PathBuf>,
    /// Leave the mouse to the terminal (no clicking joints).
    pub no_mouse: bool,
}

/// Opens a session file and runs the terminal UI on it until the user quits.
pub fn run(path: &Path, options: &RunOptions) -> Result<()> {
    if !std::io::stdin().is_terminal() || !std::io::stdout().is_terminal() {
        return Err(InputError::new(
            "celcap annotate needs a terminal: standard input and output must be a tty",
        )
        .in_file(path)
        .into());
    }
    let keys_path = options.keys.clone().or_else(keymap::user_keys_path);
    let keymap = Keymap::load(keys_path.as_deref())?;
    let (store, report) = crate::session::SessionStore::open(path)?;
    run_store(Box::new(store), report.warnings, keymap, options)
}

/// Restores the terminal: leaves raw mode, the alternate screen and mouse capture.
fn restore_terminal() {
    let _ = disable_raw_mode();
    let mut out = std::io::stdout();
    let _ = execute!(out, DisableMouseCapture, LeaveAlternateScreen, cursor::Show);
    let _ = out.flush();
}

fn pick(graphics: Graphics) -> Picker {
    let in_tmux = std::env::var_os("TMUX").is_some_and(|v| !v.is_empty());
    let query = || {
        Picker::from_query_stdio_with_options(QueryStdioOptions {
            timeout_ms: 250,
            ..QueryStdioOptions::default()
        })
        .ok()
    };
    match graphics {
        Graphics::Halfblocks => Picker::halfblocks(),
        Graphics::Auto if in_tmux => Picker::halfblocks(),
        Graphics::Auto => query().unwrap_or_else(Picker::halfblocks),
        forced => {
            let mut p = query().unwrap_or_else(Picker::halfblocks);
            p.set_protocol_type(match forced {
                Graphics::Kitty => ProtocolType::Kitty,
                Graphics::Sixel => ProtocolType::Sixel,
                _ => ProtocolType::Iterm2,
            });
            p
        }
    }
}

/// Runs the UI on an open store (the demo and tests with a pseudo-terminal come in here too).
pub fn run_store(
    store: Box<dyn Store>,
    warnings: Vec<String>,
    keymap: Keymap,
    options: &RunOptions,
) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
        signal_hook::consts::SIGINT,
    ] {
        signal_hook::flag::register(sig, stop.clone())
            .map_err(|e| Error::Other(format!("cannot watch signals: {e}")))?;
    }
    // The graphics query switches raw mode on and off itself: ask before taking the terminal.
    let picker = pick(options.graphics);
    enable_raw_mode().map_err(|e| Error::Other(format!("cannot use the terminal: {e}")))?;
    // From here on, every way out restores the terminal.
    let prev_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore_terminal();
        prev_hook(info);
    }));
    let mut out = std::io::stdout();
    let entered = if options.no_mouse {
        execute!(out, EnterAlternateScreen, cursor::Hide)
    } else {
        execute!(out, EnterAlternateScreen, EnableMouseCapture, cursor::Hide)
    };
    if let Err(e) = entered {
        restore_terminal();
        return Err(Error::Other(format!("cannot use the terminal: {e}")));
    }
    let mut app = App::new(store, keymap);
    if picker.protocol_type() != ProtocolType::Halfblocks {
        let f = picker.font_size();
        app.font = (f.width.max(1), f.height.max(1));
    }
    if !warnings.is_empty() {
        app.status = warnings.join("; ");
    }
    let mut painter = Painter {
        images: Images::threaded(),
        encoder: Encoder::new(picker),
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        event_loop(&mut app, &mut painter, &stop)
    }));
    restore_terminal();
    let _ = std::panic::take_hook();
    match result {
        Ok(r) => {
            if r.is_err() && app.store.is_dirty() {
                // The terminal failed (e.g. it went away): keep the edits in the file too.
                let _ = app.store.save();
            }
            if stop.load(Ordering::SeqCst) {
                let saved = app.store.save();
                eprintln!(
                    "celcap: stopped by a signal; {}",
                    match saved {
                        Ok(()) => "the session was saved".to_string(),
                        Err(e) => format!("could not save ({e}); the edits are in the journal"),
                    }
                );
            }
            r
        }
        Err(_) => {
            let saved = app.store.save();
            Err(Error::Other(format!(
                "internal error (a bug: please report it); {}",
                match saved {
                    Ok(()) => "the session was saved".to_string(),
                    Err(e) => format!("could not save ({e}); the edits are in the journal"),
                }
            )))
        }
    }
}

fn event_loop(app: &mut App, painter: &mut Painter, stop: &AtomicBool) -> Result<()> {
    let backend = ratatui::backend::CrosstermBackend::new(std::io::stdout());
    let mut terminal =
        ratatui::Terminal::new(backend).map_err(|e| Error::Other(format!("terminal: {e}")))?;
    let term_err = |e: std::io::Error| Error::Other(format!("terminal: {e}"));
    let mut dirty = true;
    let mut arrivals = painter.images.arrivals();
    let mut last_tick = Instant::now();
    loop {
        if stop.load(Ordering::SeqCst) || app.quit {
            return Ok(());
        }
        if dirty {
            let size = terminal.size().map_err(term_err)?;
            app.update(Action::Resize {
                width: size.width,
                height: size.height,
            });
            app.load_dims();
            terminal
                .draw(|f| view::draw(f, app, painter))
                .map_err(term_err)?;
            dirty = false;
        }
        let fps = app.session().file.source.fps;
        let period = Duration::from_secs_f64(1.0 / if fps > 0.0 { fps.min(120.0) } else { 24.0 });
        let timeout = if app.playing {
            period.saturating_sub(last_tick.elapsed())
        } else {
            Duration::from_millis(100)
        };
        if event::poll(timeout).map_err(term_err)? {
            let ev = event::read().map_err(term_err)?;
            if let Some(a) = to_action(&ev) {
                app.update(a);
                dirty = true;
            }
        }
        if app.playing && last_tick.elapsed() >= period {
            last_tick = Instant::now();
            app.update(Action::Tick);
            dirty = true;
        }
        let now = painter.images.arrivals();
        if now != arrivals {
            arrivals = now;
            dirty = true;
        }
        if let Err(e) = app.store.save_if_due() {
            app.status = format!("autosave failed: {e} (edits are in the journal)");
            dirty = true;
        }
    }
}

/// A terminal event as an action.
pub fn to_action(ev: &Event) -> Option<Action> {
    match ev {
        Event::Key(k) if k.kind != KeyEventKind::Release => Some(Action::Key(Key::from_event(k))),
        Event::Mouse(m) => {
            let (col, row) = (m.column, m.row);
            match m.kind {
                MouseEventKind::Down(MouseButton::Left) => Some(Action::Click { col, row }),
                MouseEventKind::Drag(MouseButton::Left) => Some(Action::Drag { col, row }),
                MouseEventKind::Up(MouseButton::Left) => Some(Action::Release { col, row }),
                MouseEventKind::ScrollUp => Some(Action::Scroll(-1)),
                MouseEventKind::ScrollDown => Some(Action::Scroll(1)),
                _ => None,
            }
        }
        Event::Resize(width, height) => Some(Action::Resize {
            width: *width,
            height: *height,
        }),
        _ => None,
    }
}
