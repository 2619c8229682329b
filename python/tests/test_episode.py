"""Episodes from Python are the command line's episodes."""

import json
import math

import numpy as np
import pytest

import swarmcast as sc

# Measured wall-clock times differ from run to run; everything else is fixed by the seed.
TIMING_ARRAYS = {"planning_time_s"}
TIMING_METRICS = {"step_time_ms", "prediction_time_ms"}


@pytest.mark.parametrize("planner", ["cvm", "rnn"])
def test_a_swap_run_from_python_equals_the_cli_run(tmp_path, cli, planner):
    cli(
        "run", "--scenario", "symmetric-swap", "--instance", "1", "--seed", "3",
        "--planner", planner, "--out", str(tmp_path),
    )
    from_cli = np.load(tmp_path / "episode.npz")
    episode = sc.run(sc.Scenario.builtin("symmetric-swap", instance=1, seed=3), planner)

    assert set(episode.arrays) == set(from_cli.files)
    for name in from_cli.files:
        if name in TIMING_ARRAYS:
            assert episode.arrays[name].shape == from_cli[name].shape
            continue
        np.testing.assert_array_equal(episode.arrays[name], from_cli[name], err_msg=name)
    assert episode.arrays["control"].dtype == np.float64
    assert episode.arrays["solver_failed"].dtype == np.uint8

    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(episode.metrics) == set(metrics)
    for key in set(metrics) - TIMING_METRICS:
        if metrics[key] is None:
            # JSON has no infinity or NaN: the file writes null where Python keeps the float.
            assert not math.isfinite(episode.metrics[key]), key
        else:
            assert episode.metrics[key] == metrics[key], key
    # Not vacuous: the robots flew the swap.
    assert not episode.collided
    assert np.linalg.norm(episode.positions_m[-1] - episode.positions_m[0], axis=1).min() > 3.0


def test_the_seed_selects_the_episode():
    a = sc.run("random-moving", "cvm", seed=1)
    b = sc.run("random-moving", "cvm", seed=1)
    c = sc.run("random-moving", "cvm", seed=2)
    np.testing.assert_array_equal(a.positions_m, b.positions_m)
    assert a.positions_m.shape != c.positions_m.shape or not np.array_equal(
        a.positions_m, c.positions_m
    )


def test_out_writes_the_cli_outputs(tmp_path):
    episode = sc.run(sc.Scenario.builtin("pairwise-swap"), "cvm", out=tmp_path / "o")
    written = np.load(tmp_path / "o" / "episode.npz")
    np.testing.assert_array_equal(written["robot_position_m"], episode.positions_m)
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["steps"] == episode.metrics["steps"]
    assert (tmp_path / "o" / "trajectories.png").stat().st_size > 0


def test_a_scenario_from_arrays_is_flown_and_round_trips_through_toml():
    starts = np.array([[-2.0, 0.0, 1.2], [2.0, 0.1, 1.2]])
    scenario = sc.Scenario(
        starts, starts[::-1].copy(),
        obstacle_positions=[[0.0, 3.0, 0.9]], obstacle_velocities=[[0.0, -0.5, 0.0]],
        name="two", time_limit_s=15.0,
    )
    assert (scenario.robots, scenario.obstacles, scenario.time_limit_s) == (2, 1, 15.0)
    np.testing.assert_array_equal(scenario.goals, starts[::-1])
    again = sc.Scenario.from_toml(scenario.to_toml())
    assert again.to_toml() == scenario.to_toml()
    episode = sc.run(scenario, "cvm")
    assert not episode.collided and not episode.metrics["timeout"]
    assert episode.obstacle_positions_m.shape[1] == 1


def test_plant_and_sensing_overrides_change_the_episode():
    scenario = sc.Scenario.builtin("symmetric-swap")
    ideal = sc.run(scenario, "cvm")
    noisy = sc.run(scenario, "cvm", plant={"velocity_noise_std_mps": 0.05})
    sensed = sc.run(scenario, "cvm", sensing={"position_std_m": 0.02})
    assert not np.array_equal(ideal.positions_m[:50], noisy.positions_m[:50])
    assert not np.array_equal(ideal.positions_m[:50], sensed.positions_m[:50])


def test_large_worlds_and_formations_from_python():
    big = sc.Scenario.builtin("random-goals", robots=60, obstacles=20, world_size=24)
    assert (big.robots, big.obstacles) == (60, 20)
    starts = big.starts
    assert np.abs(starts[:, :2]).max() <= 12.0
    assert np.abs(starts[:, :2]).max() > 5.0, "the robots use the large world"
    circle = sc.Scenario.builtin("circle", robots=12)
    goals = circle.goals
    # Antipodal: each goal is the start mirrored through the centre.
    assert np.allclose(goals[:, :2], -circle.starts[:, :2])
    assert sc.Scenario.builtin("city-block", robots=20).robots == 20
    with pytest.raises(ValueError, match="world_size"):
        sc.Scenario.builtin("circle", world_size=30)
    with pytest.raises(ValueError, match="robots"):
        sc.Scenario.builtin("random-goals", robots=200, world_size=10)
