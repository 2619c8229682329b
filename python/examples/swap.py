"""Runs the paper's asymmetric swap with the decentralized RNN-MPC and plots it.

Six quadrotors swap places on an irregular hexagon, each predicting the others with the shipped
interaction-aware model; the figure shows the top view of every trajectory and the smallest
distance between any two robots over time.

Run: python python/examples/swap.py [--planner rnn] [--instance 0] [--out swap.png]
(needs matplotlib: pip install matplotlib)
"""

from __future__ import annotations

import argparse

import numpy as np

import swarmcast as sc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="rnn")
    parser.add_argument("--instance", type=int, default=0)
    parser.add_argument("--out", default="swap.png")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenario = sc.Scenario.builtin("asymmetric-swap", instance=args.instance)
    episode = sc.run(scenario, args.planner)
    p = episode.positions_m
    n = p.shape[1]
    gaps = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    fig, (top, sep) = plt.subplots(1, 2, figsize=(11, 5))
    for i in range(n):
        top.plot(p[:, i, 0], p[:, i, 1], label=f"robot {i}")
        top.plot(*p[0, i, :2], "o", color=top.lines[-1].get_color())
        top.plot(*scenario.goals[i, :2], "x", color=top.lines[-1].get_color())
    top.set(xlabel="x (m)", ylabel="y (m)", title=f"{scenario.name}, {args.planner}", aspect="equal")
    top.legend(fontsize=7)
    sep.plot(episode.times_s, gaps.min(axis=(1, 2)))
    sep.axhline(2 * float(episode.arrays["robot_radius_m"]), color="k", ls="--", label="2r")
    sep.set(xlabel="t (s)", ylabel="smallest robot distance (m)")
    sep.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    m = episode.metrics
    print(f"{args.planner}: collision {m['collision']}, min separation {m['min_separation_m']:.2f} m, "
          f"{m['steps']} steps; wrote {args.out}")


if __name__ == "__main__":
    main()
