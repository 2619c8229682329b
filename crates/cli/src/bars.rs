//! Progress bars on the terminal (indicatif) for the library's progress reports.

use indicatif::{ProgressBar, ProgressStyle};
use swarmcast_eval::{Progress, Task};

/// Draws each task as a bar on stderr and prints notes above the bars.
pub struct Bars;

struct Bar(ProgressBar);

impl Task for Bar {
    fn inc(&self, n: u64) {
        self.0.inc(n);
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

impl Progress for Bars {
    fn task(&self, label: &str, total: u64) -> Box<dyn Task + '_> {
        let bar = ProgressBar::new(total).with_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len}  {per_sec}  {elapsed} elapsed, ETA {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(label.to_string());
        Box::new(Bar(bar))
    }

    fn note(&self, message: &str) {
        eprintln!("{message}");
    }
}
