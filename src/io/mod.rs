//! Files ⇄ types. The files' units (kPa, °C, kN, mm) are converted to SI as each is
//! read, with the factors of [`crate::units`]; the types hold SI (or say their unit in
//! the field name, as `tire_temp_c`).
//!
//! Every error names the file and, where there is one, the line or key at fault.

pub mod atomic;
pub mod campaign;
pub mod checks;
pub mod compounds;
pub mod conditions;
pub mod csv;
pub mod experiment;
pub mod import;
pub mod lock;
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

    /// The error of an operating-system call on `file`, for `map_err`:
    /// `.map_err(IoError::os(path, "cannot create"))`.
    pub fn os(file: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> IoError {
        let file = file.to_path_buf();
        move |source| IoError::Os {
            file,
            action,
            source,
        }
    }

    pub fn in_file(file: &Path, message: impl Into<String>) -> Self {
        IoError::InFile {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }

    /// The file the error names.
    pub fn file(&self) -> &Path {
        match self {
            IoError::AtLine { file, .. }
            | IoError::InFile { file, .. }
            | IoError::Os { file, .. } => file,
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

/// The manifest `atiim synth` writes in every campaign folder it writes (the files
/// it wrote there, [`crate::synth::output`]); here so that `atiim import` can name a
/// synthesized campaign it refuses to replace.
pub const SYNTH_MANIFEST: &str = "synth-manifest.txt";

/// The most bytes one input file may hold unless `ATIIM_MAX_INPUT_BYTES` says
/// otherwise: 256 MiB, far above any campaign table, map or TOML file the workbench
/// reads, and far below what would exhaust memory.
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 256 << 20;

/// The environment variable that overrides [`DEFAULT_MAX_INPUT_BYTES`] (bytes, a
/// positive integer).
pub const MAX_INPUT_BYTES_VAR: &str = "ATIIM_MAX_INPUT_BYTES";

/// The size cap in force: `ATIIM_MAX_INPUT_BYTES` if set, else the default.
pub fn max_input_bytes() -> Result<u64, IoError> {
    match std::env::var(MAX_INPUT_BYTES_VAR) {
        Err(_) => Ok(DEFAULT_MAX_INPUT_BYTES),
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(IoError::in_file(
                Path::new(MAX_INPUT_BYTES_VAR),
                format!("= {v:?}: expected a positive whole number of bytes"),
            )),
        },
    }
}

/// Reads a whole input file, the one way every input is read: only a regular file
/// (not a FIFO, device, socket or folder, which could block or never end) and at
/// most [`max_input_bytes`] of it. Every error names the path.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    use std::io::Read as _;
    let os = |action: &'static str| {
        move |source| IoError::Os {
            file: path.to_path_buf(),
            action,
            source,
        }
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    // Opening a FIFO for reading blocks until a writer appears: open without
    // blocking, then look at what was opened (no race between a check and the open).
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(os("cannot read"))?;
    let meta = file.metadata().map_err(os("cannot read"))?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a folder"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(IoError::in_file(
            path,
            format!("is {what}; an input must be a regular file"),
        ));
    }
    let cap = max_input_bytes()?;
    let too_big = || {
        IoError::in_file(
            path,
            format!(
                "is larger than the input size limit of {cap} bytes (set {MAX_INPUT_BYTES_VAR} to raise it)"
            ),
        )
    };
    if meta.len() > cap {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow while it is read: never take more than the cap.
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(os("cannot read"))?;
    if bytes.len() as u64 > cap {
        return Err(too_big());
    }
    Ok(bytes)
}

/// Reads a whole text file through [`read_bytes`]: UTF-8, a leading byte-order mark
/// dropped (spreadsheets write one); a byte that is not UTF-8 is reported with its
/// line. Line ends may be LF or CRLF (`str::lines` accepts both).
pub fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = read_bytes(path)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        IoError::at_line(
            path,
            line,
            format!(
                "byte 0x{:02x} is not UTF-8 text (save the file as UTF-8)",
                bytes[at]
            ),
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// The line starts of a text, to find the line of many offsets in one pass over
/// the text (each lookup a binary search), where [`line_of`] would scan from the
/// start every time.
pub struct LineIndex(Vec<usize>);

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        LineIndex(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        )
    }

    /// 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        self.0.partition_point(|&nl| nl < offset) + 1
    }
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
        Some(span) => IoError::at_line(
            path,
            line_of(text, span.start),
            type_hint(text, span.start, e.message()),
        ),
        None => IoError::in_file(path, e.message().to_string()),
    })
}

/// A value of the wrong type, named by its key and told whether the key takes a
/// list: "`speeds_mps`: invalid type: floating point `0.5`, expected a sequence: it
/// takes a list, e.g. `speeds_mps = [0.5]`". Other messages pass unchanged.
fn type_hint(text: &str, at: usize, message: &str) -> String {
    if !message.starts_with("invalid type:") {
        return message.to_string();
    }
    let at = at.min(text.len());
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..at];
    // The key is the name before the last `=` ahead of the value on its line
    // (after a `{` or `,` in an inline table).
    let Some(eq) = before.rfind('=') else {
        return message.to_string();
    };
    let key = before[..eq]
        .rsplit(['{', ','])
        .next()
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    if key.is_empty() || key.contains(char::is_whitespace) {
        return message.to_string();
    }
    let line_end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let value = text[at..line_end]
        .split('#')
        .next()
        .unwrap_or("")
        .trim()
        .trim_end_matches([',', '}'])
        .trim();
    if message.ends_with("expected a sequence") {
        format!("`{key}`: {message}: it takes a list, e.g. `{key} = [{value}]`")
    } else if message.starts_with("invalid type: sequence") {
        format!("`{key}`: {message}: it takes one value, not a list")
    } else {
        format!("`{key}`: {message}")
    }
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

/// `p` as an absolute path to compare with others: symbolic links resolved where it
/// exists, `.` and `..` resolved lexically where it does not.
pub fn comparable_path(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| {
        // The longest existing ancestor resolved, the rest appended as written.
        let root = Path::new("/");
        root.join(relative_path(p, root))
    })
}

/// A TOML key as written in a table header or before `=`: bare where TOML allows
/// it (letters, digits, `_`, `-`), else a quoted string (`"Nokian R3"`).
pub fn toml_key(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if bare {
        key.to_string()
    } else {
        toml::Value::String(key.to_string()).to_string()
    }
}

/// Whether `file` lies inside the folder `dir` (or is it).
pub fn is_inside(file: &Path, dir: &Path) -> bool {
    comparable_path(file).starts_with(comparable_path(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct T {
        speeds_mps: Vec<f64>,
        load_n: f64,
        window: W,
    }
    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct W {
        settling_s: f64,
    }

    fn err(text: &str) -> IoError {
        parse_toml::<T>(Path::new("x.toml"), text).unwrap_err()
    }

    /// A wrong type names its key, its line, and whether the key takes a list
    /// (issue 19: "a candidates key of the wrong type names the key").
    #[test]
    fn a_wrong_type_names_its_key_and_whether_a_list_is_allowed() {
        let e = err("speeds_mps = 0.5  # one speed\nload_n = 2.0\nwindow = { settling_s = 1.0 }\n");
        assert_eq!(e.line(), Some(1));
        assert!(
            e.to_string().ends_with(
                "`speeds_mps`: invalid type: floating point `0.5`, expected a sequence: it takes a list, e.g. `speeds_mps = [0.5]`"
            ),
            "{e}"
        );
        let e = err("speeds_mps = [0.5]\nload_n = [2.0, 3.0]\nwindow = { settling_s = 1.0 }\n");
        assert_eq!(e.line(), Some(2));
        assert!(
            e.to_string().ends_with("it takes one value, not a list"),
            "{e}"
        );
        let e = err("speeds_mps = [0.5]\nload_n = 2.0\nwindow = { settling_s = \"two\" }\n");
        assert_eq!(e.line(), Some(3));
        assert!(
            e.to_string()
                .contains("`settling_s`: invalid type: string \"two\", expected f64"),
            "{e}"
        );
        // other errors pass unchanged
        let e = err("speeds_mps = [0.5]\nload_n = 2.0\n");
        assert!(e.to_string().contains("missing field `window`"), "{e}");
    }
}
