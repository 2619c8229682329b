"""A slow viewer must not stall a robot: a ROS 2 node connected to the arena subscribes to every
topic and takes 50 ms over each sample in zenoh's receive path, on a link with a 4 kB receive
buffer, so that the arena's queue towards it is full within seconds — while four robot processes
fly the lab swap in real time. swarmcast publishers drop samples for a congested peer instead of
blocking (as rmw_zenoh's keep-last publishers do), so motion capture, the clock and the commands
keep flowing between the arena and the robots.

Measured with the publishers set to block instead (2026-12-22, this test's setup on a 30 s
episode): 64 of 600 commands on time per robot, the rest missing (a 12 s stall); with drop,
600 of 600."""

from __future__ import annotations

import json
import time

import zenoh

import rmw_zenoh as rz
from test_rmw_zenoh_interop import finish, processes, start  # noqa: F401


def test_a_slow_viewer_does_not_stall_the_robots(tmp_path, processes):  # noqa: F811
    port = rz.free_port()
    scenario = str(rz.REPO / "examples" / "scenarios" / "lab-four.toml")
    arena = start(processes, [
        "arena", "--scenario", scenario, "--listen", f"tcp/127.0.0.1:{port}",
        "--out", str(tmp_path / "run"),
    ])
    time.sleep(0.5)
    config = zenoh.Config.from_file(str(rz.SESSION_CONFIG))
    config.insert_json5("mode", '"client"')
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{port}#so_rcvbuf=4096"]')
    viewer = zenoh.open(config)
    taken = {"n": 0}

    def slow(sample):
        taken["n"] += 1
        time.sleep(0.05)

    # Run in zenoh's receive path (not queued in Python), so that the link backs up.
    sub = viewer.declare_subscriber("0/**", zenoh.handlers.Callback(slow, indirect=False))
    for i in range(4):
        start(processes, ["robot", "--scenario", scenario, "--index", str(i), "--planner", "cvm",
                          "--connect", f"tcp/127.0.0.1:{port}"])
    started = time.time()
    out = finish(arena, 120)
    wall = time.time() - started
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    assert not metrics["collision"] and not metrics["timeout"], out
    # The viewer was congested: at most 20 samples a second of the thousands sent.
    assert taken["n"] <= 20 * wall + 50, (taken, wall)
    steps = runtime["steps"]
    for robot in runtime["robots"]:
        assert robot["commands_on_time"] >= 0.95 * steps, (robot, steps)
        assert robot["latency_ms"]["p99"] < 50.0, robot
    sub.undeclare()
    viewer.close()
