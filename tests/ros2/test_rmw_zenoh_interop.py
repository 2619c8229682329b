"""swarmcast's robot runtime against rmw_zenoh's wire format, checked only with independent
implementations (see rmw_zenoh.py): every topic of a live `swarmcast launch` received and decoded
through two routers with rmw_zenohd's settings, and ROS 2-style messages (cmd_vel, motion
capture, clock, goals) published into swarmcast processes, which act on them.

Every process a test starts is stopped when the test ends, also when it fails.
"""

from __future__ import annotations

import json
import subprocess
import threading
import time
from collections import defaultdict

import numpy as np
import pytest

import rmw_zenoh as rz


@pytest.fixture
def processes():
    started: list[subprocess.Popen] = []
    yield started
    for p in started:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def start(processes, args, **kwargs) -> subprocess.Popen:
    p = subprocess.Popen([rz.swarmcast_bin(), *args], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, **kwargs)
    processes.append(p)
    return p


def finish(p: subprocess.Popen, timeout_s: float) -> str:
    out, _ = p.communicate(timeout=timeout_s)
    assert p.returncode == 0, out
    return out


class Recorder:
    """Every sample of a domain, as raw bytes."""

    def __init__(self, s):
        self.samples = defaultdict(list)
        self.lock = threading.Lock()
        self.sub = s.declare_subscriber("0/**", self._take)

    def _take(self, sample):
        attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
        with self.lock:
            self.samples[str(sample.key_expr)].append(
                (sample.payload.to_bytes(), attachment, time.time_ns()))


def test_every_topic_of_a_live_launch_decodes_through_two_routers(tmp_path, processes):
    # Computer A: a router, the arena and the robots. Computer B: a router connected to A, and
    # the observers: a ROS 2 node with rmw_zenoh's default session, and a client, whose samples
    # can only have come through both routers.
    port_a, port_b = rz.free_port(), rz.free_port()
    router_a = rz.router(port_a)
    router_b = rz.router(port_b, connect=[port_a])
    peer, client = rz.session(port_b), rz.session(port_b, mode="client")
    seen, via_routers = Recorder(peer), Recorder(client)
    time.sleep(0.5)
    before_ns = time.time_ns()
    launch = start(processes, [
        "launch", "--scenario", "examples/scenarios/lab-four.toml", "--planner", "rnn",
        "--router", f"tcp/127.0.0.1:{port_a}", "--zenoh-config", str(rz.SESSION_CONFIG),
        "--out", str(tmp_path / "run"),
    ], cwd=rz.REPO)
    tokens: dict[str, rz.Token] = {}
    deadline = time.time() + 120
    while launch.poll() is None and time.time() < deadline:
        for t in rz.graph(peer):
            tokens[t.text] = t
        time.sleep(0.5)
    finish(launch, 60)
    after_ns = time.time_ns()

    # The graph, as `ros2 node list` / `ros2 topic info` read it.
    nodes = {t.node for t in tokens.values() if t.kind == "NN"}
    assert {"/swarmcast_arena"} | {f"/swarmcast_robot_{i}" for i in range(4)} <= {
        "/" + n.lstrip("/") for n in nodes}, nodes
    endpoints = [t for t in tokens.values() if t.kind in ("MP", "MS")]
    for t in endpoints:
        assert t.type_hash == rz.TYPESTORE.hash_rihs01(t.type_name), t.text
        assert t.qos == rz.DEFAULT_QOS, t.text

    def who(kind: str, topic: str) -> set[str]:
        return {t.node for t in endpoints if t.kind == kind and t.topic == topic}

    assert who("MP", "/robot_0/cmd_vel") == {"swarmcast_robot_0"}
    assert who("MS", "/robot_0/cmd_vel") == {"swarmcast_arena"}
    assert who("MS", "/mocap/person_1/pose") == {f"swarmcast_robot_{i}" for i in range(4)}
    assert who("MS", "/robot_2/status") == {"swarmcast_arena"}
    gids = {rz.gid(t.text): t for t in endpoints if t.kind == "MP"}

    # Every topic, decoded by rosbags, with rmw_zenoh's attachment.
    expected = {"/clock", "/arena/status", "/swarmcast/markers", "/tf"}
    for i in range(4):
        expected |= {f"/mocap/robot_{i}/pose", f"/robot_{i}/attitude", f"/robot_{i}/goal",
                     f"/robot_{i}/cmd_vel", f"/robot_{i}/cmd_vel_stamped", f"/robot_{i}/plan",
                     f"/robot_{i}/status", f"/robot_{i}/markers"}
        expected |= {f"/robot_{i}/predictions/robot_{j}" for j in range(4) if j != i}
    expected |= {"/mocap/person_0/pose", "/mocap/person_1/pose"}
    topics = set()
    for key, samples in seen.samples.items():
        domain, *topic, dds, type_hash = key.split("/")
        topic = "/" + "/".join(topic)
        type_name = rz.ros_type(dds)
        assert domain == "0" and type_hash == rz.TYPESTORE.hash_rihs01(type_name), key
        topics.add(topic)
        sequence = []
        for payload, attachment, _ in samples:
            message = rz.TYPESTORE.deserialize_cdr(payload, type_name)
            assert attachment is not None and len(attachment) == 33, (key, attachment)
            a = rz.parse_attachment(attachment)
            assert before_ns <= a.source_timestamp_ns <= after_ns, (key, a)
            publisher = gids.get(a.gid)
            assert publisher is not None and publisher.topic == topic, (key, a.gid.hex())
            sequence.append(a.sequence_number)
            if type_name == "geometry_msgs/msg/PoseStamped":
                assert message.header.frame_id == "world"
                assert np.isfinite([message.pose.position.x, message.pose.position.z]).all()
            if type_name == "geometry_msgs/msg/TwistStamped":
                assert -1.0 <= message.twist.linear.x <= 1.0
            if topic == "/swarmcast/markers":
                # 4 robots (spheres of the 0.4 m radius), 2 people, 4 goals.
                spheres = [m for m in message.markers if m.ns == "robots"]
                assert len(spheres) == 4 and all(m.scale.x == 0.8 for m in spheres)
                assert sum(m.ns == "people" for m in message.markers) == 2
                assert all(m.header.frame_id == "world" for m in message.markers)
            if topic == "/tf":
                children = {t.child_frame_id for t in message.transforms}
                assert children == {"robot_0", "robot_1", "robot_2", "robot_3",
                                    "person_0", "person_1"}, children
            if topic == "/robot_1/markers":
                lines = [m for m in message.markers if m.type == 4]
                assert len(lines) == 4 and all(len(m.points) > 1 for m in lines)
        # One publisher per key here: its sequence numbers count up from 1 without a gap.
        assert sequence == list(range(1, len(sequence) + 1)), (key, sequence[:10])
    assert expected <= topics, sorted(expected - topics)
    # What the client saw came through router B from router A.
    through = {k.split("/")[1] for k in via_routers.samples}
    assert {"clock", "robot_0", "mocap"} <= through, through
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    steps = runtime["steps"]
    for robot in runtime["robots"]:
        assert robot["commands_on_time"] >= 0.95 * steps, robot
    for s in (client, peer, router_b, router_a):
        s.close()


ONE_ROBOT = """
name = "teleop"
time_limit_s = 3.0
[[robots]]
start_m = [0.0, 0.0, 1.2]
goal_m = [4.0, 0.0, 1.2]
"""


def test_a_ros2_cmd_vel_moves_a_simulated_drone(tmp_path, processes):
    # A teleop node (no swarmcast robot process): plain geometry_msgs/Twist on /robot_0/cmd_vel.
    scenario = tmp_path / "teleop.toml"
    scenario.write_text(ONE_ROBOT)
    port = rz.free_port()
    r = rz.router(port)
    node = rz.Node(rz.session(port), "teleop_twist_keyboard")
    cmd = node.publisher("/robot_0/cmd_vel", "geometry_msgs/msg/Twist")
    arena = start(processes, [
        "arena", "--scenario", str(scenario), "--connect", f"tcp/127.0.0.1:{port}",
        "--zenoh-config", str(rz.SESSION_CONFIG), "--startup-timeout", "0.5",
        "--out", str(tmp_path / "run"),
    ])
    while arena.poll() is None:
        cmd.put(rz.twist(x=0.5))  # half the maximum forward tilt
        time.sleep(0.02)
    finish(arena, 10)
    episode = np.load(tmp_path / "run" / "episode.npz")
    x = episode["robot_position_m"][:, 0, 0]
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    robot = runtime["robots"][0]
    assert robot["plain_commands_flown"] >= 0.8 * runtime["steps"], robot
    assert x[-1] - x[0] > 1.0, x[::10]
    r.close()


def test_a_robot_process_acts_on_ros2_motion_capture_goals_and_clock(tmp_path, processes):
    # A ROS 2 motion-capture bridge, clock and goal publisher around one swarmcast robot process.
    scenario = tmp_path / "one.toml"
    scenario.write_text(ONE_ROBOT)
    port = rz.free_port()
    r = rz.router(port)
    s = rz.session(port)
    node = rz.Node(s, "mocap_bridge")
    mocap = node.publisher("/mocap/robot_0/pose", "geometry_msgs/msg/PoseStamped")
    clock = node.publisher("/clock", "rosgraph_msgs/msg/Clock")
    goal = node.publisher("/robot_0/goal", "geometry_msgs/msg/PoseStamped")
    arena_status = node.publisher("/arena/status", "std_msgs/msg/String")
    commands = Recorder(s)
    robot = start(processes, [
        "robot", "--scenario", str(scenario), "--index", "0", "--planner", "cvm",
        "--connect", f"tcp/127.0.0.1:{port}", "--zenoh-config", str(rz.SESSION_CONFIG),
    ])
    raw = s.declare_publisher(rz.key(0, "/mocap/robot_0/pose", "geometry_msgs/msg/PoseStamped"))
    time.sleep(1.0)
    clock_type = rz.msg("rosgraph_msgs/msg/Clock")

    def fly(t0: float, steps: int, goal_x: float, hostile: bool = False) -> float:
        t = t0
        for _ in range(steps):
            goal.put(rz.pose_stamped(t, (goal_x, 0.0, 1.2)))
            mocap.put(rz.pose_stamped(t, (0.0, 0.0, 1.2)))
            if hostile:
                mocap.put(rz.pose_stamped(t, (float("nan"), 0.0, 1.2)))
                mocap.put(rz.pose_stamped(t + 1e4, (9.0, 9.0, 9.0)))
                raw.put(b"\x00\x01\x00\x00garbage", attachment=rz.make_attachment(1, bytes(16)))
            clock.put(clock_type(clock=rz.stamp(t)))
            time.sleep(0.05)
            t += 0.05
        return t

    def commands_since(t_s: float) -> list:
        out = []
        for k, samples in list(commands.samples.items()):
            if "/cmd_vel_stamped/" in k:
                for payload, _, _ in samples:
                    m = rz.TYPESTORE.deserialize_cdr(payload, "geometry_msgs/msg/TwistStamped")
                    if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 >= t_s - 1e-9:
                        out.append(m)
        return out

    t = fly(0.0, 20, goal_x=3.0)
    ahead = commands_since(0.5)
    assert len(ahead) >= 10, len(ahead)
    # Towards a goal in +x the Bebop command tilts forward: linear.x > 0 (a fraction of max).
    assert np.mean([m.twist.linear.x for m in ahead]) > 0.3, [m.twist.linear.x for m in ahead]
    t_back = t
    t = fly(t, 20, goal_x=-3.0, hostile=True)
    back = commands_since(t_back + 0.5)
    assert len(back) >= 10, len(back)
    assert np.mean([m.twist.linear.x for m in back]) < -0.3, [m.twist.linear.x for m in back]
    statuses = [rz.TYPESTORE.deserialize_cdr(p, "std_msgs/msg/String").data
                for k, v in commands.samples.items() if "/robot_0/status/" in k for p, _, _ in v]
    dropped = json.loads(statuses[-1])["dropped"]
    assert dropped["non_finite"] >= 15 and dropped["out_of_window"] >= 15, dropped
    assert dropped["malformed"] >= 15, dropped
    string = rz.msg("std_msgs/msg/String")
    for _ in range(5):
        arena_status.put(string(data='{"state": "finished"}'))
        time.sleep(0.05)
    out = finish(robot, 10)
    assert "the arena finished" in out, out
    r.close()
