//! The seam between the terminal UI and where a session lives: the UI edits through [`Store`], so
//! the journaled file store and an in-memory one (tests, benchmarks) are interchangeable.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::session::{Edit, Session};

/// What the UI needs from a session's storage.
pub trait Store {
    fn session(&self) -> &Session;
    /// Applies an edit (for a file store: journaled before this returns, so safe from the process
    /// dying; fsynced by [`sync`](Self::sync) if the store defers that). False: it changed nothing.
    fn apply(&mut self, edit: Edit) -> Result<bool>;
    fn undo(&mut self) -> Result<bool>;
    fn redo(&mut self) -> Result<bool>;
    fn save(&mut self) -> Result<()>;
    fn save_if_due(&mut self) -> Result<bool>;
    /// Makes the edits written so far durable (fsyncs a journal that defers it; the UI's loop
    /// calls this after painting, before the next event). Nothing to do for other stores.
    fn sync(&mut self) -> Result<()>;
    /// Whether the session file lags behind the edits (they are still safe in the journal).
    fn is_dirty(&self) -> bool;
    /// The picture shown on a frame.
    fn frame_image(&self, frame: usize) -> Option<PathBuf>;
    /// The session file (for the title), if any.
    fn path(&self) -> Option<&Path>;
}

/// A session in memory, with optional pictures (one per frame).
pub struct MemoryStore {
    pub session: Session,
    pub images: Vec<PathBuf>,
    pub saves: usize,
}

impl MemoryStore {
    pub fn new(session: Session, images: Vec<PathBuf>) -> MemoryStore {
        MemoryStore {
            session,
            images,
            saves: 0,
        }
    }
}

impl Store for MemoryStore {
    fn session(&self) -> &Session {
        &self.session
    }
    fn apply(&mut self, edit: Edit) -> Result<bool> {
        Ok(self.session.apply(edit))
    }
    fn undo(&mut self) -> Result<bool> {
        Ok(self.session.undo().is_some())
    }
    fn redo(&mut self) -> Result<bool> {
        Ok(self.session.redo().is_some())
    }
    fn save(&mut self) -> Result<()> {
        self.saves += 1;
        Ok(())
    }
    fn save_if_due(&mut self) -> Result<bool> {
        Ok(false)
    }
    fn sync(&mut self) -> Result<()> {
        Ok(())
    }
    fn is_dirty(&self) -> bool {
        false
    }
    fn frame_image(&self, frame: usize) -> Option<PathBuf> {
        if self.images.is_empty() {
            None
        } else {
            self.images.get(frame.min(self.images.len() - 1)).cloned()
        }
    }
    fn path(&self) -> Option<&Path> {
        None
    }
}

impl Store for crate::session::SessionStore {
    fn session(&self) -> &Session {
        &self.session
    }
    fn apply(&mut self, edit: Edit) -> Result<bool> {
        crate::session::SessionStore::apply(self, edit)
    }
    fn undo(&mut self) -> Result<bool> {
        crate::session::SessionStore::undo(self)
    }
    fn redo(&mut self) -> Result<bool> {
        crate::session::SessionStore::redo(self)
    }
    fn save(&mut self) -> Result<()> {
        crate::session::SessionStore::save(self)
    }
    fn save_if_due(&mut self) -> Result<bool> {
        crate::session::SessionStore::save_if_due(self)
    }
    fn sync(&mut self) -> Result<()> {
        crate::session::SessionStore::sync(self)
    }
    fn is_dirty(&self) -> bool {
        crate::session::SessionStore::is_dirty(self)
    }
    fn frame_image(&self, frame: usize) -> Option<PathBuf> {
        crate::session::SessionStore::frame_image(self, frame)
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.path)
    }
}
