//! One writer per output folder.
//!
//! Every command that writes a folder (a report, a campaign, a synthesized set)
//! takes the folder's lock first and holds it until its last file is in place:
//! from the first check of the folder to the final rename. A second writer of the
//! same folder — another process, or another call in this one — is refused at
//! once, with the holder's description, instead of mixing its files with the
//! first's.
//!
//! The lock is an advisory `flock` (the standard library's [`std::fs::File::try_lock`])
//! on a hidden file beside the folder, `.NAME.lock` in its parent: beside, not
//! inside, because a campaign is swapped in as a whole folder (its lock must not
//! move with it) and a report folder may not exist yet. The operating system drops
//! the lock when its holder exits, however it exits (SIGKILL included), so a crash
//! never leaves a folder locked. The holder removes the file as it lets go (while
//! still holding it), so a finished run leaves nothing beside its folder; a killed
//! run leaves the file, locked by nobody, and the next writer takes it. A writer
//! that opened the file just before its holder removed it would lock a file no
//! longer there: it checks, after locking, that the path still names the file it
//! locked, and otherwise opens the path again.
//!
//! Within one process the lock is the calling thread's: a thread that holds a folder
//! may take it again (`atiim report` holds a folder from its staleness check to its
//! record, and the command it runs there takes the folder too), and is refused where
//! another thread holds it (two fits of the Python module into one folder).
//!
//! Assumptions: the writers share one filesystem that honours `flock` (local disks;
//! NFS honours it on Linux since 2.6.12). Where the filesystem cannot lock at all
//! the lock is taken as held, with no protection: the error then would be the
//! filesystem's, not the user's.

use super::IoError;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// A held lock on one output folder; released when dropped (the last of a thread's
/// nested holds releases it).
#[derive(Debug)]
pub struct FolderLock {
    /// The folder it guards, as given
    pub dir: PathBuf,
    /// The lock file beside it
    pub file: PathBuf,
}

/// The folders this process holds: lock file → (holding thread, nested holds, the
/// open lock file whose flock it is, the holder's description).
type Held =
    std::collections::HashMap<PathBuf, (std::thread::ThreadId, usize, std::fs::File, String)>;

fn held() -> std::sync::MutexGuard<'static, Held> {
    static HELD: std::sync::OnceLock<std::sync::Mutex<Held>> = std::sync::OnceLock::new();
    HELD.get_or_init(Default::default)
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn busy(dir: &Path, who: &str) -> IoError {
    IoError::in_file(
        dir,
        format!(
            "another writer is writing this folder now: {}; wait until it ends, or give this \
             run a folder of its own (--out)",
            if who.is_empty() {
                "(it has not said what it is yet)"
            } else {
                who
            }
        ),
    )
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let mut h = held();
        if let Some(entry) = h.get_mut(&self.file) {
            entry.1 -= 1;
            if entry.1 == 0 {
                // removed while still held (module docs), then closed: closing the
                // file releases the flock
                let _ = std::fs::remove_file(&self.file);
                h.remove(&self.file);
            }
        }
    }
}

/// Whether `path` still names the file `handle` has open (not removed, nor
/// replaced by a new file, since it was opened).
#[cfg(unix)]
fn still_there(path: &Path, handle: &std::fs::File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(path), handle.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn still_there(path: &Path, _handle: &std::fs::File) -> bool {
    path.exists()
}

/// The lock file of `dir`: `.NAME.lock` in its parent (`.lock` of the current folder
/// for a folder without a name).
pub fn lock_path(dir: &Path) -> PathBuf {
    let comparable = super::comparable_path(dir);
    let name = comparable
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parent = comparable
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    parent.join(format!(".{name}.lock"))
}

impl FolderLock {
    /// Takes `dir`'s lock for `holder` (what this writer is, as the refusal of a
    /// second writer will name it: "atiim fit experiments/outdoor.toml"). Creates
    /// the folder's parent where it is missing. Refuses, naming the holder, when
    /// another writer holds it.
    pub fn acquire(dir: &Path, holder: &str) -> Result<FolderLock, IoError> {
        let file = lock_path(dir);
        let mut h = held();
        if let Some(entry) = h.get_mut(&file) {
            if entry.0 != std::thread::current().id() {
                return Err(busy(dir, &entry.3));
            }
            entry.1 += 1;
            return Ok(FolderLock {
                dir: dir.to_path_buf(),
                file,
            });
        }
        if let Some(parent) = file.parent() {
            std::fs::create_dir_all(parent).map_err(|source| IoError::Os {
                file: dir.to_path_buf(),
                action: "cannot create its parent folder",
                source,
            })?;
        }
        let mut tries = 0;
        let mut handle = loop {
            let mut handle = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&file)
                .map_err(|source| IoError::Os {
                    file: file.clone(),
                    action: "cannot open the output folder's lock file",
                    source,
                })?;
            match handle.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut who = String::new();
                    let _ = handle.read_to_string(&mut who);
                    return Err(busy(dir, who.trim()));
                }
                // A filesystem that cannot lock: no protection, and no refusal either.
                Err(std::fs::TryLockError::Error(_)) => break handle,
            }
            // the holder before may have removed the file between our open and our
            // lock (module docs): then lock the path's file anew
            if still_there(&file, &handle) {
                break handle;
            }
            tries += 1;
            if tries >= 100 {
                return Err(IoError::in_file(
                    &file,
                    "the output folder's lock file was replaced 100 times while this run took it: other writers keep starting; try again",
                ));
            }
        };
        // Who holds it, for a second writer's message (best effort: the lock is what
        // guards, not this text).
        let who = format!(
            "{holder} (process {}, since {})",
            std::process::id(),
            crate::format::utc_now()
        );
        let _ = handle.set_len(0);
        let _ = handle.rewind();
        let _ = handle.write_all(who.as_bytes());
        let _ = handle.flush();
        h.insert(file.clone(), (std::thread::current().id(), 1, handle, who));
        Ok(FolderLock {
            dir: dir.to_path_buf(),
            file,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_naming_the_first_until_it_lets_go() {
        let root = std::env::temp_dir().join(format!("atiim-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("reports").join("x");
        let first = FolderLock::acquire(&dir, "atiim fit a.toml").expect("the first writer");
        // the same thread may take it again (a report around the command it runs) ...
        let nested = FolderLock::acquire(&dir, "atiim fit a.toml").expect("nested");
        drop(nested);
        // ... another thread may not, while the first holds it
        let d = dir.clone();
        let e = std::thread::spawn(move || FolderLock::acquire(&d, "atiim fit b.toml").map(|_| ()))
            .join()
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(e.contains("atiim fit a.toml"), "{e}");
        assert!(e.contains(&dir.display().to_string()), "{e}");
        // a second process (here: a second open file, which flock treats alike)
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(lock_path(&dir))
            .unwrap();
        assert!(matches!(
            f.try_lock(),
            Err(std::fs::TryLockError::WouldBlock)
        ));
        drop(first);
        assert!(f.try_lock().is_ok(), "released with the last hold");
        drop(f);
        let d = dir.clone();
        let again =
            std::thread::spawn(move || FolderLock::acquire(&d, "b").map(|l| l.file.clone()))
                .join()
                .unwrap()
                .expect("free again");
        assert_eq!(
            again,
            super::super::comparable_path(&root.join("reports")).join(".x.lock")
        );
        // the lock is beside the folder: the folder itself was never created
        assert!(!dir.exists());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
