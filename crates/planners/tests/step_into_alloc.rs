//! `RobotController::step_into` allocates nothing once warm, for the cvm and the rnn robot:
//! checked with a counting allocator. The only allocations allowed are `optimization_engine`'s
//! own per-solve Lipschitz workspace of 3N floats (see `crates/mpc/tests/no_alloc.rs`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use swarmcast_core::model::{Vehicle, VehicleModel};
use swarmcast_core::observation::{EgoState, RobotObservation, TrackedObstacle, TrackedRobot};
use swarmcast_planners::{PlannerKind, RobotController, StepOutput};

struct Counting;

thread_local! {
    /// Only the measuring thread's allocations count (the test harness allocates on its own).
    static MEASURING: Cell<bool> = const { Cell::new(false) };
}

fn measuring() -> bool {
    MEASURING.try_with(Cell::get).unwrap_or(false)
}

/// Allocations of another size than the solver's Lipschitz workspace.
static OTHER: AtomicUsize = AtomicUsize::new(0);
/// Their sizes (the first few), to say what allocated.
static SIZES: [AtomicUsize; 8] = [const { AtomicUsize::new(0) }; 8];
const WORKSPACE_BYTES: usize = 3 * 20 * 8;

fn count(size: usize) {
    let k = OTHER.fetch_add(1, Ordering::SeqCst);
    if k < SIZES.len() {
        SIZES[k].store(size, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if measuring() && layout.size() != WORKSPACE_BYTES {
            count(layout.size());
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if measuring() {
            count(new_size);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Robot 0 at the origin among five neighbours on a circle, moving, and two walkers.
fn observation(t: f64) -> RobotObservation {
    let ego = EgoState::from_state(&VehicleModel::default().rest_state([0.0, 0.0, 1.2]));
    let robots = (1..=5u64).map(|id| {
        let a = id as f64 + 0.3 * t;
        TrackedRobot::new(
            id,
            [2.5 * a.cos(), 2.5 * a.sin(), 1.2],
            [-0.75 * a.sin(), 0.75 * a.cos(), 0.0],
        )
    });
    let walkers = (0..2u64).map(|k| {
        let x = -3.0 + 0.8 * t + k as f64;
        TrackedObstacle::new(
            100 + k,
            [x, 2.0 - 4.0 * k as f64, 0.9],
            [0.8, 0.0, 0.0],
            [0.4, 0.4, 0.9],
        )
    });
    RobotObservation::new(t, ego, [3.0, 0.5, 1.2])
        .with_robots(robots)
        .with_obstacles(walkers)
}

fn other_allocations_once_warm(kind: PlannerKind) -> (usize, Vec<usize>) {
    let mut robot = RobotController::builder(0, kind).build().unwrap();
    let mut out = StepOutput::default();
    let mut obs = observation(0.0);
    // Warm: the memory fills, every buffer reaches its size.
    for k in 0..40 {
        obs.clone_from(&observation(k as f64 * 0.05));
        robot.step_into(&obs, &mut out).unwrap();
    }
    let next: Vec<RobotObservation> = (40..70).map(|k| observation(k as f64 * 0.05)).collect();
    OTHER.store(0, Ordering::SeqCst);
    MEASURING.with(|m| m.set(true));
    for o in &next {
        robot.step_into(o, &mut out).unwrap();
    }
    MEASURING.with(|m| m.set(false));
    let n = OTHER.load(Ordering::SeqCst);
    let sizes = SIZES
        .iter()
        .take(n.min(SIZES.len()))
        .map(|s| s.load(Ordering::SeqCst))
        .collect();
    (n, sizes)
}

#[test]
fn warm_cvm_and_rnn_robot_steps_do_not_allocate() {
    for kind in [PlannerKind::Cvm, PlannerKind::Rnn] {
        let (n, sizes) = other_allocations_once_warm(kind);
        assert_eq!(
            n, 0,
            "{kind}: {n} allocations in 30 warm steps (sizes {sizes:?})"
        );
    }
}
