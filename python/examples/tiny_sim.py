"""Drives swarmcast robots inside a simulator written in Python.

"Your simulator" here is a few lines of numpy: the Bebop 2's identified dynamics (the same
equations as swarmcast's model, but integrated with RK4 at 200 Hz rather than swarmcast's own
scheme), a walking person, and a 20 Hz control loop. Each robot is a `swarmcast.Robot` that
sees the others and the person by id, and returns roll/pitch/vertical-speed commands.

With `--own-predictor` the robots fly swarmcast's NMPC against the predictions of a predictor
written here (`constant_acceleration`), as a lab would plug in the motion model of its own stack.

Run: python python/examples/tiny_sim.py [--planner rnn|cvm|bvc] [--own-predictor]
"""

from __future__ import annotations

import argparse

import numpy as np

import swarmcast as sc

# Bebop 2 parameters (swarmcast's defaults): gravity, drag, first-order attitude/vz loops.
G, DRAG_X, DRAG_Y = 9.81, 0.25, 0.33
K_VZ, TAU_VZ, K_ROLL, TAU_ROLL, K_PITCH, TAU_PITCH = 1.2270, 0.3367, 1.1260, 0.2368, 1.1075, 0.2318


def derivative(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """State x = [p (3), v (3), roll, pitch] of n robots (n, 8); u = [roll_cmd, pitch_cmd, vz_cmd]."""
    roll, pitch = x[:, 6], x[:, 7]
    return np.column_stack([
        x[:, 3], x[:, 4], x[:, 5],
        G * np.tan(pitch) - DRAG_X * x[:, 3],
        -G * np.tan(roll) - DRAG_Y * x[:, 4],
        (K_VZ * u[:, 2] - x[:, 5]) / TAU_VZ,
        (K_ROLL * u[:, 0] - roll) / TAU_ROLL,
        (K_PITCH * u[:, 1] - pitch) / TAU_PITCH,
    ])


def rk4(x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
    k1 = derivative(x, u)
    k2 = derivative(x + h / 2 * k1, u)
    k3 = derivative(x + h / 2 * k2, u)
    k4 = derivative(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def constant_acceleration(query_ids, ids, positions, velocities, horizon, dt_s, **_bodies):
    """Your own predictor: each neighbour keeps the acceleration of its last two velocity samples
    (capped at 2 m/s²). Arrays by body: positions and velocities (n, history, 3), oldest first;
    returns the queries' positions at the next `horizon` steps, (k, horizon, 3)."""
    rows = [list(ids).index(q) for q in query_ids]
    p, v = positions[rows, -1], velocities[rows, -1]
    a = np.clip((velocities[rows, -1] - velocities[rows, -2]) / dt_s, -2.0, 2.0)
    t = (np.arange(1, horizon + 1) * dt_s)[None, :, None]
    return p[:, None, :] + v[:, None, :] * t + 0.5 * a[:, None, :] * t**2


def fly(planner: str = "rnn", time_limit_s: float = 20.0, predictor=None) -> dict:
    """Three robots with ids of your choosing cross a room while a person walks through it;
    `predictor` (a callable like `constant_acceleration`) replaces the planner's own."""
    dt, substeps = 0.05, 10
    ids = [11, 42, 7]
    starts = np.array([[-3.0, 0.0, 1.2], [2.0, -2.5, 1.2], [2.0, 2.5, 1.2]])
    goals = np.array([[3.0, 0.0, 1.2], [-2.0, 2.5, 1.2], [-2.0, -2.5, 1.2]])
    robots = [sc.Robot(i, planner, predictor=predictor, history_steps=2) for i in ids]
    x = np.zeros((3, 8))
    x[:, :3] = starts
    person_p, person_v, person_axes = np.array([0.0, -4.0, 0.9]), np.array([0.0, 0.8, 0.0]), [0.4, 0.4, 0.9]
    reached = np.zeros(3, dtype=bool)
    closest, t = np.inf, 0.0
    while t < time_limit_s and not reached.all():
        u = np.zeros((3, 3))
        for i, robot in enumerate(robots):
            others = [j for j in range(3) if j != i]
            observation = sc.Observation(
                t, x[i, :3], x[i, 3:6], goals[i], roll=x[i, 6], pitch=x[i, 7],
                robot_ids=[ids[j] for j in others],
                robot_positions=x[others, :3], robot_velocities=x[others, 3:6],
                obstacle_ids=[1], obstacle_positions=[person_p], obstacle_velocities=[person_v],
                obstacle_semi_axes=[person_axes],
            )
            u[i] = robot.step(observation).control
        for _ in range(substeps):
            x = rk4(x, u, dt / substeps)
        person_p = person_p + dt * person_v
        t += dt
        reached |= np.linalg.norm(x[:, :3] - goals, axis=1) < 0.1
        for i in range(3):
            for j in range(i + 1, 3):
                closest = min(closest, float(np.linalg.norm(x[i, :3] - x[j, :3])))
    return {"goals_reached": int(reached.sum()), "closest_m": closest, "time_s": t,
            "planner": robots[0].planner}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="rnn", choices=["rnn", "cvm", "bvc"])
    parser.add_argument("--own-predictor", action="store_true",
                        help="predict the neighbours with constant_acceleration (cvm or rnn)")
    args = parser.parse_args()
    result = fly(args.planner, predictor=constant_acceleration if args.own_predictor else None)
    print(f"{result['planner']}: {result['goals_reached']}/3 goals reached in {result['time_s']:.2f} s; "
          f"closest approach {result['closest_m']:.2f} m (2r = 0.8 m)")


if __name__ == "__main__":
    main()
