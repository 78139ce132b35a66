//! The `celcap` command: parsing and dispatch only.

use std::process::ExitCode;

fn main() -> ExitCode {
    match celcap::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("celcap: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
