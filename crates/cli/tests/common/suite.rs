//! The harness of the bad-input suites (included by `#[path]` in the test files of both
//! binaries): each case runs in its own empty folder holding only its inputs and must exit 2
//! with one line naming what it expects, leaving no output behind.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// One malformed input: the files it writes, the command line, and what the message must name.
pub struct Case {
    /// What the case is, for the failure list.
    pub name: &'static str,
    pub files: Vec<(String, Vec<u8>)>,
    pub args: Vec<String>,
    pub expect: Vec<&'static str>,
}

/// A case that runs `args` (split at spaces) and whose message must name each of `expect`.
pub fn case(name: &'static str, args: &str, expect: &[&'static str]) -> Case {
    Case {
        name,
        files: vec![],
        args: args.split_whitespace().map(String::from).collect(),
        expect: expect.to_vec(),
    }
}

impl Case {
    /// Writes `text` to the file `name` of the case's folder before it runs.
    pub fn file(mut self, name: &str, text: impl Into<Vec<u8>>) -> Self {
        self.files.push((name.to_string(), text.into()));
        self
    }
}

/// Every file and folder below `dir` (folders end in `/`): a refused run may leave neither.
pub fn files_below(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(here) = stack.pop() {
        for entry in std::fs::read_dir(&here).unwrap() {
            let path = entry.unwrap().path();
            let relative = path
                .strip_prefix(dir)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if path.is_dir() {
                out.insert(format!("{relative}/"));
                stack.push(path);
            } else {
                out.insert(relative);
            }
        }
    }
    out
}

/// What went wrong with each case of `all` run by the binary `exe`: none when all pass.
pub fn failures(exe: &Path, all: Vec<Case>) -> Vec<String> {
    let mut failures = Vec::new();
    for case in all {
        let dir = tempfile::tempdir().unwrap();
        for (name, bytes) in &case.files {
            let path = dir.path().join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, bytes).unwrap();
        }
        let before = files_below(dir.path());
        let out = Command::new(exe)
            .args(&case.args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let problems: Vec<String> = [
            (out.status.code() != Some(2)).then(|| format!("exit {:?}", out.status.code())),
            (err.trim().lines().count() != 1).then(|| "not one line".to_string()),
            case.expect
                .iter()
                .find(|needle| !err.contains(**needle))
                .map(|needle| format!("does not name `{needle}`")),
            (files_below(dir.path()) != before).then(|| {
                let left: Vec<_> = files_below(dir.path())
                    .difference(&before)
                    .cloned()
                    .collect();
                format!("left {left:?}")
            }),
        ]
        .into_iter()
        .flatten()
        .collect();
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {} — stderr: {}",
                case.name,
                problems.join(", "),
                err.trim()
            ));
        }
    }
    failures
}
