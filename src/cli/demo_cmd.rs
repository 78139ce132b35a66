//! `celcap demo`: the terminal UI on the bundled demo shot.

use std::path::PathBuf;

use clap::Args;

use crate::error::{InputError, Result};
use crate::tui::{Graphics, RunOptions};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Start again from a fresh copy (the previous one is moved aside, not deleted).
    #[arg(long)]
    pub fresh: bool,
    /// Where the demo's working copy lives (default: the user data directory,
    /// $XDG_DATA_HOME/celcap/demo or ~/.local/share/celcap/demo).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Only build the demo and print its session's path (no terminal UI).
    #[arg(long)]
    pub prepare_only: bool,
    /// How pictures are drawn: auto, halfblocks, kitty, sixel, iterm2.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<Graphics>())]
    pub graphics: Graphics,
    /// Leave the mouse to the terminal.
    #[arg(long)]
    pub no_mouse: bool,
}

pub fn run(a: &DemoArgs) -> Result<()> {
    let dir = a
        .dir
        .clone()
        .or_else(crate::demo::default_dir)
        .ok_or_else(|| InputError::new("no home directory to keep the demo in: give --dir DIR"))?;
    let session = crate::demo::prepare(&dir, a.fresh)?;
    if a.prepare_only {
        println!("{}", session.display());
        return Ok(());
    }
    eprintln!("celcap: demo session {}", session.display());
    crate::tui::run(
        &session,
        &RunOptions {
            graphics: a.graphics,
            keys: None,
            no_mouse: a.no_mouse,
        },
    )
}
