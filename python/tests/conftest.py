"""Shared fixtures: the `swarmcast` command line to compare against.

The binary is `$SWARMCAST_BIN` when set (CI points it at the installed binary), else the
workspace's `target/release/swarmcast` (`cargo build --release`).
"""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def swarmcast_bin() -> str:
    path = os.environ.get("SWARMCAST_BIN") or str(REPO / "target" / "release" / "swarmcast")
    if not os.access(path, os.X_OK):
        pytest.fail(
            f"the swarmcast binary is needed to compare against the command line: {path} is "
            "missing (run `cargo build --release` or set SWARMCAST_BIN)"
        )
    return path


@pytest.fixture()
def cli(swarmcast_bin):
    """Runs the command line; fails the test with its stderr when it exits non-zero."""

    def call(*args: str) -> subprocess.CompletedProcess:
        done = subprocess.run(
            [swarmcast_bin, *args], capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, f"swarmcast {' '.join(args)} failed:\n{done.stderr}"
        return done

    return call
