"""Compares predictors on a demonstration data set: mean position error along the horizon.

The same evaluation as `swarmcast eval-prediction` (the paper's Fig. 4), written in Python over
`swarmcast.Predictor`: at every `--stride`-th frame t, every robot whose segment and goal stay
the same from t - 19 to t + 20 is a query; each predictor sees exactly the 20 frames of history
of every robot and obstacle and predicts the next 20 positions; errors are distances to the
logged positions.

Run: swarmcast generate --robots 6 --obstacles 4 --steps 2000 --out d.npz
     python python/examples/compare_predictors.py d.npz [--stride 10]
"""

from __future__ import annotations

import argparse
from typing import Dict, List

import numpy as np

import swarmcast as sc

HISTORY, HORIZON = 20, 20


def queries_at(data: dict, t: int) -> List[int]:
    """Robots whose window around frame t lies in one segment with one goal."""
    frames = slice(t - HISTORY + 1, t + HORIZON + 1)
    same_segment = np.all(data["segment"][frames] == data["segment"][t])
    if not same_segment:
        return []
    goals = data["goal"][frames]
    return [q for q in range(goals.shape[1]) if np.all(goals[:, q] == goals[0, q])]


def error_curves(data: dict, predictors: Dict[str, sc.Predictor], stride: int):
    """Mean error (m) at horizon steps 1..20 per predictor, and the number of query windows."""
    sums = {name: np.zeros(HORIZON) for name in predictors}
    samples = 0
    frames = data["position"].shape[0]
    for t in range(HISTORY - 1, frames - HORIZON):
        if t % stride:
            continue
        queries = queries_at(data, t)
        if not queries:
            continue
        past = slice(t - HISTORY + 1, t + 1)
        truth = np.swapaxes(data["position"][t + 1 : t + 1 + HORIZON, queries], 0, 1)
        for name, predictor in predictors.items():
            predicted = predictor.predict(
                data["position"][past], data["velocity"][past],
                data["obstacle_position"][past], data["obstacle_velocity"][past],
                data["obstacle_semi_axes"], queries=queries,
            )
            sums[name] += np.linalg.norm(predicted - truth, axis=-1).sum(axis=0)
        samples += len(queries)
    return {name: s / max(samples, 1) for name, s in sums.items()}, samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("--stride", type=int, default=10)
    args = parser.parse_args()
    data = sc.load_dataset(args.data)
    print(f"{args.data}: {data['position'].shape[0]} frames, {data['position'].shape[1]} robots, "
          f"{data['obstacle_position'].shape[1]} obstacles")
    predictors = {name: sc.Predictor(name, horizon=HORIZON) for name in ["interaction-conditioned", "interaction", "cvm"]}
    curves, samples = error_curves(data, predictors, args.stride)
    print(f"{samples} query windows; mean position error (m)")
    print(f"{'predictor':<12} {'0.25 s':>7} {'0.5 s':>7} {'1 s':>7}")
    for name, curve in curves.items():
        print(f"{name:<12} {curve[4]:7.3f} {curve[9]:7.3f} {curve[19]:7.3f}")


if __name__ == "__main__":
    main()
