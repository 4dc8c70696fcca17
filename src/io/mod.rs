//! Files ⇄ types. Units are converted to SI here and nowhere else.
//!
//! Every error names the file and, where there is one, the line or key at fault.

pub mod atomic;
pub mod campaign;
pub mod checks;
pub mod compounds;
pub mod csv;
pub mod experiment;
pub mod params;
pub mod tekscan;

use std::path::{Path, PathBuf};

/// What can go wrong reading or writing the workbench's files.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// A problem at a line of a file.
    #[error("{}:{line}: {message}", file.display())]
    AtLine {
        file: PathBuf,
        line: usize,
        message: String,
    },
    /// A problem with a file as a whole, or with a key in it.
    #[error("{}: {message}", file.display())]
    InFile { file: PathBuf, message: String },
    /// The operating system refused a read or a write.
    #[error("{}: {action}: {source}", file.display())]
    Os {
        file: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
}

impl IoError {
    pub fn at_line(file: &Path, line: usize, message: impl Into<String>) -> Self {
        IoError::AtLine {
            file: file.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    pub fn in_file(file: &Path, message: impl Into<String>) -> Self {
        IoError::InFile {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }

    /// The line the error names, if any (tests assert it).
    pub fn line(&self) -> Option<usize> {
        match self {
            IoError::AtLine { line, .. } => Some(*line),
            _ => None,
        }
    }
}

/// Reads a whole text file, naming it on failure.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Os {
        file: path.to_path_buf(),
        action: "cannot read",
        source,
    })
}

/// 1-based line of a byte offset in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

/// A TOML file parsed into `T`, with unknown keys and type errors reported with the
/// file and line (the toml crate's messages carry line and column).
pub fn parse_toml<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, IoError> {
    toml::from_str(text).map_err(|e| match e.span() {
        Some(span) => IoError::at_line(path, line_of(text, span.start), e.message().to_string()),
        None => IoError::in_file(path, e.message().to_string()),
    })
}

/// `target` relative to the folder `base`, after making both absolute and
/// resolving `.` and `..` lexically (no file needs to exist).
pub fn relative_path(target: &Path, base: &Path) -> PathBuf {
    use std::path::Component;
    let norm = |p: &Path| -> Vec<std::ffi::OsString> {
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        let mut out: Vec<std::ffi::OsString> = Vec::new();
        for c in abs.components() {
            match c {
                Component::ParentDir => {
                    out.pop();
                }
                Component::CurDir => {}
                other => out.push(other.as_os_str().to_os_string()),
            }
        }
        out
    };
    let (t, b) = (norm(target), norm(base));
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    out
}
