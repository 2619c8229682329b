//! Progress reporting without a terminal dependency: the library reports, the front end draws.

/// Receives progress from long experiments. [`NoProgress`] ignores it; the command line draws
/// progress bars.
pub trait Progress: Sync {
    /// A task of `total` units starts; its handle counts units done and ends the task on drop.
    fn task(&self, label: &str, total: u64) -> Box<dyn Task + '_>;
    /// A one-line note on what happens next.
    fn note(&self, message: &str);
}

/// One task's progress.
pub trait Task: Sync {
    /// `n` more units done.
    fn inc(&self, n: u64);
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

struct Silent;

impl Task for Silent {
    fn inc(&self, _: u64) {}
}

impl Progress for NoProgress {
    fn task(&self, _: &str, _: u64) -> Box<dyn Task + '_> {
        Box::new(Silent)
    }
    fn note(&self, _: &str) {}
}
