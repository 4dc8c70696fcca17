//! Crash-safe writes: a crash never leaves half a file and never destroys the last
//! good one.
//!
//! On Linux the content goes to an unnamed file in the target's folder (O_TMPFILE),
//! is synced, then linked under a temporary name and renamed over the target: until
//! it is complete the file has no name, so a process killed mid-write leaves nothing
//! behind. Elsewhere (or on a filesystem without O_TMPFILE) it is written to a named
//! temporary file and renamed; a crash may then leave that temporary file, which the
//! next write to the same target removes.

use super::IoError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let os = |action: &'static str| {
        move |source| IoError::Os {
            file: path.to_path_buf(),
            action,
            source,
        }
    };
    std::fs::create_dir_all(dir).map_err(os("cannot create its folder"))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    remove_stale(dir, &name);
    #[cfg(target_os = "linux")]
    if let Some(result) = linux::write_unnamed(dir, &tmp, path, bytes) {
        return result.map_err(os("cannot write"));
    }
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(os("cannot write"))
}

/// Swaps the folders `a` and `b`: atomically on Linux (renameat2 with
/// RENAME_EXCHANGE), else by two renames through a third name (`b` + `aside`), so
/// that a folder written beside its target (a campaign by `synth` or `import`)
/// replaces the last good one whole or not at all.
pub fn exchange_dirs(a: &Path, b: &Path, aside: &str) -> Result<(), IoError> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt as _;
        let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes()).ok();
        if let (Some(ca), Some(cb)) = (c(a), c(b)) {
            // SAFETY: both are valid NUL-terminated paths, relative to the cwd.
            let r = unsafe {
                libc::syscall(
                    libc::SYS_renameat2,
                    libc::AT_FDCWD,
                    ca.as_ptr(),
                    libc::AT_FDCWD,
                    cb.as_ptr(),
                    libc::RENAME_EXCHANGE,
                )
            };
            if r == 0 {
                return Ok(());
            }
        }
    }
    let mut name = b.as_os_str().to_os_string();
    name.push(aside);
    let aside = PathBuf::from(name);
    let os = |file: &Path| {
        let file = file.to_path_buf();
        move |source| IoError::Os {
            file,
            action: "cannot swap in the new campaign",
            source,
        }
    };
    std::fs::rename(b, &aside).map_err(os(b))?;
    if let Err(e) = std::fs::rename(a, b) {
        // The old campaign back under its name.
        let _ = std::fs::rename(&aside, b);
        return Err(os(b)(e));
    }
    std::fs::rename(&aside, a).map_err(os(a))
}

/// Removes temporary files of earlier, interrupted writes of `name` in `dir`.
fn remove_stale(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = file.strip_prefix(&prefix) {
            // Only another process's leftovers, and only if that process is gone.
            let alive = pid
                .parse::<u32>()
                .is_ok_and(|p| p == std::process::id() || process_alive(p));
            if !alive {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        PathBuf::from(format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

#[cfg(target_os = "linux")]
mod linux {
    use std::ffi::CString;
    use std::io::Write;
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    use std::path::Path;

    /// None when O_TMPFILE is not available here (the caller falls back).
    pub fn write_unnamed(
        dir: &Path,
        tmp: &Path,
        path: &Path,
        bytes: &[u8],
    ) -> Option<std::io::Result<()>> {
        let mut f = match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_TMPFILE)
            .mode(0o644)
            .open(dir)
        {
            Ok(f) => f,
            Err(_) => return None,
        };
        Some((|| {
            f.write_all(bytes)?;
            f.sync_all()?;
            let src = CString::new(format!("/proc/self/fd/{}", f.as_raw_fd())).expect("no NUL");
            let dst = CString::new(tmp.as_os_str().as_bytes()).map_err(|_| {
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "NUL in path")
            })?;
            // SAFETY: both arguments are valid NUL-terminated paths for this call.
            let rc = unsafe {
                libc::linkat(
                    libc::AT_FDCWD,
                    src.as_ptr(),
                    libc::AT_FDCWD,
                    dst.as_ptr(),
                    libc::AT_SYMLINK_FOLLOW,
                )
            };
            if rc != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let renamed = std::fs::rename(tmp, path);
            if renamed.is_err() {
                let _ = std::fs::remove_file(tmp);
            }
            renamed
        })())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("atiim-atomic-{}", std::process::id()));
        let p = dir.join("a.txt");
        write_atomic(&p, b"first").unwrap();
        // A leftover of a process that no longer exists is cleaned up.
        std::fs::write(dir.join(".a.txt.tmp-4294967"), b"half").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "only the target remains: {names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
