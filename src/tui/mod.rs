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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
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
    let (mut store, report) = crate::session::SessionStore::open(path)?;
    // Each edit is written to the journal before it is painted and fsynced right after the paint
    // (the loop calls `sync`): see the durability notes of `crate::session::store`.
    store.set_deferred_sync(true)?;
    run_store(Box::new(store), report.warnings, keymap, options)
}

/// Set (to `1`) by the end-to-end tests only: F12 then panics inside the running UI, to check
/// that a panic restores the terminal and saves the session. Read once, at start; not documented
/// in the help.
const TEST_PANIC_ENV: &str = "CELCAP_TEST_PANIC";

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
    let test_panic = std::env::var_os(TEST_PANIC_ENV).is_some_and(|v| v == "1");
    // The graphics query switches raw mode on and off itself: ask before taking the terminal.
    let picker = pick(options.graphics);
    enable_raw_mode().map_err(|e| Error::Other(format!("cannot use the terminal: {e}")))?;
    // From here on, every way out restores the terminal. A panic on this thread restores it
    // before the message is printed (so the message lands on the normal screen); the unwinding
    // is then caught below, and the session saved. Panics on other threads (the picture decoder
    // catches its own) do not take the terminal from the running UI.
    let ui_thread = std::thread::current().id();
    let prev_hook: Arc<PanicHook> = Arc::new(std::panic::take_hook());
    {
        let prev = prev_hook.clone();
        std::panic::set_hook(Box::new(move |info| {
            if std::thread::current().id() == ui_thread {
                restore_terminal();
                prev(info);
            }
        }));
    }
    let mut out = std::io::stdout();
    let entered = if options.no_mouse {
        execute!(out, EnterAlternateScreen, cursor::Hide)
    } else {
        execute!(out, EnterAlternateScreen, EnableMouseCapture, cursor::Hide)
    };
    if let Err(e) = entered {
        restore_terminal();
        put_back_hook(prev_hook);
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
    let mut painter = Painter::new(Images::threaded(), Encoder::new(picker));
    let beat = Arc::new(AtomicU64::new(0));
    let watchdog = Watchdog::start(stop.clone(), beat.clone());
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        event_loop(&mut app, &mut painter, &stop, &beat, test_panic)
    }));
    drop(watchdog);
    restore_terminal();
    put_back_hook(prev_hook);
    // Whatever happened, the edits written so far go to disk (a save below does it too).
    let _ = app.store.sync();
    match result {
        Ok(r) => {
            if r.is_err() && app.store.is_dirty() {
                // The terminal failed (e.g. it went away): keep the edits in the file too.
                let _ = app.store.save();
            }
            if stop.load(Ordering::SeqCst) {
                let saved = app.store.save();
                // Not eprintln: the terminal may be gone, and a failed write must not panic now.
                let _ = writeln!(
                    std::io::stderr(),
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

type PanicHook = Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send + 'static>;

/// Removes the UI's panic hook and reinstalls the one it wrapped.
fn put_back_hook(prev: Arc<PanicHook>) {
    // Dropping ours drops its clone of `prev`.
    drop(std::panic::take_hook());
    if let Ok(prev) = Arc::try_unwrap(prev) {
        std::panic::set_hook(prev);
    }
}

/// A last resort for a UI thread stuck where it cannot see `stop`: crossterm's reader retries a
/// read of the terminal that returns EOF or fails (EIO) forever, spinning. [`next_event`] checks
/// for a terminal that went away before every read, but a hang-up landing between that check and
/// crossterm's read would still spin; the SIGHUP that comes with the hang-up sets `stop`, and
/// when the loop has not come round (`beat` unchanged) 3 s after that, this thread ends the
/// process. Every edit is already in the journal (written before it was painted), so nothing is
/// lost: the next open replays it.
struct Watchdog {
    done: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watchdog {
    fn start(stop: Arc<AtomicBool>, beat: Arc<AtomicU64>) -> Watchdog {
        let done = Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let thread = std::thread::Builder::new()
            .name("celcap-watchdog".into())
            .spawn(move || {
                let mut stuck_since: Option<(Instant, u64)> = None;
                while !d2.load(Ordering::SeqCst) {
                    std::thread::park_timeout(Duration::from_millis(200));
                    if d2.load(Ordering::SeqCst) || !stop.load(Ordering::SeqCst) {
                        continue;
                    }
                    let b = beat.load(Ordering::SeqCst);
                    match stuck_since {
                        Some((t, b0)) if b0 == b => {
                            if t.elapsed() >= Duration::from_secs(3) {
                                let _ = writeln!(
                                    std::io::stderr(),
                                    "celcap: the terminal stopped answering; the edits are in the journal"
                                );
                                exit_now(1);
                            }
                        }
                        _ => stuck_since = Some((Instant::now(), b)),
                    }
                }
            })
            .ok();
        Watchdog { done, thread }
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.done.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

/// Ends the process at once, without unwinding or taking locks another thread may hold.
fn exit_now(code: i32) -> ! {
    #[cfg(unix)]
    // SAFETY: _exit takes no pointers and does not return.
    unsafe {
        libc::_exit(code)
    }
    #[cfg(not(unix))]
    std::process::exit(code)
}

/// Waits up to `timeout` for input on standard input (the terminal crossterm reads): `Ok(true)`
/// when there is some, `Ok(false)` on a timeout or a signal, an error when the terminal went away
/// (a hang-up, EOF, a read error) - the cases crossterm's reader would spin on.
#[cfg(unix)]
pub fn wait_for_input(fd: std::os::unix::io::RawFd, timeout: Duration) -> std::io::Result<bool> {
    use std::io::{Error as IoError, ErrorKind};
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
    // SAFETY: one pollfd we own, and its count.
    let r = unsafe { libc::poll(&mut p, 1, ms) };
    if r < 0 {
        let e = IoError::last_os_error();
        return if e.kind() == ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(e)
        };
    }
    if r == 0 {
        return Ok(false);
    }
    if p.revents & libc::POLLNVAL != 0 {
        return Err(IoError::new(
            ErrorKind::BrokenPipe,
            "the terminal is closed",
        ));
    }
    if p.revents & (libc::POLLHUP | libc::POLLERR) != 0 {
        return Err(IoError::new(
            ErrorKind::BrokenPipe,
            "the terminal went away (hang-up)",
        ));
    }
    if p.revents & libc::POLLIN == 0 {
        return Ok(false);
    }
    // Readable with nothing to read is EOF (raw mode: a key is at least one byte).
    let mut n: libc::c_int = 0;
    // SAFETY: FIONREAD writes one c_int to the pointer given.
    if unsafe { libc::ioctl(fd, libc::FIONREAD, &mut n) } < 0 {
        return Err(IoError::last_os_error());
    }
    if n <= 0 {
        return Err(IoError::new(
            ErrorKind::UnexpectedEof,
            "the terminal's input ended (EOF)",
        ));
    }
    Ok(true)
}

/// The next terminal event within `timeout`, if any. Never lets crossterm read a terminal that
/// went away (its reader spins on EOF and EIO): that is an error, and the UI ends (saving).
fn next_event(timeout: Duration) -> Result<Option<Event>> {
    let term_err = |e: std::io::Error| Error::Other(format!("terminal: {e}"));
    #[cfg(unix)]
    let ready = |t: Duration| {
        use std::os::unix::io::AsRawFd;
        wait_for_input(std::io::stdin().as_raw_fd(), t)
    };
    #[cfg(not(unix))]
    let ready = |t: Duration| event::poll(t);
    // What crossterm holds already (keys read together with an earlier one, a resize).
    ready(Duration::ZERO).map_err(term_err)?;
    if event::poll(Duration::ZERO).map_err(term_err)? {
        return event::read().map(Some).map_err(term_err);
    }
    if ready(timeout).map_err(term_err)? && event::poll(Duration::ZERO).map_err(term_err)? {
        return event::read().map(Some).map_err(term_err);
    }
    Ok(None)
}

fn event_loop(
    app: &mut App,
    painter: &mut Painter,
    stop: &AtomicBool,
    beat: &AtomicU64,
    test_panic: bool,
) -> Result<()> {
    let backend = ratatui::backend::CrosstermBackend::new(std::io::stdout());
    let mut terminal =
        ratatui::Terminal::new(backend).map_err(|e| Error::Other(format!("terminal: {e}")))?;
    let term_err = |e: std::io::Error| Error::Other(format!("terminal: {e}"));
    let mut dirty = true;
    let mut arrivals = painter.images.arrivals();
    let mut last_tick = Instant::now();
    loop {
        beat.fetch_add(1, Ordering::SeqCst);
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
        // The screen is out; now the fsync of the edits it shows (they were written to the
        // journal before the paint), before the next event is read.
        if let Err(e) = app.store.sync() {
            app.status = format!("journal sync failed: {e}");
            dirty = true;
        }
        let fps = app.session().file.source.fps;
        let period = Duration::from_secs_f64(1.0 / if fps > 0.0 { fps.min(120.0) } else { 24.0 });
        let timeout = if app.playing {
            period.saturating_sub(last_tick.elapsed())
        } else {
            Duration::from_millis(100)
        };
        if let Some(ev) = next_event(timeout)? {
            if test_panic
                && matches!(ev, Event::Key(k) if k.code == event::KeyCode::F(12) && k.kind == KeyEventKind::Press)
            {
                panic!("{TEST_PANIC_ENV}: F12 panics on purpose (a test of the panic path)");
            }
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

#[cfg(all(test, unix))]
mod tests {
    use super::wait_for_input;
    use std::time::Duration;

    fn pipe() -> (libc::c_int, libc::c_int) {
        let mut fds = [0 as libc::c_int; 2];
        // SAFETY: pipe writes two descriptors into the array.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        (fds[0], fds[1])
    }

    fn close(fd: libc::c_int) {
        // SAFETY: closing a descriptor this test opened.
        unsafe { libc::close(fd) };
    }

    #[test]
    fn input_waits_reads_and_reports_eof_as_the_terminal_gone() {
        let (r, w) = pipe();
        assert!(!wait_for_input(r, Duration::from_millis(20)).unwrap());
        // SAFETY: one byte from a live buffer.
        assert_eq!(unsafe { libc::write(w, b"q".as_ptr().cast(), 1) }, 1);
        assert!(wait_for_input(r, Duration::ZERO).unwrap());
        let mut b = [0u8; 1];
        // SAFETY: one byte into a live buffer.
        assert_eq!(unsafe { libc::read(r, b.as_mut_ptr().cast(), 1) }, 1);
        close(w);
        // At EOF: an error at once, not a wait and not "ready" (crossterm would spin on it).
        let e = wait_for_input(r, Duration::from_secs(5)).unwrap_err();
        assert!(
            matches!(
                e.kind(),
                std::io::ErrorKind::BrokenPipe | std::io::ErrorKind::UnexpectedEof
            ),
            "{e}"
        );
        close(r);
    }

    #[test]
    fn a_hung_up_pseudo_terminal_is_the_terminal_gone() {
        // SAFETY: plain libc pty calls on descriptors this test owns.
        unsafe {
            let m = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY);
            assert!(m >= 0);
            assert_eq!(libc::grantpt(m), 0);
            assert_eq!(libc::unlockpt(m), 0);
            let name = libc::ptsname(m);
            assert!(!name.is_null());
            let s = libc::open(name, libc::O_RDWR | libc::O_NOCTTY);
            assert!(s >= 0);
            assert!(!wait_for_input(s, Duration::from_millis(20)).unwrap());
            close(m);
            assert!(wait_for_input(s, Duration::from_secs(5)).is_err());
            close(s);
        }
    }
}
