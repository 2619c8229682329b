//! Results pages: Markdown files written by the commands that measure them, each under one
//! header that says where its numbers come from (the exact command, the commit, the date and
//! the machine), so that a figure is never separated from the run that made it.

use std::path::Path;

use crate::atomic::write_bytes_atomic;
use crate::OutputError;

/// Where a results page's numbers come from.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// The command line that measured them, as typed (`swarmcast bench --out out/bench`).
    pub command: String,
    /// The source commit (`git rev-parse --short=12 HEAD` of the checkout this binary was built
    /// from), with ` + uncommitted changes` when the work tree differed; `unknown` outside one.
    pub commit: String,
    /// The day of the run (UTC, `YYYY-MM-DD`).
    pub date_utc: String,
    /// CPU model, logical cores, memory and operating system.
    pub machine: String,
}

impl Provenance {
    /// The provenance of a run of `command`, now, on this machine.
    pub fn of(command: impl Into<String>) -> Self {
        Provenance {
            command: command.into(),
            commit: source_commit(),
            date_utc: today_utc(),
            machine: machine(),
        }
    }

    /// The page header: the title, a note that the page is generated, and the provenance.
    pub fn header(&self, title: &str) -> String {
        format!(
            "# {title}\n\n\
             <!-- Written by `{command}`; not edited by hand: rerun the command to update it. -->\n\n\
             | | |\n|---|---|\n\
             | command | `{command}` |\n\
             | commit | `{commit}` |\n\
             | date | {date} (UTC) |\n\
             | machine | {machine} |\n\n",
            command = self.command,
            commit = self.commit,
            date = self.date_utc,
            machine = self.machine,
        )
    }
}

/// Writes the results page `path`: `provenance`'s header for `title`, then `body` (Markdown).
/// Atomic: the page is complete or absent.
pub fn write_page(
    path: &Path,
    provenance: &Provenance,
    title: &str,
    body: &str,
) -> Result<(), OutputError> {
    let mut page = provenance.header(title);
    page.push_str(body.trim_end());
    page.push('\n');
    write_bytes_atomic(path, page.as_bytes())
}

/// The checkout's commit, asked of `git` in the source folder this crate was built from.
fn source_commit() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(commit) if !commit.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{commit} + uncommitted changes")
            } else {
                commit
            }
        }
        _ => "unknown".to_string(),
    }
}

/// Today's date in UTC.
fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// CPU model, logical cores, memory and operating system, as far as this system tells.
pub fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("unknown CPU".to_string(), |s| s.trim().to_string());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let memory = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            let kb: f64 = s
                .lines()
                .find(|l| l.starts_with("MemTotal:"))?
                .split_whitespace()
                .nth(1)?
                .parse()
                .ok()?;
            Some(format!(", {:.0} GiB", kb / 1024.0 / 1024.0))
        })
        .unwrap_or_default();
    format!(
        "{cpu}, {cores} logical cores{memory}, {}",
        std::env::consts::OS
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn days_become_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_809), (2026, 12, 22));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn a_page_carries_its_provenance() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("page.md");
        let p = Provenance::of("swarmcast bench --out b");
        write_page(&path, &p, "Benchmarks", "| a |\n").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("# Benchmarks\n"));
        assert!(text.contains("| command | `swarmcast bench --out b` |"));
        assert!(text.contains(&format!("| date | {} (UTC) |", p.date_utc)));
        assert!(text.ends_with("| a |\n"));
    }
}
