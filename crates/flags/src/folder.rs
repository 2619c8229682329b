//! A command that writes an output folder: it claims the folder first and, on failure (a panic
//! included), takes back what it wrote (`swarmcast_io::run_folder`).

use std::path::Path;

use anyhow::Result;
use swarmcast_io::run_folder::{Reuse, RunFolder, RunFolderError};

/// The output folder a command claims: its `--out`, the command's name, and what a rerun may
/// reuse there.
pub struct OutputFolder<'a> {
    /// The folder (`--out`).
    pub dir: &'a Path,
    /// The command that writes it, as the folder's marker records it.
    pub command: &'a str,
    /// What a rerun may reuse of an earlier run's files.
    pub reuse: Reuse,
    /// What decides whether a rerun may reuse the cached files (`Reuse::SameSettings`).
    pub settings: &'a str,
    /// `--force`: write into a folder that holds files no swarmcast run wrote.
    pub force: bool,
}

/// Runs `work` in the claimed folder `out`; on success prints the files it wrote (the first
/// few by name), on failure takes them back. A panic is a bug, but even then the folder must
/// not keep a half-written run: its files are taken back and the panic goes on (exit 101).
pub fn write_into(out: OutputFolder, work: impl FnOnce() -> Result<()>) -> Result<()> {
    let claimed = RunFolder::claim(out.dir, out.command, out.settings, out.reuse, out.force);
    let folder = match claimed {
        Ok(folder) => folder,
        Err(RunFolderError::Output(e)) => return Err(e.into()),
        Err(refused) => return Err(anyhow::Error::new(refused).context("--out")),
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
    if !matches!(outcome, Ok(Ok(()))) {
        if let Err(cleanup) = folder.abandon() {
            eprintln!("could not take back the failed run's files: {cleanup}");
        }
        return outcome.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
    }
    let files = folder.finish()?;
    let (shown, more) = files.split_at(files.len().min(8));
    let more = match more.len() {
        0 => String::new(),
        n => format!(" and {n} more files"),
    };
    println!("wrote {}/{{{}}}{more}", out.dir.display(), shown.join(", "));
    Ok(())
}
