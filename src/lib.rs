//! celcap: hand-drawn (cel) animation to 3D skeletal motion.
//!
//! Layers: [`solve`] (the paper's maths, no I/O) and [`skeleton`] (the model and its plugins) at
//! the bottom; [`formats`] reads and writes files; the command line sits on top.

pub mod cli;
pub mod demo;
pub mod error;
pub mod export;
pub mod formats;
pub mod guard;
pub mod render;
pub mod retarget;
pub mod session;
pub mod shot;
pub mod skeleton;
pub mod solve;
pub mod synth;
pub mod tui;

pub use error::{Error, InputError, Result};
