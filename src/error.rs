//! Errors shared by every layer.
//!
//! Two kinds matter to the user: bad input (exit status 2; the message names the file, the line and
//! column where known, and what is wrong) and everything else (exit status 1).

use std::fmt;
use std::path::Path;

/// Where in an input a problem was found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Location {
    /// The file (or a label such as `<embedded human>`), when known.
    pub file: Option<String>,
    /// 1-based line, when the format gives one.
    pub line: Option<usize>,
    /// 1-based column, when the format gives one.
    pub column: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        if let Some(file) = &self.file {
            parts.push(file.clone());
        }
        if let Some(line) = self.line {
            parts.push(format!("line {line}"));
            if let Some(col) = self.column {
                parts.push(format!("column {col}"));
            }
        }
        write!(f, "{}", parts.join(", "))
    }
}

/// Bad input: a file that cannot be read as what it claims to be, or a bad argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    pub location: Location,
    pub message: String,
}

impl InputError {
    pub fn new(message: impl Into<String>) -> Self {
        InputError {
            location: Location::default(),
            message: message.into(),
        }
    }

    /// Names the file (keeps a file already named).
    pub fn in_file(mut self, file: impl AsRef<Path>) -> Self {
        if self.location.file.is_none() {
            self.location.file = Some(file.as_ref().display().to_string());
        }
        self
    }

    pub fn at(mut self, line: Option<usize>, column: Option<usize>) -> Self {
        if self.location.line.is_none() {
            self.location.line = line;
            self.location.column = column;
        }
        self
    }

    /// Builds an error from a serde_yaml error, keeping its line and column.
    pub fn from_yaml(e: &serde_yaml::Error) -> Self {
        let (line, column) = match e.location() {
            Some(l) => (Some(l.line()), Some(l.column())),
            None => (None, None),
        };
        // serde_yaml appends "at line N column M" itself; drop it, the location says it.
        let mut msg = e.to_string();
        if let Some(i) = msg.find(" at line ") {
            msg.truncate(i);
        }
        InputError::new(msg).at(line, column)
    }

    /// Builds an error from a serde_json error, keeping its line and column.
    pub fn from_json(e: &serde_json::Error) -> Self {
        let mut msg = e.to_string();
        if let Some(i) = msg.find(" at line ") {
            msg.truncate(i);
        }
        let line = (e.line() > 0).then_some(e.line());
        let col = (e.column() > 0).then_some(e.column());
        InputError::new(msg).at(line, col)
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let loc = self.location.to_string();
        if loc.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{loc}: {}", self.message)
        }
    }
}

impl std::error::Error for InputError {}

/// Any error of the program.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input or usage: exit status 2.
    #[error("{0}")]
    Input(#[from] InputError),
    /// An I/O failure on a named path: exit status 1.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Anything else: exit status 1.
    #[error("{0}")]
    Other(String),
}

impl Error {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }

    /// The process exit status this error maps to.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            // A file that is not there is a usage error too.
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 2,
            _ => 1,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Finds the 1-based line of the first line of `src` that contains `needle`: used to point at a
/// joint or field after deserialisation, when the parser no longer knows where it was.
pub fn line_of(src: &str, needle: &str) -> Option<usize> {
    src.lines().position(|l| l.contains(needle)).map(|i| i + 1)
}
