//! The `celcap` command: parsing and dispatch only.

use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    match celcap::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Not eprintln: with the terminal gone, a failed write would panic.
            let _ = writeln!(std::io::stderr(), "celcap: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
