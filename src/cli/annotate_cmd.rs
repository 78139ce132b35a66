//! `celcap annotate SESSION`: the terminal UI; `celcap keymap`: its keys; `celcap bench-tui`
//! (hidden): its speed figures.

use std::path::PathBuf;

use clap::Args;

use crate::error::Result;
use crate::tui::{Graphics, RunOptions};

#[derive(Debug, Args)]
pub struct AnnotateArgs {
    /// The session file (celcap-session/1 YAML).
    pub session: PathBuf,
    /// How pictures are drawn: auto (asks the terminal; half blocks in tmux or when it does not
    /// answer), halfblocks, kitty, sixel, iterm2.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<Graphics>())]
    pub graphics: Graphics,
    /// The key file (default: $XDG_CONFIG_HOME/celcap/keys.yaml).
    #[arg(long)]
    pub keys: Option<PathBuf>,
    /// Leave the mouse to the terminal.
    #[arg(long)]
    pub no_mouse: bool,
}

pub fn run(a: &AnnotateArgs) -> Result<()> {
    crate::tui::run(
        &a.session,
        &RunOptions {
            graphics: a.graphics,
            keys: a.keys.clone(),
            no_mouse: a.no_mouse,
        },
    )
}

#[derive(Debug, Args)]
pub struct KeymapArgs {
    /// Print docs/keymap.md (Markdown) instead of a plain list.
    #[arg(long)]
    pub markdown: bool,
    /// A key file to merge over the defaults (default: the user's).
    #[arg(long)]
    pub keys: Option<PathBuf>,
}

pub fn keymap(a: &KeymapArgs) -> Result<()> {
    use crate::tui::commands::{CommandId, COMMANDS};
    use crate::tui::keymap::{user_keys_path, Keymap};
    let km = if a.markdown && a.keys.is_none() {
        Keymap::defaults()
    } else {
        Keymap::load(a.keys.clone().or_else(user_keys_path).as_deref())?
    };
    let text = if a.markdown {
        km.markdown()
    } else {
        let mut s = String::new();
        for (i, c) in COMMANDS.iter().enumerate() {
            s.push_str(&format!(
                "{:<18} {:<22} {}\n",
                c.name,
                km.key_names(CommandId(i)),
                c.doc
            ));
        }
        s
    };
    crate::cli::write_output(None, &text)
}

#[derive(Debug, Args)]
pub struct BenchTuiArgs {
    /// Frames in the generated shot.
    #[arg(long, default_value_t = 2000)]
    pub frames: usize,
}

pub fn bench(a: &BenchTuiArgs) -> Result<()> {
    let r = crate::tui::bench::run(a.frames.max(1))?;
    crate::cli::write_output(None, &r)
}
