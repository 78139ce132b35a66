//! Files in and out. Every reader names the file in its errors and never panics on bad input.

pub mod char_cfg;
pub mod coco;
pub mod imported;
pub mod keypoints;
pub mod openpose;
pub mod positions;

use std::path::Path;

use crate::error::{Error, InputError};

/// Largest skeleton file read, in bytes: a guard against hostile input.
pub const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Reads a text file with a size limit, naming it in every error.
pub fn read_text(path: &Path) -> Result<String, Error> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(InputError::new(format!(
            "file is too large ({} bytes; at most {MAX_FILE_BYTES})",
            meta.len()
        ))
        .in_file(path)
        .into());
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    text_of(bytes, path)
}

/// `bytes` read from `path` as text, or an error naming it.
fn text_of(bytes: Vec<u8>, path: &Path) -> Result<String, Error> {
    String::from_utf8(bytes).map_err(|e| {
        InputError::new(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
        .in_file(path)
        .into()
    })
}

/// Reads and checks a celcap-keypoints/1 file; `-` reads it from standard input (a pipeline's
/// keypoints: `... | celcap solve - --skeleton human`).
pub fn read_keypoints(path: &Path) -> Result<keypoints::KeypointsFile, Error> {
    let src = if is_stdin(path) {
        read_stdin(path)?
    } else {
        read_text(path)?
    };
    keypoints::parse(&src).map_err(|e| e.in_file(path).into())
}

/// Whether a path given on the command line means standard input (`-`).
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Standard input as text, with [`read_text`]'s limits; errors name `path` (`-`).
fn read_stdin(path: &Path) -> Result<String, Error> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::io::stdin()
        .lock()
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(InputError::new(format!(
            "standard input is too large (more than {MAX_FILE_BYTES} bytes)"
        ))
        .in_file(path)
        .into());
    }
    text_of(bytes, path)
}

/// Why a picture file is cut short where its decoder would not say so: a JPEG cut inside its
/// image data decodes without an error (the missing part grey), so a JPEG must end with its
/// end-of-image marker (within its last 4 KiB: some writers append a few bytes after it).
/// `None`: nothing found wrong (the decoder still has its say).
pub fn picture_cut_short(path: &Path) -> Option<String> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    let mut head = [0u8; 2];
    f.read_exact(&mut head).ok()?;
    if head != [0xff, 0xd8] {
        return None;
    }
    let len = f.metadata().ok()?.len();
    let tail_len = len.min(4096);
    f.seek(SeekFrom::Start(len - tail_len)).ok()?;
    let mut tail = Vec::with_capacity(tail_len as usize);
    f.take(tail_len).read_to_end(&mut tail).ok()?;
    if tail.windows(2).any(|w| w == [0xff, 0xd9]) {
        None
    } else {
        Some("the JPEG ends before its end-of-image marker (the file is cut short)".into())
    }
}
