//! Where `synth` writes: a campaign folder it owns, replaced whole.
//!
//! A folder `synth` wrote holds a manifest, [`MANIFEST`], listing every file it
//! wrote there (paths relative to the folder, one per line). `synth` writes into an
//! existing folder only when every file in it is on that list; otherwise — measured
//! maps, a hand-written tests.csv, a folder that was never a synthetic campaign — it
//! refuses, and `--force` writes anyway while replacing only files it wrote before
//! and leaving every other file in place (a name clash between a file it did not
//! write and one it would write is still refused).
//!
//! The new campaign is written to a hidden sibling folder `.NAME.synth-new` and
//! swapped in whole (an atomic exchange of the two folders on Linux, two renames
//! elsewhere), so a run killed at any moment leaves either the old campaign or the
//! new one, never a mix of new maps and an old tests.csv. A leftover
//! `.NAME.synth-new` of a killed run is removed by the next run.

use crate::io::atomic::write_atomic;
use crate::io::IoError;
use std::path::{Path, PathBuf};

/// The manifest file in every folder `synth` writes.
pub use crate::io::SYNTH_MANIFEST as MANIFEST;

/// A campaign being written beside the folder it will replace.
pub struct Staging {
    out: PathBuf,
    dir: PathBuf,
    /// Files written to the staging folder, relative
    written: Vec<String>,
    /// Files of the old folder `synth` did not write (kept, with `--force`)
    foreign: Vec<String>,
    /// Files of the old folder listed in its manifest
    previous: Vec<String>,
    committed: bool,
}

/// Every file under `dir`, relative, with `/` separators, sorted.
fn files_under(dir: &Path) -> Result<Vec<String>, IoError> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let abs = dir.join(&rel);
        let entries = std::fs::read_dir(&abs).map_err(|source| IoError::Os {
            file: abs.clone(),
            action: "cannot list",
            source,
        })?;
        for e in entries.flatten() {
            let r = rel.join(e.file_name());
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(r);
            } else {
                out.push(r.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    Ok(out)
}

impl Staging {
    /// Checks that `synth` may write `out` and opens the staging folder beside it.
    pub fn begin(out: &Path, force: bool) -> Result<Staging, IoError> {
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| IoError::in_file(out, "`out` must name a folder"))?;
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let (mut previous, mut foreign) = (Vec::new(), Vec::new());
        if out.exists() {
            if !out.is_dir() {
                return Err(IoError::in_file(out, "exists and is not a folder"));
            }
            let manifest = out.join(MANIFEST);
            if manifest.is_file() {
                previous = crate::io::read_text(&manifest)?
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty() && !l.starts_with('#'))
                    .map(String::from)
                    .collect();
            }
            foreign = files_under(out)?
                .into_iter()
                .filter(|f| f != MANIFEST && !previous.contains(f))
                .collect();
            if !foreign.is_empty() && !force {
                let shown: Vec<&str> = foreign.iter().take(3).map(String::as_str).collect();
                return Err(IoError::in_file(
                    out,
                    format!(
                        "holds {} file(s) `atiim synth` did not write ({}{}); it will not replace them: choose another `out`, or pass --force to write its own files beside them",
                        foreign.len(),
                        shown.join(", "),
                        if foreign.len() > 3 { ", …" } else { "" }
                    ),
                ));
            }
        }
        let dir = parent.join(format!(".{name}.synth-new"));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|source| IoError::Os {
                file: dir.clone(),
                action: "cannot remove the leftover of an interrupted synth",
                source,
            })?;
        }
        std::fs::create_dir_all(&dir).map_err(|source| IoError::Os {
            file: dir.clone(),
            action: "cannot create",
            source,
        })?;
        Ok(Staging {
            out: out.to_path_buf(),
            dir,
            written: Vec::new(),
            foreign,
            previous,
            committed: false,
        })
    }

    /// The folder the new campaign is written to (a sibling of `out`, so relative
    /// paths written into it hold for `out` too).
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Writes one file of the new campaign (`rel` relative to the campaign folder).
    pub fn write(&mut self, rel: &str, bytes: &[u8]) -> Result<(), IoError> {
        if self.foreign.iter().any(|f| f == rel) {
            return Err(IoError::in_file(
                &self.out.join(rel),
                "was not written by `atiim synth` and would be replaced: move it away first",
            ));
        }
        write_atomic(&self.dir.join(rel), bytes)?;
        self.written.push(rel.to_string());
        Ok(())
    }

    /// Writes the manifest, keeps the files `synth` did not write, and swaps the new
    /// campaign in whole; then removes the old campaign's files.
    pub fn commit(mut self) -> Result<(), IoError> {
        let mut manifest = String::from(
            "# Files written by `atiim synth` into this folder; it replaces only these.\n",
        );
        let mut written = self.written.clone();
        written.sort();
        for f in &written {
            manifest.push_str(f);
            manifest.push('\n');
        }
        write_atomic(&self.dir.join(MANIFEST), manifest.as_bytes())?;
        if !self.out.exists() {
            std::fs::rename(&self.dir, &self.out)
                .map_err(IoError::os(&self.out, "cannot create"))?;
            self.committed = true;
            return Ok(());
        }
        // Files synth did not write move into the new folder first (each rename is
        // atomic: a file is always in one of the two folders). Should a move or the
        // swap fail, the moved files go back before the staging folder is removed.
        let mut moved: Vec<&String> = Vec::new();
        let result = (|| {
            for f in &self.foreign {
                let to = self.dir.join(f);
                if let Some(p) = to.parent() {
                    std::fs::create_dir_all(p).map_err(IoError::os(p, "cannot create"))?;
                }
                std::fs::rename(self.out.join(f), &to)
                    .map_err(IoError::os(&self.out.join(f), "cannot move"))?;
                moved.push(f);
            }
            crate::io::atomic::exchange_dirs(&self.dir, &self.out, ".synth-old")
        })();
        if let Err(e) = result {
            for f in moved {
                let _ = std::fs::rename(self.dir.join(f), self.out.join(f));
            }
            return Err(e);
        }
        self.committed = true;
        // The staging path now holds the old campaign: only files synth wrote.
        for f in &self.previous {
            let _ = std::fs::remove_file(self.dir.join(f));
        }
        let _ = std::fs::remove_file(self.dir.join(MANIFEST));
        remove_empty_dirs(&self.dir);
        Ok(())
    }
}

impl Drop for Staging {
    /// A run that failed before its swap leaves nothing behind.
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Removes `dir` and its sub-folders where they are empty (a file left there is
/// kept, and so is its folder).
fn remove_empty_dirs(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                remove_empty_dirs(&e.path());
            }
        }
    }
    let _ = std::fs::remove_dir(dir);
}
