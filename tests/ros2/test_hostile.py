"""A bus that hostile publishers cannot break: while four robot processes fly the lab swap in real
time, a ROS 2 node floods motion capture at 10 kHz (malformed CDR, NaN poses, stale, future and
duplicated samples), sends 1 MB payloads and NaN goals, and publishes `/clock` backwards and far
into the future. The robots start at once, keep planning at their rate, drop what is bad (counted in their
status), never fly towards a NaN, and the episode ends without a collision."""

from __future__ import annotations

import json
import subprocess
import threading
import time

import numpy as np

import rmw_zenoh as rz
from test_rmw_zenoh_interop import Recorder, finish, processes, start  # noqa: F401


def hostile(node: rz.Node, s, stop: threading.Event, sent: dict) -> None:
    mocap = node.publisher("/mocap/robot_0/pose", "geometry_msgs/msg/PoseStamped")
    goal = node.publisher("/robot_1/goal", "geometry_msgs/msg/PoseStamped")
    clock = node.publisher("/clock", "rosgraph_msgs/msg/Clock")
    raw_goal = s.declare_publisher(rz.key(0, "/robot_1/goal", "geometry_msgs/msg/PoseStamped"))
    raw_mocap = s.declare_publisher(
        rz.key(0, "/mocap/robot_0/pose", "geometry_msgs/msg/PoseStamped"))
    clock_type = rz.msg("rosgraph_msgs/msg/Clock")
    big = b"\x00\x01\x00\x00" + bytes(1_000_000)
    old = rz.pose_stamped(0.0, (2.5, 0.0, 1.2))
    k = 0
    period = 1e-4  # 10 kHz
    next_t = time.perf_counter()
    while not stop.is_set():
        kind = k % 4
        if kind == 0:
            raw_mocap.put(b"\x00\x01\x00\x00\xff\xff\xff\x7f garbage",
                          attachment=rz.make_attachment(k, bytes(16)))
        elif kind == 1:
            mocap.put(rz.pose_stamped(time.time() % 100, (float("nan"), 0.0, 1.2)))
        elif kind == 2:
            mocap.put(old)  # duplicated and reordered: a stale sample, again and again
        else:
            mocap.put(rz.pose_stamped(1e6, (9.0, 9.0, 9.0)))  # from the future
        if k % 200 == 0:  # 50 Hz
            raw_goal.put(big)
            goal.put(rz.pose_stamped(0.0, (float("inf"), 0.0, 1.2)))
        if k % 10 == 0:  # 1 kHz
            clock.put(clock_type(clock=rz.stamp(0.0 if k % 20 == 0 else 1e6)))
        k += 1
        next_t += period
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    sent["samples"] = k


def test_hostile_publishers_do_not_break_the_robots(tmp_path, processes):  # noqa: F811
    port = rz.free_port()
    r = rz.router(port)
    s = rz.session(port)
    statuses = Recorder(s)
    node = rz.Node(s, "hostile")
    stop, sent = threading.Event(), {}
    launch = start(processes, [
        "launch", "--scenario", "examples/scenarios/lab-four.toml", "--planner", "cvm",
        "--router", f"tcp/127.0.0.1:{port}", "--zenoh-config", str(rz.SESSION_CONFIG),
        "--out", str(tmp_path / "run"),
    ], cwd=rz.REPO)
    flood = threading.Thread(target=hostile, args=(node, s, stop, sent))
    started = time.time()
    flood.start()
    try:
        out = finish(launch, 180)
    finally:
        stop.set()
        flood.join()
    rate = sent["samples"] / (time.time() - started)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    assert not metrics["collision"] and not metrics["timeout"], out
    steps = runtime["steps"]
    # A hostile /clock tick before the arena's first one must not silence the robots' "ready":
    # the arena would then wait out its 30 s start-up timeout (it did, 36 s for a 6 s flight).
    assert runtime["wall_s"] < 20, runtime["wall_s"]
    for robot in runtime["robots"]:
        # Planning at its rate: an answer on time for nearly every step.
        assert robot["commands_on_time"] >= 0.9 * steps, (robot, rate)
    episode = np.load(tmp_path / "run" / "episode.npz")
    assert np.isfinite(episode["control"]).all() and np.isfinite(episode["robot_position_m"]).all()
    dropped = {}
    for key, samples in statuses.samples.items():
        if key.split("/")[2] == "status" and key.startswith("0/robot_"):
            data = rz.TYPESTORE.deserialize_cdr(samples[-1][0], "std_msgs/msg/String").data
            status = json.loads(data)
            if "dropped" in status:
                dropped[key.split("/")[1]] = status["dropped"]
    assert len(dropped) == 4, dropped
    for robot, d in dropped.items():
        assert d["malformed"] > 0 and d["non_finite"] > 0 and d["out_of_window"] > 0, d
        assert d["clock_backwards"] > 0 and d["clock_jumps"] > 0, d
    # robot_1 also refused the megabyte goals (zeros after a valid message) and the infinite ones.
    # Each count is the robot's last status, sent at its own moment of a flood of thousands of
    # samples a second, so counts are compared per pose refused for being out of its window
    # (stale or future poses, which only the mocap flood sends): robot_1 has the goals on top.
    def excess(robot: str, reason: str) -> float:
        d, ref = dropped[robot], dropped["robot_0"]
        return d[reason] - d["out_of_window"] * ref[reason] / ref["out_of_window"]

    for reason in ("malformed", "non_finite"):
        assert excess("robot_1", reason) > 100, (reason, dropped)
        # The comparison itself: a robot that got no goals has no excess.
        assert abs(excess("robot_2", reason)) < 100, (reason, dropped)
    print(f"hostile samples: {sent['samples']} at {rate:.0f}/s; dropped: {dropped}")
    r.close()
