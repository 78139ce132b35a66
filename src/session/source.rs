//! Frame sources: the pictures of a shot (a folder or a glob of PNG/JPEG files relative to the
//! session file, in natural order: `f2.png` before `f10.png`) and held drawings (one picture shown
//! for `hold` frames, or per picture `holds`). The frame count follows from them.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use crate::error::{Error, InputError, Result};

use super::model::FrameSource;

/// The pictures of a shot and the frames each is shown on.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FramePictures {
    /// In order.
    pub pictures: Vec<PathBuf>,
    /// The first frame of each picture; `starts.len() == pictures.len()`.
    pub starts: Vec<usize>,
    /// Total frames (the sum of the holds).
    pub frame_count: usize,
}

impl FramePictures {
    /// Lays the pictures out on frames with the source's holds.
    pub fn new(pictures: Vec<PathBuf>, source: &FrameSource) -> FramePictures {
        let mut starts = Vec::with_capacity(pictures.len());
        let mut at = 0usize;
        for i in 0..pictures.len() {
            starts.push(at);
            at += source.shown_for(i);
        }
        FramePictures {
            pictures,
            starts,
            frame_count: at,
        }
    }

    /// The index of the picture shown on a frame.
    pub fn picture_index(&self, frame: usize) -> Option<usize> {
        if frame >= self.frame_count || self.pictures.is_empty() {
            return None;
        }
        Some(match self.starts.binary_search(&frame) {
            Ok(i) => i,
            Err(i) => i - 1,
        })
    }

    /// The picture shown on a frame (holds applied).
    pub fn picture(&self, frame: usize) -> Option<&Path> {
        self.picture_index(frame)
            .map(|i| self.pictures[i].as_path())
    }

    /// The frames a picture is shown on.
    pub fn frames_of(&self, picture: usize) -> std::ops::Range<usize> {
        let start = self
            .starts
            .get(picture)
            .copied()
            .unwrap_or(self.frame_count);
        let end = self
            .starts
            .get(picture + 1)
            .copied()
            .unwrap_or(self.frame_count);
        start..end
    }
}

fn is_picture(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}

/// Whether a spec is a glob (has `*`, `?` or `[`).
pub fn is_glob(spec: &str) -> bool {
    spec.contains(['*', '?', '['])
}

/// The pictures a frame spec names, relative to `base` (the session's folder): a folder (its
/// PNG/JPEG files), one picture (a single drawing), or a glob whose wildcards are in the last path component
/// (`frames/shot1_*.png`). Natural order. An error when the folder is missing or nothing matches.
pub fn list_pictures(base: &Path, spec: &str) -> Result<Vec<PathBuf>> {
    let single = base.join(spec);
    if !is_glob(spec) && single.is_file() {
        return if is_picture(&single) {
            Ok(vec![single])
        } else {
            Err(InputError::new(format!("frames '{spec}': not a PNG or JPEG picture")).into())
        };
    }
    let (dir, pattern) = if is_glob(spec) {
        let (d, pat) = match spec.rfind('/') {
            Some(i) => (&spec[..i], &spec[i + 1..]),
            None => ("", spec),
        };
        if is_glob(d) {
            return Err(InputError::new(format!(
                "frames '{spec}': wildcards are only allowed in the file name, not in folders"
            ))
            .into());
        }
        (base.join(d), Some(pat))
    } else {
        (base.join(spec), None)
    };
    let rd = std::fs::read_dir(&dir).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound || dir.exists() && !dir.is_dir() {
            Error::from(InputError::new(format!(
                "frames '{spec}': no folder {}",
                dir.display()
            )))
        } else {
            Error::io(&dir, e)
        }
    })?;
    let mut out = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(&dir, e))?;
        let path = entry.path();
        if !path.is_file() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        let keep = match pattern {
            Some(p) => glob_match(p, &name) && is_picture(&path),
            None => is_picture(&path),
        };
        if keep {
            out.push(path);
        }
    }
    out.sort_by(|a, b| {
        natural_cmp(
            &a.file_name().unwrap_or_default().to_string_lossy(),
            &b.file_name().unwrap_or_default().to_string_lossy(),
        )
    });
    if out.is_empty() {
        return Err(InputError::new(format!(
            "frames '{spec}': no PNG or JPEG pictures in {}",
            dir.display()
        ))
        .into());
    }
    Ok(out)
}

/// Resolves a session's frame source; no pictures when it names none.
pub fn resolve(base: &Path, source: &FrameSource) -> Result<FramePictures> {
    match &source.frames {
        None => Ok(FramePictures::default()),
        Some(spec) => Ok(FramePictures::new(list_pictures(base, spec)?, source)),
    }
}

/// Shell-style match of one file name: `*` any run, `?` one character, `[abc]`/`[a-z]`/`[!a]` a set.
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    fn set_match(p: &[char], c: char) -> Option<(bool, usize)> {
        // p starts after '['; returns (matched, length consumed including ']').
        let mut i = 0;
        let negate = matches!(p.first(), Some('!' | '^'));
        if negate {
            i += 1;
        }
        let mut matched = false;
        let mut first = true;
        while i < p.len() {
            if p[i] == ']' && !first {
                return Some((matched != negate, i + 1));
            }
            first = false;
            if i + 2 < p.len() && p[i + 1] == '-' && p[i + 2] != ']' {
                if p[i] <= c && c <= p[i + 2] {
                    matched = true;
                }
                i += 3;
            } else {
                if p[i] == c {
                    matched = true;
                }
                i += 1;
            }
        }
        None
    }
    fn rec(p: &[char], n: &[char]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some('*') => (0..=n.len()).any(|k| rec(&p[1..], &n[k..])),
            Some('?') => !n.is_empty() && rec(&p[1..], &n[1..]),
            Some('[') => match (n.first(), set_match(&p[1..], *n.first().unwrap_or(&'\0'))) {
                (Some(_), Some((true, len))) => rec(&p[1 + len..], &n[1..]),
                (Some(_), Some((false, _))) => false,
                (None, _) => false,
                // An unclosed '[' is a literal.
                (Some(c), None) => *c == '[' && rec(&p[1..], &n[1..]),
            },
            Some(c) => n.first() == Some(c) && rec(&p[1..], &n[1..]),
        }
    }
    rec(&p, &n)
}

/// Natural order: runs of digits compare as numbers (`f2` < `f10`), the rest by character.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let si = i;
            while i < a.len() && a[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            let da = std::str::from_utf8(&a[si..i])
                .unwrap_or("")
                .trim_start_matches('0');
            let db = std::str::from_utf8(&b[sj..j])
                .unwrap_or("")
                .trim_start_matches('0');
            let o = da
                .len()
                .cmp(&db.len())
                .then_with(|| da.cmp(db))
                // Equal numbers: fewer leading zeros first, so the order is total.
                .then_with(|| (i - si).cmp(&(j - sj)));
            if o != Ordering::Equal {
                return o;
            }
        } else {
            let o = a[i].cmp(&b[j]);
            if o != Ordering::Equal {
                return o;
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.png", "f2.png", "f1.png", "f02.png", "g.png", "f.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            ["f.png", "f1.png", "f2.png", "f02.png", "f10.png", "g.png"]
        );
    }

    #[test]
    fn globs() {
        assert!(glob_match("*.png", "a.png"));
        assert!(!glob_match("*.png", "a.jpg"));
        assert!(glob_match("shot_??.png", "shot_01.png"));
        assert!(!glob_match("shot_??.png", "shot_1.png"));
        assert!(glob_match("f[0-9]*.png", "f1x.png"));
        assert!(!glob_match("f[!0-9]*.png", "f1x.png"));
        assert!(glob_match("a[.png", "a[.png"));
    }

    #[test]
    fn holds_lay_pictures_on_frames() {
        let pics: Vec<PathBuf> = (0..3).map(|i| PathBuf::from(format!("{i}.png"))).collect();
        let src = FrameSource {
            hold: 2,
            holds: BTreeMap::from([(1, 3)]),
            ..FrameSource::default()
        };
        let fp = FramePictures::new(pics, &src);
        assert_eq!(fp.frame_count, 7);
        let shown: Vec<Option<usize>> = (0..8).map(|f| fp.picture_index(f)).collect();
        assert_eq!(
            shown,
            [
                Some(0),
                Some(0),
                Some(1),
                Some(1),
                Some(1),
                Some(2),
                Some(2),
                None
            ]
        );
        assert_eq!(fp.frames_of(1), 2..5);
    }

    #[test]
    fn folder_and_glob_listing() {
        let d = tempfile::tempdir().unwrap();
        let fr = d.path().join("frames");
        std::fs::create_dir(&fr).unwrap();
        for n in ["f10.png", "f2.PNG", "f1.jpg", "notes.txt"] {
            std::fs::write(fr.join(n), b"x").unwrap();
        }
        let names = |v: Vec<PathBuf>| -> Vec<String> {
            v.iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
                .collect()
        };
        assert_eq!(
            names(list_pictures(d.path(), "frames").unwrap()),
            ["f1.jpg", "f2.PNG", "f10.png"]
        );
        assert_eq!(
            names(list_pictures(d.path(), "frames/f*.png").unwrap()),
            ["f10.png"]
        );
        assert!(list_pictures(d.path(), "frames/*.gif").is_err());
        assert!(list_pictures(d.path(), "nowhere").is_err());
        assert!(list_pictures(d.path(), "fr*/a.png").is_err());
    }
}
