"""The examples in python/examples run and say what they claim."""

import importlib.util
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import swarmcast as sc

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_robots_in_a_python_simulator_reach_their_goals_without_collision():
    result = load("tiny_sim").fly("rnn")
    assert result["goals_reached"] == 3
    assert result["closest_m"] >= 0.8, result


def test_robots_with_a_predictor_written_in_python_reach_their_goals_without_collision():
    example = load("tiny_sim")
    result = example.fly("cvm", predictor=example.constant_acceleration)
    assert result["planner"] == "constant_acceleration"
    assert result["goals_reached"] == 3
    assert result["closest_m"] >= 0.8, result


def test_the_python_prediction_evaluation_equals_eval_prediction(tmp_path, cli):
    data = tmp_path / "d.npz"
    cli("generate", "--robots", "4", "--obstacles", "2", "--steps", "400", "--segment-steps", "200",
        "--out", str(data))
    out = tmp_path / "prediction"
    cli("eval-prediction", "--data", str(data), "--stride", "5", "--no-mpc", "--out", str(out))
    from_cli = {c["method"]: c for c in json.loads((out / "prediction.json").read_text())}
    compare = load("compare_predictors")
    predictors = {name: sc.Predictor(name, horizon=20) for name in ["interaction-conditioned", "interaction", "cvm"]}
    curves, samples = compare.error_curves(sc.load_dataset(data), predictors, stride=5)
    assert samples == from_cli["cvm"]["samples"] > 50
    for name, curve in curves.items():
        np.testing.assert_allclose(curve, from_cli[name]["error_m"], rtol=1e-12, err_msg=name)


def test_the_swap_example_plots(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "swap.png"
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "swap.py"), "--planner", "cvm", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "collision False" in done.stdout and out.stat().st_size > 10_000
