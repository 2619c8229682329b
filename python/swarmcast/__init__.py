"""swarmcast: communication-free multi-robot motion planning, from Python.

Quadrotors share a space with moving obstacles; each robot runs its own nonlinear MPC and
predicts its neighbours with an interaction-aware LSTM instead of receiving their plans. This
package is a thin layer over the same Rust library as the ``swarmcast`` command line: the same
scenarios, planners, shipped models and results.

- :class:`Scenario` -- from TOML, a built-in family, or arrays.
- :func:`run` -- one episode, as an :class:`Episode` of numpy arrays and the metrics dict.
- :func:`evaluate` -- Table I summary rows over many instances.
- :class:`Robot` / :class:`Observation` / :class:`Command` -- the one-robot API, to fly
  swarmcast's planner inside your own simulator.
- :class:`Predictor` -- the learned (or constant-velocity) predictor on arrays of history.
- :func:`load_dataset` -- the arrays of a ``swarmcast generate`` data set.
- :class:`Tracker` -- per-body Kalman filters: motion-capture positions to velocities.
- :func:`cmd_vel` / :func:`control_from_cmd_vel` -- the Bebop 2 driver's command convention.

Units: metres, seconds, radians, m/s. Bad input raises ``ValueError`` with the Rust library's
message (naming the file or argument and the field); unreadable files raise ``OSError``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from concurrent.futures import Executor
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from ._swarmcast import evaluate as _evaluate_here
from ._swarmcast import (
    Command,
    Observation,
    Predictor,
    Robot,
    Scenario,
    Tracker,
    __version__,
    _evaluate_shard,
    _merge_evaluation,
    _run,
    cmd_vel,
    control_from_cmd_vel,
    load_dataset,
    planners,
    scenarios,
    shipped_models,
)

__all__ = [
    "Command",
    "Episode",
    "Observation",
    "Predictor",
    "Robot",
    "Scenario",
    "Tracker",
    "__version__",
    "cmd_vel",
    "control_from_cmd_vel",
    "evaluate",
    "load_dataset",
    "planners",
    "run",
    "scenarios",
    "shipped_models",
]


@dataclass(frozen=True)
class Episode:
    """One episode's log and metrics.

    ``arrays`` holds exactly the arrays of the command line's ``episode.npz`` (T steps, n robots,
    m obstacles, H plan stages): ``t_s`` (T+1,), ``robot_position_m``, ``robot_velocity_mps``,
    ``goal_m`` (T+1, n, 3), ``robot_attitude_rad`` (T+1, n, 2), ``control`` (T, n, 3) =
    ``[roll_cmd rad, pitch_cmd rad, vz_cmd m/s]``, ``plan_m`` (T, n, H, 3), ``solver_failed``
    and ``planning_time_s`` (T, n), ``obstacle_position_m``, ``obstacle_velocity_mps``,
    ``obstacle_semi_axes_m`` (T+1, m, 3), ``collisions`` (K, 4) = frame, kind (0 robot-robot,
    1 robot-obstacle), robot, other; ``goal_reached`` (G, 2) = robot, frame; and the scalars
    ``dt_s``, ``robot_radius_m``, ``goal_tolerance_m``. ``metrics`` is the dict of
    ``metrics.json``.
    """

    arrays: Dict[str, np.ndarray]
    metrics: Dict[str, Any]

    @property
    def times_s(self) -> np.ndarray:
        """Frame times (T+1,) (s)."""
        return self.arrays["t_s"]

    @property
    def positions_m(self) -> np.ndarray:
        """Robot positions (T+1, n, 3) (m)."""
        return self.arrays["robot_position_m"]

    @property
    def velocities_mps(self) -> np.ndarray:
        """Robot velocities (T+1, n, 3) (m/s)."""
        return self.arrays["robot_velocity_mps"]

    @property
    def controls(self) -> np.ndarray:
        """Applied controls (T, n, 3): roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)."""
        return self.arrays["control"]

    @property
    def obstacle_positions_m(self) -> np.ndarray:
        """Obstacle centres (T+1, m, 3) (m)."""
        return self.arrays["obstacle_position_m"]

    @property
    def obstacle_velocities_mps(self) -> np.ndarray:
        """Obstacle velocities (T+1, m, 3) (m/s)."""
        return self.arrays["obstacle_velocity_mps"]

    @property
    def collided(self) -> bool:
        """True when any collision happened."""
        return bool(self.metrics["collision"])


def run(
    scenario: Union[Scenario, str],
    planner: str = "rnn",
    model: Optional[str] = None,
    seed: Optional[int] = None,
    plant: Optional[Mapping[str, Any]] = None,
    sensing: Optional[Mapping[str, Any]] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Episode:
    """Runs one episode and returns it.

    ``scenario`` is a :class:`Scenario` or a built-in family name (its instance 0 under
    ``seed``). ``planner`` is ``rnn``, ``centralized``, ``shared-plans``, ``cvm``, ``bvc``, ``go-to-goal`` or a
    mixed team such as ``cvm+bvc:2``; ``model`` a shipped model name or a model folder (for
    ``rnn``). The random stream is seeded as ``swarmcast run`` seeds it, from ``seed`` (default:
    the scenario's own seed) and the scenario's instance index, so
    ``run(Scenario.builtin("symmetric-swap", 3, 7), "cvm")`` equals
    ``swarmcast run --scenario symmetric-swap --instance 3 --seed 7 --planner cvm``.
    ``plant`` (``velocity_noise_std_mps``, ``command_delay_steps``) and ``sensing``
    (``position_std_m``, ``dropout_probability``) override the scenario's. With ``out``, the
    command line's outputs (``episode.npz``, ``metrics.json``, ``trajectories.png``) are
    written there as well. The GIL is released while the episode runs.
    """
    if isinstance(scenario, str):
        scenario = Scenario.builtin(scenario, 0, 0 if seed is None else seed)
    arrays, metrics = _run(
        scenario,
        planner=planner,
        model=model,
        seed=seed,
        plant=dict(plant) if plant is not None else None,
        sensing=dict(sensing) if sensing is not None else None,
        out=os.fspath(out) if out is not None else None,
    )
    return Episode(arrays=arrays, metrics=metrics)


def _shard(*args: Any) -> str:
    """One shard of a sweep, in a worker (a module-level function, so that executors pickle it
    by name)."""
    return _evaluate_shard(*args)


def evaluate(
    scenarios: Sequence[Union[str, Scenario]],
    planners: Sequence[str],
    instances: int = 10,
    seed: int = 0,
    model: Optional[str] = None,
    plant: Optional[Mapping[str, Any]] = None,
    sensing: Optional[Mapping[str, Any]] = None,
    executor: Optional[Executor] = None,
    shards: Optional[int] = None,
) -> List[Dict[str, Any]]:
    """Table I summary rows, one per (scenario, planner) pair: dicts with the keys of the command
    line's ``summary.json``.

    ``scenarios`` holds built-in names or :class:`Scenario` objects, ``planners`` planner names
    (``"cvm+bvc:2"`` mixes teams). Without ``executor`` the episodes run here, in parallel on
    every core, with the GIL released. With any :class:`concurrent.futures.Executor` (a
    ``ProcessPoolExecutor``, a ``dask.distributed`` client's ``get_executor()``, Ray's or
    Slurm's) the sweep is split into ``shards`` parts (default: 4 per worker the executor
    reports, else 8) that run where the executor puts them and are merged here. The rows are the
    same either way but for the timing columns: every episode's seed depends on ``seed``, the
    scenario and the instance only, not on how the work is split.
    """
    if executor is None:
        return _evaluate_here(scenarios, planners, instances, seed, model, plant, sensing)
    if shards is None:
        workers = getattr(executor, "_max_workers", None)
        shards = 4 * workers if isinstance(workers, int) and workers > 0 else 8
    if not isinstance(shards, int) or shards < 1:
        raise ValueError(f"shards: must be a positive integer, got {shards!r}")
    scenarios = list(scenarios)
    planners = list(planners)
    plant = dict(plant) if plant is not None else None
    sensing = dict(sensing) if sensing is not None else None
    futures = [
        executor.submit(
            _shard, scenarios, planners, instances, seed, model, plant, sensing, i, shards
        )
        for i in range(shards)
    ]
    return _merge_evaluation([f.result() for f in futures])


def __dir__() -> list:
    """The public API only (not the modules and typing names this file imports)."""
    return sorted(__all__)
