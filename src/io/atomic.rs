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
    let os = |file: &Path| IoError::os(file, "cannot swap in the new folder");
    std::fs::rename(b, &aside).map_err(os(b))?;
    if let Err(e) = std::fs::rename(a, b) {
        // The old folder back under its name.
        let _ = std::fs::rename(&aside, b);
        return Err(os(b)(e));
    }
    std::fs::rename(&aside, a).map_err(os(a))
}

/// Writes a report's set of files as one: `write` fills a staging folder beside
/// `dir` (`.NAME.new-PID`, first made a copy of `dir` of hard links, so that files
/// other reports keep in a shared folder stay), then the staging folder is swapped
/// in for `dir` ([`exchange_dirs`]) and the old one removed. A process killed before
/// the swap leaves `dir` as it was — the last good report whole, never the new
/// fit.json beside the old pictures — and the staging folder, which the next write
/// of `dir` removes. An error of `write` leaves `dir` untouched.
pub fn write_folder<T>(
    dir: &Path,
    write: impl FnOnce(&Path) -> Result<T, IoError>,
) -> Result<T, IoError> {
    let parent = match dir.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "report".into());
    std::fs::create_dir_all(&parent).map_err(IoError::os(&parent, "cannot create its folder"))?;
    remove_stale_folders(&parent, &name);
    let staging = parent.join(format!(".{name}.new-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let existed = dir.is_dir();
    let filled = (|| {
        if existed {
            link_tree(dir, &staging).map_err(IoError::os(dir, "cannot stage the report folder"))?;
        } else {
            std::fs::create_dir_all(&staging).map_err(IoError::os(&staging, "cannot create"))?;
        }
        write(&staging)
    })();
    let value = match filled {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    if existed {
        exchange_dirs(&staging, dir, ".old")?;
        // the staging name now holds the old folder
        let _ = std::fs::remove_dir_all(&staging);
    } else {
        std::fs::rename(&staging, dir)
            .map_err(IoError::os(dir, "cannot move the new report in"))?;
    }
    Ok(value)
}

/// `to` made a copy of the folder `from`: its folders made, its files hard-linked
/// (copied where the filesystem has no hard links).
fn link_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let (src, dst) = (e.path(), to.join(e.file_name()));
        let kind = e.file_type()?;
        if kind.is_dir() {
            link_tree(&src, &dst)?;
        } else if kind.is_file() && std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst)?;
        }
        // (a symlink or another kind in a report folder: not a report's file)
    }
    Ok(())
}

/// Removes staging folders of earlier, interrupted [`write_folder`]s of `name` in
/// `parent` whose process is gone.
fn remove_stale_folders(parent: &Path, name: &str) {
    remove_leftovers(parent, &format!(".{name}.new-"), |p| {
        let _ = std::fs::remove_dir_all(p);
    });
}

/// Removes temporary files of earlier, interrupted writes of `name` in `dir`.
fn remove_stale(dir: &Path, name: &str) {
    remove_leftovers(dir, &format!(".{name}.tmp-"), |p| {
        let _ = std::fs::remove_file(p);
    });
}

/// Calls `remove` on each entry of `dir` named `prefix` + a process id whose
/// process is gone (another process's leftovers only, and only if it is gone).
fn remove_leftovers(dir: &Path, prefix: &str, remove: impl Fn(&Path)) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = file.strip_prefix(prefix) {
            let alive = pid
                .parse::<u32>()
                .is_ok_and(|p| p == std::process::id() || process_alive(p));
            if !alive {
                remove(&e.path());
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
