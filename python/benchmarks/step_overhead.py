"""Measures what calling the one-robot API from Python costs on top of the same steps in Rust.

For each planner, two identical robots see the same stream of observations (one robot and
`--neighbours` others around it, `--obstacles` walking people, the clock advancing by Δt):
one is stepped from a Python loop (`Robot.step`), the other by a loop in Rust
(`_time_steps_in_rust`, observations copied out of Python first). The difference per call is
the binding's overhead: argument conversion, the GIL release, the mutex, the `Command` object.
Building an `Observation` from numpy arrays is timed on its own.

Run: python python/benchmarks/step_overhead.py [--steps 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import swarmcast as sc
from swarmcast._swarmcast import _time_steps_in_rust


def observations(steps: int, neighbours: int, obstacles: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    others = rng.uniform(-4, 4, (neighbours, 3)) + [0, 0, 1.5]
    people = rng.uniform(-4, 4, (obstacles, 3)) * [1, 1, 0] + [0, 0, 0.9]
    arrays = dict(
        robot_ids=list(range(1, neighbours + 1)),
        robot_positions=others, robot_velocities=np.zeros((neighbours, 3)),
        obstacle_ids=list(range(obstacles)), obstacle_positions=people,
        obstacle_velocities=np.zeros((obstacles, 3)),
        obstacle_semi_axes=np.tile([0.4, 0.4, 0.9], (obstacles, 1)),
    )
    build = lambda k: sc.Observation(k * 0.05, [0.0, 0.0, 1.5], [0.0, 0.0, 0.0], [3.0, 3.0, 1.5], **arrays)
    started = time.perf_counter()
    stream = [build(k) for k in range(steps)]
    build_s = (time.perf_counter() - started) / steps
    return stream, build_s


def measure(planner: str, stream) -> tuple[float, float]:
    """(Python per-call, Rust per-call) seconds, each robot fresh."""
    in_python = sc.Robot(0, planner)
    started = time.perf_counter()
    for o in stream:
        in_python.step(o)
    python_s = (time.perf_counter() - started) / len(stream)
    rust_s = _time_steps_in_rust(sc.Robot(0, planner), stream) / len(stream)
    return python_s, rust_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--neighbours", type=int, default=5)
    parser.add_argument("--obstacles", type=int, default=2)
    args = parser.parse_args()
    stream, build_s = observations(args.steps, args.neighbours, args.obstacles)
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"{args.neighbours} neighbours + {args.obstacles} obstacles, {args.steps} steps x {args.repeats}")
    print(f"Observation(...) from numpy arrays: {build_s * 1e6:.1f} us per observation")
    print(f"{'planner':<11} {'Python step':>12} {'Rust step':>10} {'overhead':>9}   (medians, us per call)")
    for planner in ["go-to-goal", "cvm", "rnn"]:
        runs = [measure(planner, stream) for _ in range(args.repeats)]
        py = statistics.median(r[0] for r in runs) * 1e6
        rs = statistics.median(r[1] for r in runs) * 1e6
        overhead = statistics.median((r[0] - r[1]) for r in runs) * 1e6
        print(f"{planner:<11} {py:12.1f} {rs:10.1f} {overhead:9.1f}")


if __name__ == "__main__":
    main()
