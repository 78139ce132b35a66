//! The `celcap` command: parsing and dispatch only.

use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    // A reader that goes away (`celcap solve shot.json | head`) ends the program quietly, as it
    // does every Unix tool, instead of making the next write to stdout panic.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default, before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match celcap::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Not eprintln: with the terminal gone, a failed write would panic.
            let _ = writeln!(std::io::stderr(), "celcap: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
