"""Type stubs of the `swarmcast._swarmcast` extension (re-exported by `swarmcast`)."""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
PathLike = Union[str, "os.PathLike[str]"]

__version__: str

class Scenario:
    """A scenario: starts and goals, obstacles, world, timing, plant, sensing, planner settings."""

    def __init__(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        obstacle_positions: Optional[ArrayLike] = None,
        obstacle_velocities: Optional[ArrayLike] = None,
        obstacle_semi_axes: Optional[ArrayLike] = None,
        name: str = "custom",
        **fields: Any,
    ) -> None:
        """From arrays (n, 3) / (m, 3); other scenario fields as keywords with their TOML values."""
    @staticmethod
    def from_toml(source: Union[str, os.PathLike[str]]) -> Scenario:
        """From a `.toml` path (str or pathlib.Path) or from TOML text (named `<string>`)."""
    @staticmethod
    def builtin(
        name: str,
        instance: int = 0,
        seed: int = 0,
        robots: Optional[int] = None,
        obstacles: Optional[int] = None,
        world_size: Optional[int] = None,
    ) -> Scenario:
        """Instance `instance` of a built-in family under `seed`; robot counts for `random-goals`,
        `circle` and `city-block`, obstacle count and world side (m) for `random-goals`."""
    @property
    def name(self) -> str: ...
    @property
    def instance(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def robots(self) -> int: ...
    @property
    def obstacles(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def time_limit_s(self) -> float: ...
    @property
    def robot_radius_m(self) -> float: ...
    @property
    def starts(self) -> np.ndarray:
        """(n, 3) m."""
    @property
    def goals(self) -> np.ndarray:
        """(n, 3) m."""
    @property
    def obstacle_positions(self) -> np.ndarray:
        """(m, 3) m, at time 0."""
    def to_toml(self) -> str: ...

class Observation:
    """What one robot observes at one instant, every other body by a unique id."""

    def __init__(
        self,
        time_s: float,
        position: ArrayLike,
        velocity: ArrayLike,
        goal: ArrayLike,
        roll: float = 0.0,
        pitch: float = 0.0,
        robot_ids: Optional[Sequence[int]] = None,
        robot_positions: Optional[ArrayLike] = None,
        robot_velocities: Optional[ArrayLike] = None,
        obstacle_ids: Optional[Sequence[int]] = None,
        obstacle_positions: Optional[ArrayLike] = None,
        obstacle_velocities: Optional[ArrayLike] = None,
        obstacle_semi_axes: Optional[ArrayLike] = None,
        robot_radii: Optional[Sequence[float]] = None,
    ) -> None: ...
    @property
    def time_s(self) -> float: ...
    @property
    def robot_ids(self) -> List[int]: ...
    @property
    def obstacle_ids(self) -> List[int]: ...

class Command:
    """One planning step's result."""

    @property
    def control(self) -> np.ndarray:
        """(3,): roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)."""
    @property
    def skipped_periods(self) -> int:
        """Control periods without an observation before this one."""
    @property
    def roll_rad(self) -> float: ...
    @property
    def pitch_rad(self) -> float: ...
    @property
    def vz_mps(self) -> float: ...
    @property
    def plan_m(self) -> np.ndarray:
        """(N, 3) planned positions of stages 1..N."""
    @property
    def solver_failed(self) -> bool: ...
    @property
    def planning_time_s(self) -> float: ...
    @property
    def prediction_time_s(self) -> float: ...
    @property
    def prediction_ids(self) -> List[int]: ...
    @property
    def predictions_m(self) -> np.ndarray:
        """(k, H, 3) predicted neighbour positions, rows in `prediction_ids` order."""
    @property
    def solve(self) -> Optional[Dict[str, Any]]: ...

class Robot:
    """One robot's planner with its memory (the one-robot API)."""

    def __init__(
        self,
        id: int = 0,
        planner: Optional[str] = None,
        model: Optional[str] = None,
        config: Union[None, Mapping[str, Any], str] = None,
        scenario: Optional[Scenario] = None,
        predictor: Optional[Callable[..., Any]] = None,
        history_steps: int = 20,
    ) -> None:
        """`predictor`: your own predictor of the neighbours (cvm or rnn robots), called with
        keyword arguments query_ids (k,), ids (n,), positions and velocities (n, history_steps, 3,
        oldest first), obstacle_ids, obstacle_positions, obstacle_velocities, obstacle_semi_axes,
        horizon and dt_s; it returns the queries' positions (k, horizon, 3) in metres."""
    def step(self, observation: Observation) -> Command:
        """Plans one step (GIL released); ValueError for an unusable observation; what your
        predictor raised, or ValueError for an answer of the wrong shape."""
    @property
    def id(self) -> int: ...
    @property
    def planner(self) -> str: ...
    @property
    def dt_s(self) -> float: ...

class Predictor:
    """The learned (`interaction-conditioned`, `interaction`, a model folder) or `cvm` predictor,
    told the world of its inputs (a conditioned model reads it)."""

    def __init__(
        self,
        model: str = "interaction-conditioned",
        horizon: Optional[int] = None,
        estimated: bool = False,
        position_std_m: float = 0.0,
        command_delay_s: float = 0.0,
    ) -> None: ...
    @property
    def history(self) -> int: ...
    @property
    def horizon(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def kind(self) -> str: ...
    def predict(
        self,
        robot_positions: ArrayLike,
        robot_velocities: ArrayLike,
        obstacle_positions: Optional[ArrayLike] = None,
        obstacle_velocities: Optional[ArrayLike] = None,
        obstacle_semi_axes: Optional[ArrayLike] = None,
        queries: Optional[Sequence[int]] = None,
    ) -> np.ndarray:
        """History (T, n, 3) in, predicted positions (len(queries), H, 3) out (m)."""

def _run(
    scenario: Scenario,
    planner: str = "rnn",
    model: Optional[str] = None,
    seed: Optional[int] = None,
    plant: Optional[Dict[str, Any]] = None,
    sensing: Optional[Dict[str, Any]] = None,
    out: Optional[str] = None,
) -> Tuple[Dict[str, np.ndarray], Dict[str, Any]]: ...
def evaluate(
    scenarios: Sequence[Union[str, Scenario]],
    planners: Sequence[str],
    instances: int = 10,
    seed: int = 0,
    model: Optional[str] = None,
    plant: Optional[Mapping[str, Any]] = None,
    sensing: Optional[Mapping[str, Any]] = None,
) -> List[Dict[str, Any]]:
    """Table I summary rows, one per (scenario, planner) pair (GIL released)."""
def load_dataset(path: PathLike) -> Dict[str, Any]:
    """The arrays of a `swarmcast generate` data set, by their file names."""
def shipped_models() -> List[str]: ...
def planners() -> List[Tuple[str, str]]: ...
def scenarios() -> List[Tuple[str, str]]: ...

class Tracker:
    """One constant-velocity Kalman filter per body, by id (motion capture to velocities)."""

    def __init__(
        self,
        position_std_m: Optional[float] = None,
        accel_psd: Optional[float] = None,
        initial_velocity_std_mps: Optional[float] = None,
        replay_window_s: Optional[float] = None,
        track_reset_m: Optional[float] = None,
    ) -> None: ...
    def update(self, id: int, time_s: float, position_m: ArrayLike) -> None:
        """Folds in a position sample (m) at `time_s`; non-finite or too-late samples are counted."""
    def estimates(self, time_s: float, max_age_s: float = 0.5) -> Dict[int, Dict[str, Any]]:
        """id -> {time_s, position_m, velocity_mps, position_std_m, velocity_std_mps}."""
    def prune(self, time_s: float, max_age_s: float) -> None: ...
    def dropped(self, id: int) -> int: ...
    def resets(self, id: int) -> int: ...

def cmd_vel(
    control: ArrayLike,
    max_tilt_rad: Optional[float] = None,
    max_vertical_speed_mps: Optional[float] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """The Bebop 2 `cmd_vel` (linear, angular) of (roll rad, pitch rad, vz m/s)."""
def control_from_cmd_vel(
    linear: ArrayLike,
    max_tilt_rad: Optional[float] = None,
    max_vertical_speed_mps: Optional[float] = None,
) -> np.ndarray:
    """The control a Bebop 2 flies for a `cmd_vel`'s linear fields."""
