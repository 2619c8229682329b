"""The one-robot API and the predictor from Python reproduce the in-process planners."""

import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import swarmcast as sc


def observation(episode, k, i):
    """What robot i observed at frame k of a perfectly sensed episode (ids = indices)."""
    a = episode.arrays
    n = a["robot_position_m"].shape[1]
    m = a["obstacle_position_m"].shape[1]
    others = [j for j in range(n) if j != i]
    return sc.Observation(
        k * float(a["dt_s"]),
        a["robot_position_m"][k, i],
        a["robot_velocity_mps"][k, i],
        a["goal_m"][k, i],
        roll=a["robot_attitude_rad"][k, i, 0],
        pitch=a["robot_attitude_rad"][k, i, 1],
        robot_ids=others,
        robot_positions=a["robot_position_m"][k, others],
        robot_velocities=a["robot_velocity_mps"][k, others],
        obstacle_ids=list(range(m)),
        obstacle_positions=a["obstacle_position_m"][k],
        obstacle_velocities=a["obstacle_velocity_mps"][k],
        obstacle_semi_axes=a["obstacle_semi_axes_m"][k],
    )


@pytest.mark.parametrize("planner,scenario", [("cvm", "random-moving"), ("rnn", "asymmetric-swap")])
def test_robot_step_over_an_episode_reproduces_the_in_process_commands(planner, scenario):
    scenario = sc.Scenario.builtin(scenario, instance=2, seed=0)
    episode = sc.run(scenario, planner)
    controls = episode.controls
    n = scenario.robots
    robots = [sc.Robot(i, planner, scenario=scenario) for i in range(n)]
    steps = min(len(controls), 120)
    for k in range(steps):
        for i, robot in enumerate(robots):
            command = robot.step(observation(episode, k, i))
            np.testing.assert_array_equal(command.control, controls[k, i], err_msg=f"step {k} robot {i}")
            assert command.solver_failed == bool(episode.arrays["solver_failed"][k, i])
    # Not vacuous: the robots were manoeuvring, not hovering.
    assert np.abs(controls[:steps]).max() > 0.05


def test_the_predictor_equals_the_robots_own_rust_predictions():
    scenario = sc.Scenario.builtin("asymmetric-swap", instance=0, seed=0)
    episode = sc.run(scenario, "rnn")
    # A robot of a scenario with the true states flies the default model, told so.
    robot = sc.Robot(0, "rnn", scenario=scenario)
    predictor = sc.Predictor()
    assert (predictor.history, predictor.horizon, predictor.dt_s) == (20, 20, 0.05)
    for k in range(45):
        command = robot.step(observation(episode, k, 0))
    first = max(0, 45 - predictor.history)
    positions = episode.positions_m[first:45]
    velocities = episode.velocities_mps[first:45]
    queries = command.prediction_ids
    assert queries == list(range(1, scenario.robots))
    predicted = predictor.predict(positions, velocities, queries=queries)
    assert predicted.shape == (len(queries), 20, 3)
    np.testing.assert_array_equal(predicted, command.predictions_m)
    # Longer history than the model reads: only the last T_O frames count.
    np.testing.assert_array_equal(
        predictor.predict(episode.positions_m[:45], episode.velocities_mps[:45], queries=queries),
        predicted,
    )
    # Not the constant-velocity line.
    cvm = sc.Predictor("cvm").predict(positions, velocities, queries=queries)
    assert np.abs(cvm - predicted).max() > 0.01


def test_the_default_model_reads_the_others_and_its_world():
    rng = np.random.default_rng(0)
    positions = rng.uniform(-3, 3, (20, 4, 3))
    velocities = rng.uniform(-1, 1, (20, 4, 3))
    default = sc.Predictor()
    assert sc.shipped_models() == ["interaction-conditioned", "interaction", "interaction-fast"]
    assert np.abs(
        default.predict(positions[:, :1], velocities[:, :1])
        - default.predict(positions, velocities, queries=[0])
    ).max() > 1e-4
    # Told that its inputs are 2 cm estimates, the same model predicts otherwise.
    noisy = sc.Predictor(estimated=True, position_std_m=0.02)
    assert np.abs(noisy.predict(positions, velocities) - default.predict(positions, velocities)).max() > 1e-4
    with pytest.raises(ValueError, match="position_std_m"):
        sc.Predictor(position_std_m=-1.0)
    with pytest.raises(ValueError, match="interaction-conditioned, interaction"):
        sc.Predictor("interacton")


def test_the_gil_is_released_during_a_long_evaluate():
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    thread = threading.Thread(target=count)
    thread.start()
    try:
        time.sleep(0.05)
        before = ticks
        started = time.perf_counter()
        rows = sc.evaluate(["symmetric-swap"], ["cvm"], instances=8, seed=0)
        elapsed = time.perf_counter() - started
        during = ticks - before
    finally:
        stop.set()
        thread.join()
    assert rows[0]["instances"] == 8 and rows[0]["collision_instances"] == 0
    assert elapsed > 0.1, elapsed
    # Holding the GIL would let the counter run only at Python's 5 ms switch points.
    assert during > 10_000, (during, elapsed)


def test_evaluate_returns_table_one_rows_and_is_deterministic():
    a = sc.evaluate(["pairwise-swap", sc.Scenario.builtin("symmetric-swap")], ["cvm", "go-to-goal"],
                    instances=2, seed=5)
    b = sc.evaluate(["pairwise-swap", sc.Scenario.builtin("symmetric-swap")], ["cvm", "go-to-goal"],
                    instances=2, seed=5)
    assert [(r["scenario"], r["planner"]) for r in a] == [
        ("pairwise-swap", "cvm"), ("pairwise-swap", "go-to-goal"),
        ("symmetric-swap#0", "cvm"), ("symmetric-swap#0", "go-to-goal"),
    ]
    strip = lambda rows: [{k: v for k, v in r.items() if not k.endswith("time_ms")} for r in rows]
    assert strip(a) == strip(b)
    assert a[0]["duration_s"]["mean"] > 3.0


def test_a_robot_describes_itself_with_its_defaults():
    robot = sc.Robot(planner="cvm")
    assert (robot.id, robot.planner, robot.dt_s) == (0, "cvm", 0.05)
    assert repr(robot) == 'Robot(id=0, planner="cvm")'
    assert "Command(" in repr(robot.step(sc.Observation(0.0, [0, 0, 1], [0, 0, 0], [1, 0, 1])))



def test_a_neighbours_radius_reaches_the_planner_and_a_bad_one_is_named():
    # The closed-loop effect (a larger neighbour kept at the sum of the radii) is tested in Rust
    # (crates/planners/tests/robot_api.rs); here: the radius reaches the planner.
    def plan(radii):
        obs = sc.Observation(0.0, [-3.0, 0.0, 1.2], [1.0, 0.0, 0.0], [3.0, 0.0, 1.2],
                             robot_ids=[7], robot_positions=[[-2.0, 0.7, 1.2]],
                             robot_velocities=[[0.0, 0.0, 0.0]], robot_radii=radii)
        return np.asarray(sc.Robot(planner="cvm").step(obs).plan_m)

    own = plan(None)
    np.testing.assert_array_equal(plan([0.4]), own)  # the robot's own radius
    beside = np.array([-2.0, 0.7, 1.2])
    closest = lambda p: float(np.min(np.linalg.norm(p - beside, axis=1)))  # noqa: E731
    assert closest(plan([0.9])) > closest(own) + 0.01
    with pytest.raises(ValueError, match="robot_radii"):
        sc.Observation(0.0, [0, 0, 1], [0, 0, 0], [1, 0, 1], robot_ids=[7],
                       robot_positions=[[1, 0, 1]], robot_velocities=[[0, 0, 0]],
                       robot_radii=[0.4, 0.5])
    with pytest.raises(Exception, match="radius_m"):
        sc.Robot(planner="cvm").step(sc.Observation(
            0.0, [0, 0, 1], [0, 0, 0], [1, 0, 1], robot_ids=[7], robot_positions=[[1, 0, 1]],
            robot_velocities=[[0, 0, 0]], robot_radii=[-1.0]))


def test_your_own_predictor_plans_as_the_built_in_one_it_mimics_and_its_errors_surface():
    scenario = sc.Scenario.builtin("random-moving", instance=2, seed=0)
    episode = sc.run(scenario, "cvm")
    seen = []

    def constant_velocity(query_ids, ids, positions, velocities, horizon, dt_s, **bodies):
        # The same arithmetic as the built-in constant-velocity predictor.
        seen.append((list(query_ids), list(ids), positions.shape, len(bodies["obstacle_ids"])))
        rows = [list(ids).index(q) for q in query_ids]
        t = np.arange(1, horizon + 1) * dt_s
        return positions[rows, -1, None, :] + t[None, :, None] * velocities[rows, -1, None, :]

    built_in = sc.Robot(0, "cvm", scenario=scenario)
    yours = sc.Robot(0, "cvm", scenario=scenario, predictor=constant_velocity, history_steps=5)
    assert yours.planner == "constant_velocity"
    for k in range(40):
        obs = observation(episode, k, 0)
        mine, theirs = yours.step(obs), built_in.step(obs)
        np.testing.assert_array_equal(mine.control, theirs.control, err_msg=f"step {k}")
        np.testing.assert_array_equal(mine.predictions_m, theirs.predictions_m)
    # It was shown the robots by id (itself, 0, included), 5 samples each, and the walkers.
    n = scenario.robots
    assert seen[0][1] == list(range(n)) and seen[0][2] == (n, 5, 3)
    assert 0 not in seen[0][0] and seen[0][3] == episode.arrays["obstacle_position_m"].shape[1]

    def broken(**_):
        raise RuntimeError("my model is not loaded")

    def misshapen(query_ids, horizon, **_):
        return np.zeros((len(query_ids), horizon))

    obs = observation(episode, 0, 0)
    with pytest.raises(RuntimeError, match="not loaded"):
        sc.Robot(0, "cvm", scenario=scenario, predictor=broken).step(obs)
    with pytest.raises(ValueError, match="shape"):
        sc.Robot(0, "rnn", scenario=scenario, predictor=misshapen).step(obs)
    with pytest.raises(ValueError, match="predictor"):
        sc.Robot(0, "bvc", predictor=constant_velocity)
    with pytest.raises(ValueError, match="callable"):
        sc.Robot(0, "cvm", predictor=3)


def test_a_python_predictor_and_another_thread_reading_the_robot_do_not_deadlock():
    # In a child process, so that a deadlock fails the test by its timeout instead of hanging it.
    script = textwrap.dedent("""
        import threading, time
        import numpy as np
        import swarmcast as sc
        started = threading.Event()

        def slow_constant_velocity(query_ids, ids, positions, velocities, horizon, dt_s, **_):
            started.set()
            time.sleep(0.05)  # the GIL is free meanwhile: the main thread reads the robot
            rows = [list(ids).index(q) for q in query_ids]
            t = np.arange(1, horizon + 1) * dt_s
            return positions[rows, -1, None, :] + t[None, :, None] * velocities[rows, -1, None, :]

        robot = sc.Robot(0, "cvm", predictor=slow_constant_velocity)
        obs = lambda k: sc.Observation(0.05 * k, [0, 0, 1], [0, 0, 0], [3, 0, 1], robot_ids=[5],
                                       robot_positions=[[1, 0.5, 1]], robot_velocities=[[0, 0, 0]])
        worker = threading.Thread(target=lambda: [robot.step(obs(k)) for k in range(3)])
        worker.start()
        assert started.wait(10)
        assert (robot.id, robot.planner) == (0, "slow_constant_velocity")
        worker.join()
        print("ok")
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "ok", done.stderr
