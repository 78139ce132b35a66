//! A session on disk, crash-safe: a lock file beside it (`shot.yaml.lock`, one process at a
//! time), a journal (`shot.yaml.journal`, one JSON line per edit, written and fsynced before the
//! edit is acknowledged), and atomic saves (temporary file, fsync, rename) that clear the journal.
//! Opening replays a leftover journal, so `kill -9` at any moment loses no acknowledged edit.
//!
//! # Durability, and the deferred sync of the terminal UI
//!
//! An edit is safe from two different failures at two different moments:
//! - from the *process* dying (a crash, a panic, `kill -9`, the terminal going away) once the
//!   journal line has been written: `write(2)` on the journal (an unbuffered `File`) has returned,
//!   so the bytes are in the kernel's page cache, and the kernel writes them out whether or not
//!   the process still exists;
//! - from the *machine* dying (power loss, a kernel crash) once the line has also been fsynced.
//!
//! By default [`SessionStore::apply`], [`undo`](SessionStore::undo) and
//! [`redo`](SessionStore::redo) do both before returning, so a caller (the CLI, tests, scripts)
//! that got `Ok` has the edit on disk. The terminal UI instead calls
//! [`set_deferred_sync(true)`](SessionStore::set_deferred_sync): an edit is written before it
//! returns (so before it is painted: nothing shown is lost to a crash of the process), and the
//! fsync is left to [`sync`](SessionStore::sync), which the UI's loop calls right after painting
//! and before it reads the next key. The fsync (a few milliseconds on an ordinary disk) is then
//! off the keystroke-to-screen path; the price is a window of about that long after each paint
//! in which a power loss (not a process crash) could lose the edit just shown. Saving, closing
//! (drop) and turning the deferral off sync as well.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::error::{Error, InputError, Result};

use super::file::{base_dir, load_session_skeleton, parse, to_yaml};
use super::source::{resolve, FramePictures};
use super::{Edit, Session, SessionFile};

/// Changes older than this are saved by [`SessionStore::save_if_due`].
pub const AUTOSAVE_AFTER: Duration = Duration::from_secs(3);

/// An open session file: the session in memory, its lock, its journal. Make every change through
/// [`apply`](Self::apply), [`undo`](Self::undo) and [`redo`](Self::redo) (not `session.apply`),
/// or it is not journaled.
#[derive(Debug)]
pub struct SessionStore {
    pub session: Session,
    pub path: PathBuf,
    /// The pictures of the frames (empty without a frame source).
    pub pictures: FramePictures,
    /// How old unsaved changes get before [`save_if_due`](Self::save_if_due) saves them.
    pub autosave_after: Duration,
    lock: Lock,
    journal: File,
    journal_path: PathBuf,
    /// When the oldest unsaved change was made.
    dirty_since: Option<Instant>,
    /// Edits are written at once but fsynced by [`sync`](Self::sync) (see the module notes).
    deferred_sync: bool,
    /// Journal lines written and not yet fsynced.
    unsynced: bool,
}

/// What opening found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OpenReport {
    /// Journal edits replayed (left by a run that ended without saving).
    pub replayed: usize,
    /// Things the user should be told (a stale lock recovered, a damaged journal line, joints the
    /// skeleton lacks, missing pictures).
    pub warnings: Vec<String>,
}

/// One journal line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
enum Entry {
    Apply {
        edit: Edit,
    },
    /// `edit` is the inverse that was applied.
    Undo {
        edit: Edit,
    },
    Redo {
        edit: Edit,
    },
}

pub fn lock_path(path: &Path) -> PathBuf {
    sibling(path, "lock")
}

pub fn journal_path(path: &Path) -> PathBuf {
    sibling(path, "journal")
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(".");
    s.push(suffix);
    PathBuf::from(s)
}

/// An exclusive OS lock (flock / LockFileEx) on the lock file, released by the OS when the
/// process dies: a lock file nobody holds is stale and taken over.
#[derive(Debug)]
struct Lock {
    file: Option<File>,
    path: PathBuf,
}

impl Lock {
    fn acquire(session: &Path, warnings: &mut Vec<String>) -> Result<Lock> {
        let path = lock_path(session);
        for _ in 0..5 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| Error::io(&path, e))?;
            match try_lock(&file) {
                Ok(true) => {}
                Ok(false) => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    let holder = holder.trim();
                    return Err(InputError::new(format!(
                        "this session is already open in another process{} (lock file {}); close it there first",
                        if holder.is_empty() { String::new() } else { format!(" ({holder})") },
                        path.display()
                    ))
                    .in_file(session)
                    .into());
                }
                Err(e) => return Err(Error::io(&path, e)),
            }
            // The holder before us may have removed the file between our open and our lock:
            // then we hold a lock on a deleted file; try again.
            if !same_file(&file, &path) {
                continue;
            }
            let previous = std::fs::read_to_string(&path).unwrap_or_default();
            if !previous.trim().is_empty() {
                warnings.push(format!(
                    "recovered a stale lock ({}) left by a run that did not close the session",
                    previous.trim()
                ));
            }
            let mut f = &file;
            let me = format!("pid {}", std::process::id());
            f.set_len(0)
                .and_then(|_| f.seek(SeekFrom::Start(0)))
                .and_then(|_| f.write_all(me.as_bytes()))
                .and_then(|_| f.sync_all())
                .map_err(|e| Error::io(&path, e))?;
            return Ok(Lock {
                file: Some(file),
                path,
            });
        }
        Err(Error::Other(format!(
            "{}: could not take the lock (it keeps changing)",
            path.display()
        )))
    }
}

/// Takes an exclusive advisory lock without waiting: `Ok(false)` when another holds it.
#[cfg(unix)]
fn try_lock(file: &File) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a file descriptor we own; no memory is passed.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// Without flock: the lock file's existence is the lock (a stale one must be removed by hand).
#[cfg(not(unix))]
fn try_lock(file: &File) -> std::io::Result<bool> {
    Ok(file.metadata()?.len() == 0)
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

impl Drop for Lock {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            // Remove while still holding it, so nobody takes a lock on a file about to vanish.
            let _ = std::fs::remove_file(&self.path);
            // Closing the file releases the OS lock.
            drop(f);
        }
    }
}

/// Syncs a folder so a new or renamed entry in it survives a crash.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Writes a file atomically: temporary file beside it, fsync, rename, fsync of the folder.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], no_overwrite: bool) -> Result<()> {
    let dir = base_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| InputError::new(format!("{}: not a file name", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        if no_overwrite {
            // A hard link fails when the target exists: no race with another creator.
            std::fs::hard_link(&tmp, path)?;
            std::fs::remove_file(&tmp)?;
        } else {
            std::fs::rename(&tmp, path)?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            return Err(InputError::new("already exists; not overwriting it")
                .in_file(path)
                .into());
        }
        return Err(Error::io(path, e));
    }
    sync_dir(&dir);
    Ok(())
}

/// Loads a session (file, skeleton, pictures) without locking it: for read-only use such as
/// solving and exporting. Warnings are what the user should be told.
pub fn load(path: &Path) -> Result<(Session, FramePictures, Vec<String>)> {
    let src = crate::formats::read_text(path)?;
    let file = parse(&src).map_err(|e| e.in_file(path))?;
    build(path, file, Some(&src))
}

/// Loads a session as it currently is, without locking it: the file plus the edits of a leftover
/// journal (of a run still open or one that ended without saving), replayed in memory only.
/// Returns the session, its pictures, warnings, and how many journal edits were included.
pub fn load_current(path: &Path) -> Result<(Session, FramePictures, Vec<String>, usize)> {
    let (mut session, pictures, mut warnings) = load(path)?;
    let (entries, _, damage) = read_journal(&journal_path(path))?;
    if let Some(d) = damage {
        warnings.push(format!(
            "{}: {d}; included the edits before it",
            journal_path(path).display()
        ));
    }
    let n = entries.len();
    for e in entries {
        replay(&mut session, e);
    }
    Ok((session, pictures, warnings, n))
}

fn replay(session: &mut Session, e: Entry) {
    match e {
        Entry::Apply { edit } => {
            session.apply(edit);
        }
        Entry::Undo { edit } => {
            if session.peek_undo().map(Edit::inverse).as_ref() == Some(&edit) {
                session.undo();
            } else {
                session.apply(edit);
            }
        }
        Entry::Redo { edit } => {
            if session.peek_redo() == Some(&edit) {
                session.redo();
            } else {
                session.apply(edit);
            }
        }
    }
}

fn build(
    path: &Path,
    file: SessionFile,
    src: Option<&str>,
) -> Result<(Session, FramePictures, Vec<String>)> {
    let mut warnings = Vec::new();
    let skeleton = load_session_skeleton(path, &file, src)?;
    let pictures = match resolve(&base_dir(path), &file.source) {
        Ok(p) => p,
        Err(e) => {
            warnings.push(format!("{e} (the session opens without pictures)"));
            FramePictures::default()
        }
    };
    let mut unknown: Vec<&str> = file
        .frames
        .values()
        .flat_map(|f| f.joints.keys())
        .filter(|n| skeleton.index_of(n).is_none())
        .map(String::as_str)
        .collect();
    unknown.sort_unstable();
    unknown.dedup();
    if !unknown.is_empty() {
        warnings.push(format!(
            "joints the skeleton '{}' does not have are kept but not used: {}",
            skeleton.id,
            unknown.join(", ")
        ));
    }
    if pictures.frame_count > 0 {
        if let Some(last) = file.frames.keys().next_back() {
            if *last >= pictures.frame_count {
                warnings.push(format!(
                    "frame {last} is annotated but the pictures make only {} frames",
                    pictures.frame_count
                ));
            }
        }
    }
    let session = Session::new(file, skeleton, pictures.frame_count);
    Ok((session, pictures, warnings))
}

impl SessionStore {
    /// Opens a session for editing: takes the lock (a second process is refused; a stale lock
    /// is recovered), loads the file (a corrupt, truncated or newer file is refused and left as
    /// it is) and replays a leftover journal.
    pub fn open(path: &Path) -> Result<(SessionStore, OpenReport)> {
        let mut report = OpenReport::default();
        if !path.is_file() {
            return Err(Error::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such session file"),
            ));
        }
        let lock = Lock::acquire(path, &mut report.warnings)?;
        let (session, pictures, warnings) = load(path)?;
        report.warnings.extend(warnings);
        let jpath = journal_path(path);
        let (entries, valid_len, damage) = read_journal(&jpath)?;
        if let Some(d) = damage {
            // Keep the damaged journal for the user; replay what came before the damage.
            let keep = sibling(path, "journal.damaged");
            let _ = std::fs::copy(&jpath, &keep);
            report.warnings.push(format!(
                "{}: {d}; replayed the edits before it, kept a copy in {}",
                jpath.display(),
                keep.display()
            ));
        }
        let journal = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jpath)
            .map_err(|e| Error::io(&jpath, e))?;
        journal
            .set_len(valid_len)
            .and_then(|_| journal.sync_all())
            .map_err(|e| Error::io(&jpath, e))?;
        sync_dir(&base_dir(path));
        let mut store = SessionStore {
            session,
            path: path.to_path_buf(),
            pictures,
            autosave_after: AUTOSAVE_AFTER,
            lock,
            journal,
            journal_path: jpath,
            dirty_since: None,
            deferred_sync: false,
            unsynced: false,
        };
        for e in entries {
            replay(&mut store.session, e);
            report.replayed += 1;
        }
        if report.replayed > 0 {
            store.dirty_since = Some(Instant::now());
            report.warnings.push(format!(
                "replayed {} unsaved edit{} from the journal of a run that ended without saving",
                report.replayed,
                if report.replayed == 1 { "" } else { "s" }
            ));
        }
        Ok((store, report))
    }

    /// Creates a new session file (refusing to overwrite one) and opens it.
    pub fn create(path: &Path, file: SessionFile) -> Result<SessionStore> {
        if path.exists() {
            return Err(InputError::new("already exists; not overwriting it")
                .in_file(path)
                .into());
        }
        // Check it all loads before writing anything.
        let text = to_yaml(&file);
        parse(&text).map_err(|e| e.in_file(path))?;
        let mut warnings = Vec::new();
        let lock = Lock::acquire(path, &mut warnings)?;
        build(path, file.clone(), None)?;
        if journal_path(path).exists() {
            return Err(InputError::new(format!(
                "a journal {} from an earlier session of that name is in the way; move it away first",
                journal_path(path).display()
            ))
            .in_file(path)
            .into());
        }
        write_atomic(path, text.as_bytes(), true)?;
        drop(lock);
        let (store, _) = SessionStore::open(path)?;
        Ok(store)
    }

    fn append(&mut self, e: &Entry) -> Result<()> {
        let mut line = serde_json::to_string(e).map_err(|e| Error::Other(e.to_string()))?;
        line.push('\n');
        // One write(2) of the whole line (`File` is unbuffered): when it returns, the line is
        // the kernel's and survives this process dying.
        self.journal
            .write_all(line.as_bytes())
            .map_err(|e| Error::io(&self.journal_path, e))?;
        self.unsynced = true;
        if self.deferred_sync {
            Ok(())
        } else {
            self.sync()
        }
    }

    /// Whether edits are only written (not fsynced) before [`apply`](Self::apply),
    /// [`undo`](Self::undo) and [`redo`](Self::redo) return, the fsync left to
    /// [`sync`](Self::sync). Off by default. Turning it off syncs what is pending.
    pub fn set_deferred_sync(&mut self, deferred: bool) -> Result<()> {
        self.deferred_sync = deferred;
        if deferred {
            Ok(())
        } else {
            self.sync()
        }
    }

    /// Fsyncs the journal lines written since the last sync (nothing to do without any).
    pub fn sync(&mut self) -> Result<()> {
        if !self.unsynced {
            return Ok(());
        }
        self.journal
            .sync_data()
            .map_err(|e| Error::io(&self.journal_path, e))?;
        self.unsynced = false;
        Ok(())
    }

    /// Whether journal lines are written but not yet fsynced.
    pub fn has_unsynced(&self) -> bool {
        self.unsynced
    }

    fn touched(&mut self) {
        if self.dirty_since.is_none() {
            self.dirty_since = Some(Instant::now());
        }
    }

    /// Applies an edit; it is in the journal on disk before this returns (with
    /// [deferred sync](Self::set_deferred_sync): written to the journal, so safe from the process
    /// dying, and on disk after the next [`sync`](Self::sync)). `false`: it changed nothing (and
    /// was not recorded).
    pub fn apply(&mut self, edit: Edit) -> Result<bool> {
        if edit.is_noop() {
            return Ok(false);
        }
        edit.check()
            .map_err(|m| InputError::new(format!("edit refused: {m}")).in_file(&self.path))?;
        self.append(&Entry::Apply { edit: edit.clone() })?;
        self.session.apply(edit);
        self.touched();
        Ok(true)
    }

    /// Undoes the last edit (journaled). `false`: nothing to undo.
    pub fn undo(&mut self) -> Result<bool> {
        let Some(inv) = self.session.peek_undo().map(Edit::inverse) else {
            return Ok(false);
        };
        self.append(&Entry::Undo { edit: inv })?;
        self.session.undo();
        self.touched();
        Ok(true)
    }

    /// Redoes the last undone edit (journaled). `false`: nothing to redo.
    pub fn redo(&mut self) -> Result<bool> {
        let Some(e) = self.session.peek_redo().cloned() else {
            return Ok(false);
        };
        self.append(&Entry::Redo { edit: e })?;
        self.session.redo();
        self.touched();
        Ok(true)
    }

    /// Rewrites the session file atomically, then clears the journal.
    pub fn save(&mut self) -> Result<()> {
        let text = to_yaml(&self.session.file);
        // Never write a file that would not open again.
        parse(&text).map_err(|e| {
            Error::Other(format!(
                "{}: not saved: the session would not read back ({e}); the edits are safe in the journal",
                self.path.display()
            ))
        })?;
        write_atomic(&self.path, text.as_bytes(), false)?;
        // A crash between the rename and this leaves a journal whose edits are already in the
        // file: replaying them sets the same values again (edits set values, they do not add).
        self.journal
            .set_len(0)
            .and_then(|_| self.journal.sync_all())
            .map_err(|e| Error::io(&self.journal_path, e))?;
        self.unsynced = false;
        self.dirty_since = None;
        Ok(())
    }

    /// Saves when the oldest unsaved change is [`autosave_after`](Self::autosave_after) old.
    pub fn save_if_due(&mut self) -> Result<bool> {
        match self.dirty_since {
            Some(t) if t.elapsed() >= self.autosave_after => {
                self.save()?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// Whether there are changes not yet saved into the session file (they are in the journal).
    pub fn is_dirty(&self) -> bool {
        self.dirty_since.is_some()
    }

    /// The picture shown on a frame (holds applied); `None` without pictures or past the end.
    pub fn frame_image(&self, frame: usize) -> Option<PathBuf> {
        self.pictures.picture(frame).map(Path::to_path_buf)
    }

    /// The lock file held while the session is open.
    pub fn lock_file(&self) -> &Path {
        &self.lock.path
    }

    /// The journal beside the session.
    pub fn journal_file(&self) -> &Path {
        &self.journal_path
    }
}

impl Drop for SessionStore {
    fn drop(&mut self) {
        let _ = self.sync();
        // An empty journal of a saved session is not needed; a non-empty one holds unsaved edits
        // and stays for the next open to replay.
        if self.dirty_since.is_none()
            && self
                .journal
                .metadata()
                .map(|m| m.len() == 0)
                .unwrap_or(false)
        {
            let _ = std::fs::remove_file(&self.journal_path);
        }
    }
}

/// Reads a journal: the entries, the byte length of the valid part, and what was wrong past it
/// (a last line cut short by a crash is expected and not reported as damage).
fn read_journal(path: &Path) -> Result<(Vec<Entry>, u64, Option<String>)> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0, None)),
        Err(e) => return Err(Error::io(path, e)),
    };
    let mut r = BufReader::new(f);
    let mut entries = Vec::new();
    let mut valid = 0u64;
    let mut n = 0usize;
    loop {
        let mut buf = Vec::new();
        let got = r
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        if got == 0 {
            return Ok((entries, valid, None));
        }
        n += 1;
        let complete = buf.ends_with(b"\n");
        let parsed = std::str::from_utf8(&buf)
            .ok()
            .and_then(|s| serde_json::from_str::<Entry>(s.trim_end()).ok());
        match parsed {
            Some(e) if complete => {
                entries.push(e);
                valid += got as u64;
            }
            // A crash in the middle of the last write: that edit was never acknowledged.
            _ if !complete => return Ok((entries, valid, None)),
            _ => return Ok((entries, valid, Some(format!("line {n} is damaged")))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{FrameSource, JointMark};

    fn new_store(dir: &Path) -> SessionStore {
        let path = dir.join("shot.yaml");
        SessionStore::create(&path, SessionFile::new("human", FrameSource::default())).unwrap()
    }

    #[test]
    fn edits_survive_a_run_that_never_saved() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        let before = std::fs::read(&path).ok();
        assert!(before.is_none());
        let mut s = new_store(d.path());
        let saved = std::fs::read(&path).unwrap();
        let e = s
            .session
            .file
            .edit_joint(2, "Hips", Some(JointMark::at(10.0, 20.0)));
        assert!(s.apply(e).unwrap());
        let e = s
            .session
            .file
            .edit_joint(2, "Spine", Some(JointMark::at(10.0, 5.0)));
        s.apply(e).unwrap();
        s.undo().unwrap();
        let expect = s.session.file.clone();
        // Simulate a crash: no save, no Drop cleanup.
        std::mem::forget(s);
        // (the lock of a forgotten store is still held in this process: release it)
        let lf = lock_path(&path);
        std::fs::remove_file(&lf).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), saved);
        let (s2, rep) = SessionStore::open(&path).unwrap();
        assert_eq!(rep.replayed, 3);
        assert_eq!(s2.session.file, expect);
        assert!(s2.session.can_undo() && s2.session.can_redo());
    }

    #[test]
    fn save_clears_the_journal_and_a_second_opener_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        let mut s = new_store(d.path());
        let e = s
            .session
            .file
            .edit_joint(0, "Hips", Some(JointMark::at(1.0, 2.0)));
        s.apply(e).unwrap();
        assert!(s.is_dirty());
        let err = SessionStore::open(&path).unwrap_err();
        assert!(err.to_string().contains("already open"), "{err}");
        assert_eq!(err.exit_code(), 2);
        s.save().unwrap();
        assert!(!s.is_dirty());
        assert_eq!(std::fs::metadata(journal_path(&path)).unwrap().len(), 0);
        let file = s.session.file.clone();
        drop(s);
        assert!(!lock_path(&path).exists());
        assert!(!journal_path(&path).exists());
        let (s, rep) = SessionStore::open(&path).unwrap();
        assert_eq!(rep.replayed, 0);
        assert_eq!(s.session.file, file);
    }

    #[test]
    fn create_refuses_to_overwrite() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        std::fs::write(&path, "mine").unwrap();
        assert!(
            SessionStore::create(&path, SessionFile::new("human", FrameSource::default())).is_err()
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"mine");
    }

    #[test]
    fn a_stale_lock_is_recovered() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        drop(new_store(d.path()));
        std::fs::write(lock_path(&path), "pid 999999").unwrap();
        let (_s, rep) = SessionStore::open(&path).unwrap();
        assert!(
            rep.warnings.iter().any(|w| w.contains("stale lock")),
            "{:?}",
            rep.warnings
        );
    }

    #[test]
    fn a_torn_last_journal_line_is_dropped_and_a_damaged_one_reported() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        let mut s = new_store(d.path());
        let e = s
            .session
            .file
            .edit_joint(0, "Hips", Some(JointMark::at(1.0, 2.0)));
        s.apply(e).unwrap();
        let expect = s.session.file.clone();
        drop(s);
        let j = journal_path(&path);
        let mut text = std::fs::read_to_string(&j).unwrap();
        text.push_str("{\"op\":\"apply\",\"ed");
        std::fs::write(&j, &text).unwrap();
        let (s, rep) = SessionStore::open(&path).unwrap();
        assert_eq!(rep.replayed, 1);
        assert_eq!(s.session.file, expect);
        drop(s);
        let mut text = std::fs::read_to_string(&j).unwrap();
        text.push_str("garbage\n");
        let first = text.lines().next().unwrap().to_string();
        text.push_str(&first);
        text.push('\n');
        std::fs::write(&j, &text).unwrap();
        let (_s, rep) = SessionStore::open(&path).unwrap();
        assert_eq!(rep.replayed, 1);
        assert!(rep.warnings.iter().any(|w| w.contains("damaged")));
    }

    #[test]
    fn a_crash_between_the_rename_and_clearing_the_journal_is_harmless() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        let mut s = new_store(d.path());
        for (i, j) in ["Hips", "Spine", "Hips"].iter().enumerate() {
            let e = s
                .session
                .file
                .edit_joint(i, j, Some(JointMark::at(i as f64, 1.0)));
            s.apply(e).unwrap();
        }
        s.undo().unwrap();
        let e = s.session.file.edit_key(7, true);
        s.apply(e).unwrap();
        let journal = std::fs::read(journal_path(&path)).unwrap();
        s.save().unwrap();
        let expect = s.session.file.clone();
        std::mem::forget(s);
        std::fs::remove_file(lock_path(&path)).unwrap();
        // The journal of edits already saved is still there.
        std::fs::write(journal_path(&path), journal).unwrap();
        let (s, rep) = SessionStore::open(&path).unwrap();
        assert_eq!(rep.replayed, 5);
        assert_eq!(s.session.file, expect);
    }

    #[test]
    fn edits_with_values_that_cannot_be_stored_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let mut s = new_store(d.path());
        let e = s
            .session
            .file
            .edit_joint(0, "Hips", Some(JointMark::at(f64::NAN, 1.0)));
        assert!(s.apply(e).is_err());
        let e = s.session.file.edit_global_scale(Some(-1.0));
        assert!(s.apply(e).is_err());
        assert!(!s.is_dirty());
        // A mark without a position is stored as occluded, so it reads back.
        let e = s.session.file.edit_joint(
            0,
            "Hips",
            Some(JointMark {
                at: None,
                depth: Some((crate::solve::Depth::Near, crate::session::BitSource::User)),
                occluded: false,
            }),
        );
        s.apply(e).unwrap();
        s.save().unwrap();
        assert!(s.session.file.mark(0, "Hips").unwrap().occluded);
    }

    #[test]
    fn deferred_sync_writes_the_line_at_once_and_syncs_later() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("shot.yaml");
        let mut s = new_store(d.path());
        s.set_deferred_sync(true).unwrap();
        let e = s
            .session
            .file
            .edit_joint(0, "Hips", Some(JointMark::at(1.0, 2.0)));
        s.apply(e).unwrap();
        // Written (another reader sees it) though not yet synced.
        assert!(s.has_unsynced());
        let (entries, _, damage) = read_journal(&journal_path(&path)).unwrap();
        assert_eq!((entries.len(), damage), (1, None));
        s.sync().unwrap();
        assert!(!s.has_unsynced());
        s.undo().unwrap();
        assert!(s.has_unsynced());
        s.save().unwrap();
        assert!(!s.has_unsynced());
        s.redo().unwrap();
        s.set_deferred_sync(false).unwrap();
        assert!(!s.has_unsynced());
        // Durable by default again: every edit synced before it returns.
        s.undo().unwrap();
        assert!(!s.has_unsynced());
    }

    #[test]
    fn save_if_due_waits_for_changes_to_age() {
        let d = tempfile::tempdir().unwrap();
        let mut s = new_store(d.path());
        assert!(!s.save_if_due().unwrap());
        let e = s
            .session
            .file
            .edit_joint(0, "Hips", Some(JointMark::at(1.0, 2.0)));
        s.apply(e).unwrap();
        assert!(!s.save_if_due().unwrap());
        s.autosave_after = Duration::ZERO;
        assert!(s.save_if_due().unwrap());
        assert!(!s.is_dirty());
    }
}
