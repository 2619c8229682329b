//! Output folders that belong to one run.
//!
//! A command that writes a folder claims it first. The claim writes `swarmcast-run.json` (the
//! command, its settings, the version, `running` / `complete` / `failed`, and the files written),
//! so that a later run into the same folder knows which files are swarmcast's:
//!
//! - a new or empty folder is simply used;
//! - a folder of an earlier run is taken over: when the new run succeeds, the earlier run's
//!   files that it did not rewrite are removed, so outputs of two runs never mix;
//! - a folder holding files that no run wrote is refused, unless `force`, which writes beside
//!   them and leaves them alone (also later);
//! - a run that fails removes what it wrote, and then also the earlier run's files (they no longer
//!   form a consistent set); a run that fails before writing anything leaves the folder as it
//!   was; a resumable run ([`Reuse::Always`], [`Reuse::SameSettings`]) that fails keeps its files
//!   for the next attempt and marks the manifest `failed`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::{Deserialize, Serialize};

use crate::OutputError;

/// The manifest's file name inside a claimed folder.
pub const MANIFEST: &str = "swarmcast-run.json";

/// What a new run keeps of an earlier run's files in its folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reuse {
    /// Nothing: the new run's outputs replace the earlier ones.
    Fresh,
    /// Everything, when the earlier run had the same command and settings (cached intermediate
    /// results, e.g. `reproduce`'s data sets); otherwise as [`Reuse::Fresh`].
    SameSettings,
    /// Everything (the command checks what it reuses itself, e.g. `train --resume`).
    Always,
}

/// Why a folder cannot be claimed.
#[derive(Debug, thiserror::Error)]
pub enum RunFolderError {
    /// The folder holds files that no swarmcast run wrote.
    #[error(
        "{dir}: holds files that no swarmcast run wrote ({examples}); choose a new or empty \
         folder, or set `force` to write beside them"
    )]
    Foreign {
        /// The folder.
        dir: String,
        /// Up to three of the files.
        examples: String,
    },
    /// The path exists and is not a folder.
    #[error("{0}: exists and is not a folder")]
    NotAFolder(String),
    /// File-system error.
    #[error(transparent)]
    Output(#[from] OutputError),
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Status {
    Running,
    Complete,
    Failed,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    command: String,
    settings: String,
    version: String,
    status: Status,
    /// Top-level files and folders that were there before any run claimed the folder (with
    /// `force`); never looked into, never touched.
    preexisting: Vec<String>,
    /// The files the run wrote (complete and failed runs).
    files: Vec<String>,
}

/// A claimed output folder; call [`RunFolder::finish`] on success or [`RunFolder::abandon`] on
/// failure.
#[derive(Debug)]
pub struct RunFolder {
    dir: PathBuf,
    created: bool,
    reuse_earlier: bool,
    resumable: bool,
    /// The earlier run's files (relative paths) and its manifest as it was.
    earlier: Vec<String>,
    earlier_manifest: Option<Vec<u8>>,
    manifest: Manifest,
    started: SystemTime,
}

impl RunFolder {
    /// Claims `dir` for a run of `command` whose outputs are determined by `settings` (any
    /// stable text, e.g. the parsed command line).
    pub fn claim(
        dir: &Path,
        command: &str,
        settings: &str,
        reuse: Reuse,
        force: bool,
    ) -> Result<Self, RunFolderError> {
        if dir.exists() && !dir.is_dir() {
            return Err(RunFolderError::NotAFolder(dir.display().to_string()));
        }
        let created = !dir.exists();
        let manifest_path = dir.join(MANIFEST);
        let earlier_manifest = std::fs::read(&manifest_path).ok();
        let earlier_run = earlier_manifest
            .as_deref()
            .and_then(|bytes| serde_json::from_slice::<Manifest>(bytes).ok());
        let top = if created {
            BTreeSet::new()
        } else {
            top_level_entries(dir)?
        };
        let (preexisting, earlier, reuse_earlier) = match &earlier_run {
            Some(m) => {
                let preexisting: BTreeSet<String> = m
                    .preexisting
                    .iter()
                    .filter(|name| top.contains(*name))
                    .cloned()
                    .collect();
                let present = list_files(dir, &preexisting)?;
                let earlier: Vec<String> = if m.status == Status::Complete {
                    m.files
                        .iter()
                        .filter(|f| present.contains(*f))
                        .cloned()
                        .collect()
                } else {
                    present.into_iter().collect()
                };
                let same = m.command == command
                    && m.settings == settings
                    && m.version == env!("CARGO_PKG_VERSION");
                let keep = match reuse {
                    Reuse::Fresh => false,
                    Reuse::SameSettings => same,
                    Reuse::Always => true,
                };
                (preexisting.into_iter().collect(), earlier, keep)
            }
            None if top.is_empty() || force => (top.into_iter().collect(), vec![], false),
            None => {
                let examples: Vec<&str> = top.iter().take(3).map(String::as_str).collect();
                return Err(RunFolderError::Foreign {
                    dir: dir.display().to_string(),
                    examples: examples.join(", "),
                });
            }
        };
        let manifest = Manifest {
            command: command.to_string(),
            settings: settings.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            status: Status::Running,
            preexisting,
            files: vec![],
        };
        write_manifest(&manifest_path, &manifest)?;
        // The file system's own clock dates this run's files.
        let started = std::fs::metadata(&manifest_path)
            .and_then(|m| m.modified())
            .map_err(|e| OutputError::io(&manifest_path, e))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            created,
            reuse_earlier,
            resumable: reuse != Reuse::Fresh,
            earlier,
            earlier_manifest,
            manifest,
            started,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Marks the run complete: removes the earlier run's files that this run did not rewrite
    /// (unless they were reused) and records the files of the folder's run. Returns the files
    /// this run wrote (paths relative to the folder, sorted).
    pub fn finish(mut self) -> Result<Vec<String>, OutputError> {
        if !self.reuse_earlier {
            for file in &self.earlier {
                let path = self.dir.join(file);
                if !self.written_by_this_run(&path) {
                    remove_file(&path)?;
                }
            }
            prune_empty_dirs(&self.dir, &self.preexisting())?;
        }
        self.manifest.files = list_files(&self.dir, &self.preexisting())?
            .into_iter()
            .collect();
        self.manifest.status = Status::Complete;
        write_manifest(&self.dir.join(MANIFEST), &self.manifest)?;
        let files = self.manifest.files.iter();
        let wrote = files.filter(|f| self.written_by_this_run(&self.dir.join(f)));
        Ok(wrote.cloned().collect())
    }

    /// Undoes a failed run as described in the module docs.
    pub fn abandon(mut self) -> Result<(), OutputError> {
        let manifest_path = self.dir.join(MANIFEST);
        let present: Vec<String> = list_files(&self.dir, &self.preexisting())?
            .into_iter()
            .collect();
        let wrote_something = present
            .iter()
            .any(|f| self.written_by_this_run(&self.dir.join(f)));
        if !wrote_something {
            match &self.earlier_manifest {
                Some(bytes) => crate::atomic::write_bytes_atomic(&manifest_path, bytes)?,
                None => remove_file(&manifest_path)?,
            }
        } else if self.resumable {
            self.manifest.files = present;
            self.manifest.status = Status::Failed;
            return write_manifest(&manifest_path, &self.manifest);
        } else {
            for file in &present {
                remove_file(&self.dir.join(file))?;
            }
            remove_file(&manifest_path)?;
        }
        prune_empty_dirs(&self.dir, &self.preexisting())?;
        if self.created && is_empty_dir(&self.dir) {
            std::fs::remove_dir(&self.dir).map_err(|e| OutputError::io(&self.dir, e))?;
        }
        Ok(())
    }

    fn preexisting(&self) -> BTreeSet<String> {
        self.manifest.preexisting.iter().cloned().collect()
    }

    fn written_by_this_run(&self, path: &Path) -> bool {
        std::fs::metadata(path)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t >= self.started)
    }
}

fn write_manifest(path: &Path, manifest: &Manifest) -> Result<(), OutputError> {
    crate::json::write_json(path, manifest)
}

/// The names of the files and folders directly in `dir`, the manifest left out.
fn top_level_entries(dir: &Path) -> Result<BTreeSet<String>, OutputError> {
    let mut names = BTreeSet::new();
    for entry in std::fs::read_dir(dir).map_err(|e| OutputError::io(dir, e))? {
        let entry = entry.map_err(|e| OutputError::io(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name != MANIFEST {
            names.insert(name);
        }
    }
    Ok(names)
}

/// Every file below `dir` as a `/`-separated relative path, the manifest and the top-level
/// entries in `skip` left out.
fn list_files(dir: &Path, skip: &BTreeSet<String>) -> Result<BTreeSet<String>, OutputError> {
    let mut files = BTreeSet::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(relative) = stack.pop() {
        let here = dir.join(&relative);
        for entry in std::fs::read_dir(&here).map_err(|e| OutputError::io(&here, e))? {
            let entry = entry.map_err(|e| OutputError::io(&here, e))?;
            if relative.as_os_str().is_empty()
                && skip.contains(entry.file_name().to_string_lossy().as_ref())
            {
                continue;
            }
            let name = relative.join(entry.file_name());
            let kind = entry.file_type().map_err(|e| OutputError::io(&here, e))?;
            if kind.is_dir() {
                stack.push(name);
            } else if name != Path::new(MANIFEST) {
                files.insert(name.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    Ok(files)
}

fn remove_file(path: &Path) -> Result<(), OutputError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(OutputError::io(path, e)),
        _ => Ok(()),
    }
}

fn is_empty_dir(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_none())
}

/// Removes the empty sub-folders below `dir` (not `dir` itself, nor those in `skip`).
fn prune_empty_dirs(dir: &Path, skip: &BTreeSet<String>) -> Result<(), OutputError> {
    for entry in std::fs::read_dir(dir).map_err(|e| OutputError::io(dir, e))? {
        let entry = entry.map_err(|e| OutputError::io(dir, e))?;
        if skip.contains(entry.file_name().to_string_lossy().as_ref()) {
            continue;
        }
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            let sub = entry.path();
            prune_empty_dirs(&sub, &BTreeSet::new())?;
            if is_empty_dir(&sub) {
                std::fs::remove_dir(&sub).map_err(|e| OutputError::io(&sub, e))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str) {
        crate::atomic::write_bytes_atomic(&dir.join(name), name.as_bytes()).unwrap();
    }

    fn files(dir: &Path) -> Vec<String> {
        list_files(dir, &BTreeSet::new())
            .unwrap()
            .into_iter()
            .collect()
    }

    #[test]
    fn a_new_run_replaces_the_earlier_runs_outputs() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        let run = RunFolder::claim(&dir, "evaluate", "a", Reuse::Fresh, false).unwrap();
        write(&dir, "summary.json");
        write(&dir, "episodes/0.npz");
        run.finish().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        let run = RunFolder::claim(&dir, "run", "b", Reuse::Fresh, false).unwrap();
        write(&dir, "metrics.json");
        run.finish().unwrap();
        assert_eq!(files(&dir), ["metrics.json"]);
    }

    #[test]
    fn foreign_files_are_refused_unless_forced_and_then_left_alone() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        write(dir, "notes.txt");
        write(dir, "mine/data.csv");
        let err = RunFolder::claim(dir, "run", "a", Reuse::Fresh, false).unwrap_err();
        assert!(err.to_string().contains("mine, notes.txt"), "{err}");
        let run = RunFolder::claim(dir, "run", "a", Reuse::Fresh, true).unwrap();
        write(dir, "metrics.json");
        run.finish().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        // Once claimed, later runs need no --force and keep the user's file.
        let run = RunFolder::claim(dir, "run", "a", Reuse::Fresh, false).unwrap();
        write(dir, "episode.npz");
        run.abandon().unwrap();
        assert_eq!(files(dir), ["mine/data.csv", "notes.txt"]);
    }

    #[test]
    fn a_failure_before_writing_leaves_the_earlier_outputs_and_a_new_folder_is_removed() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        RunFolder::claim(&dir, "run", "a", Reuse::Fresh, false)
            .unwrap()
            .abandon()
            .unwrap();
        assert!(!dir.exists());
        let run = RunFolder::claim(&dir, "run", "a", Reuse::Fresh, false).unwrap();
        write(&dir, "metrics.json");
        run.finish().unwrap();
        let before = std::fs::read(dir.join(MANIFEST)).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        RunFolder::claim(&dir, "run", "b", Reuse::Fresh, false)
            .unwrap()
            .abandon()
            .unwrap();
        assert_eq!(files(&dir), ["metrics.json"]);
        assert_eq!(std::fs::read(dir.join(MANIFEST)).unwrap(), before);
    }

    #[test]
    fn resumable_runs_keep_their_files_when_the_settings_match() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        let run = RunFolder::claim(&dir, "reproduce", "a", Reuse::SameSettings, false).unwrap();
        write(&dir, "data/train.npz");
        run.abandon().unwrap();
        assert_eq!(files(&dir), ["data/train.npz"]);
        std::thread::sleep(std::time::Duration::from_millis(20));
        let run = RunFolder::claim(&dir, "reproduce", "a", Reuse::SameSettings, false).unwrap();
        write(&dir, "report.md");
        run.finish().unwrap();
        assert_eq!(files(&dir), ["data/train.npz", "report.md"]);
        std::thread::sleep(std::time::Duration::from_millis(20));
        let run = RunFolder::claim(&dir, "reproduce", "b", Reuse::SameSettings, false).unwrap();
        write(&dir, "report.md");
        run.finish().unwrap();
        assert_eq!(files(&dir), ["report.md"]);
    }
}
