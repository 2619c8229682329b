"""Bad input raises with the Rust library's message, naming the file or argument and the field."""

import numpy as np
import pytest

import swarmcast as sc

SWAP = """
name = "pair"
dt_s = {dt}
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
"""


def test_a_bad_scenario_file_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SWAP.format(dt=5.0))
    with pytest.raises(ValueError) as err:
        sc.Scenario.from_toml(str(path))
    assert "bad.toml" in str(err.value) and "dt_s" in str(err.value)
    with pytest.raises(ValueError, match="dt_s"):
        sc.Scenario.from_toml(path)  # a pathlib.Path too


def test_malformed_toml_text_names_the_line():
    with pytest.raises(ValueError, match=r"<string>.*goal_m"):
        sc.Scenario.from_toml(SWAP.format(dt=0.05).replace("[2.0, 0.0, 1.2]", "[2.0, 0.0]"))
    with pytest.raises(ValueError, match="unknown field"):
        sc.Scenario.from_toml(SWAP.format(dt=0.05) + "colour = 3\n")


def test_a_missing_file_raises_oserror(tmp_path):
    with pytest.raises(OSError, match="missing.toml"):
        sc.Scenario.from_toml(str(tmp_path / "missing.toml"))


def test_bad_arrays_and_names():
    with pytest.raises(ValueError, match="goals"):
        sc.Scenario(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"starts: expected shape \(k, 3\)"):
        sc.Scenario(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="rnn.*go-to-goal|known"):
        sc.run("symmetric-swap", "rrn")
    with pytest.raises(ValueError, match="symmetric-swp"):
        sc.Scenario.builtin("symmetric-swp")
    with pytest.raises(ValueError, match="robots: is not a setting of `symmetric-swap`"):
        sc.Scenario.builtin("symmetric-swap", robots=3)
    with pytest.raises(ValueError, match="velocity_noise_std_mps"):
        sc.run("symmetric-swap", "cvm", plant={"velocity_noise_std_mps": -1.0})
    with pytest.raises(ValueError, match="unknown field"):
        sc.run("symmetric-swap", "cvm", plant={"noise": 0.1})
    with pytest.raises(ValueError, match="instances"):
        sc.evaluate(["symmetric-swap"], ["cvm"], instances=0)


def test_bad_robot_configs_and_observations():
    with pytest.raises(ValueError, match="horizn"):
        sc.Robot(0, "cvm", config={"planner": {"kind": "cvm", "mpc": {"horizn": 20}}})
    # The planner table holds only its own planner's settings, and never a communicating one.
    with pytest.raises(ValueError, match="model"):
        sc.Robot(0, config={"planner": {"kind": "cvm", "model": "interaction"}})
    with pytest.raises(ValueError, match="model"):
        sc.Robot(0, "bvc", model="interaction")
    with pytest.raises(ValueError, match="whole team"):
        sc.Robot(0, config={"planner": "centralized"})
    with pytest.raises(ValueError, match="whole team"):
        sc.Robot(0, "centralized")
    with pytest.raises(ValueError, match="dt_s"):
        sc.Robot(0, "cvm", config="dt_s = -1.0")
    with pytest.raises(ValueError, match="no-such-model"):
        sc.Robot(0, "rnn", model="no-such-model")
    robot = sc.Robot(0, "cvm")
    with pytest.raises(ValueError, match="position"):
        sc.Observation(0.0, [0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="robot_ids"):
        sc.Observation(0.0, [0, 0, 1], [0, 0, 0], [1, 0, 1], robot_ids=[1], robot_positions=np.zeros((2, 3)))
    duplicate = sc.Observation(
        0.0, [0, 0, 1], [0, 0, 0], [1, 0, 1], robot_ids=[4, 4], robot_positions=np.ones((2, 3))
    )
    with pytest.raises(ValueError, match="4"):
        robot.step(duplicate)
    nan = sc.Observation(0.0, [0, 0, np.nan], [0, 0, 0], [1, 0, 1])
    with pytest.raises(ValueError):
        robot.step(nan)


def test_a_truncated_dataset_names_the_file(tmp_path, cli):
    path = tmp_path / "d.npz"
    cli("generate", "--robots", "3", "--obstacles", "1", "--steps", "60", "--segment-steps", "60",
        "--out", str(path))
    data = sc.load_dataset(path)
    with np.load(path) as raw:
        for key in raw.files:
            np.testing.assert_array_equal(np.asarray(data[key]), raw[key], err_msg=key)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ValueError, match="cut.npz"):
        sc.load_dataset(cut)


def test_dicts_reach_the_library_without_a_json_detour():
    # A NaN reaches the library's own range check (JSON would have refused it earlier with a
    # message about JSON), and an integer is read where a float is expected.
    with pytest.raises(ValueError, match="dt_s"):
        sc.Robot(0, "cvm", config={"dt_s": float("nan")})
    sc.Robot(0, "cvm", config={"dt_s": 0.05, "robot_radius_m": 1})
    with pytest.raises(ValueError, match="horizon"):
        sc.Robot(0, config={"planner": {"kind": "cvm", "mpc": {"horizon": 2.5}}})
    # The planner named carries the config's NMPC settings over.
    with pytest.raises(ValueError, match="planner.mpc.horizon"):
        sc.Robot(0, "bvc", config={"planner": {"kind": "cvm", "mpc": {"horizon": 0}}})
