//! Our part of a solve allocates nothing once the controller is built: checked with a counting
//! allocator. The one allocation left per solve is inside `optimization_engine` 0.12 itself: its
//! `LipschitzEstimator` (run once in `PANOCEngine::init`) allocates a workspace of n = 3N floats.
//! The test pins that down exactly — one allocation of 3N·8 bytes per solve and nothing else.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use swarmcast_core::model::{hover_state, Vehicle};
use swarmcast_mpc::{MpcConfig, Nmpc};

struct Counting;

thread_local! {
    /// Only allocations of the measuring thread count (the test harness allocates on its own).
    static MEASURING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn measuring() -> bool {
    MEASURING.try_with(|m| m.get()).unwrap_or(false)
}
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
/// Allocations whose size is not the Lipschitz workspace's.
static OTHER_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
const WORKSPACE_BYTES: usize = 3 * 20 * 8;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if measuring() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
            if layout.size() != WORKSPACE_BYTES {
                OTHER_ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
            }
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if measuring() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
            OTHER_ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn solves_do_not_allocate() {
    let cfg = MpcConfig::default();
    let n = cfg.settings.horizon;
    let dt = cfg.model.dt_s();
    let mut mpc = Nmpc::new(cfg, 5, 3);
    let mut x = hover_state([-3.0, 0.0, 1.2]);
    let goal = [3.0, 0.0, 1.2];
    let mut counted = 0;
    let mut other = 0;
    let mut iterations = 0;
    let mut runs = 0;
    let mut newton_steps = 0;
    MEASURING.with(|m| m.set(true));
    for step in 0..40 {
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let other_before = OTHER_ALLOCATIONS.load(Ordering::SeqCst);
        mpc.set_state_and_goal(&x, goal);
        mpc.clear_neighbours();
        for j in 0..5 {
            let y0 = -2.0 + j as f64;
            mpc.add_robot((1..=n).map(|k| [1.0 - 0.8 * (k + step) as f64 * dt, y0 * 0.3, 1.2]));
        }
        for o in 0..3 {
            mpc.add_obstacle(
                [0.4, 0.4, 0.9],
                (1..=n).map(|k| [0.5 * o as f64, -3.0 + (k + step) as f64 * dt, 0.9]),
            );
        }
        let report = mpc.solve();
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        if step > 0 {
            counted += after - before;
            runs += report.runs;
            newton_steps += report.gauss_newton_steps;
            other += OTHER_ALLOCATIONS.load(Ordering::SeqCst) - other_before;
        }
        iterations += report.iterations;
        x = mpc.config().model.step(&x, &mpc.control());
    }
    assert!(
        iterations > 40,
        "the solver did work ({iterations} iterations)"
    );
    assert_eq!(
        other, 0,
        "allocations other than OpEn's Lipschitz workspace during 39 solves"
    );
    // The level encounter makes some solves try the vertical starts (three PANOC runs).
    assert!(
        runs > 39,
        "vertical starts were tried ({runs} runs in 39 solves)"
    );
    assert!(
        newton_steps > 0,
        "the refinement took Gauss-Newton steps (their buffers are counted too)"
    );
    assert_eq!(
        counted, runs,
        "exactly one (OpEn-internal) allocation per PANOC run"
    );
}
