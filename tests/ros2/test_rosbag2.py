"""swarmcast's rosbag2 recordings read by independent readers: rosbags' rosbag2 reader (its own
metadata.yaml and MCAP parsers, CDR, ROS 2 Jazzy types) and the `mcap` package (Foxglove's
reference Python reader), as `ros2 bag info/play` and Foxglove would open them."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.typesys.msg import get_types_from_msg

import rmw_zenoh as rz


def swarmcast(*args: str, cwd=None) -> str:
    p = subprocess.run([rz.swarmcast_bin(), *args], capture_output=True, text=True,
                       timeout=300, cwd=cwd)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def check_bag(bag: Path, robots: int, people: int, simulated_s: float) -> dict[str, int]:
    """Reads every message of the bag with both readers; returns messages per topic."""
    counts: dict[str, int] = {}
    with Reader(bag) as reader:
        assert reader.ros_distro == "jazzy"
        for c in reader.connections:
            assert c.ext.serialization_format == "cdr"
            assert c.digest == rz.TYPESTORE.hash_rihs01(c.msgtype), c.topic
            assert c.ext.offered_qos_profiles[0].depth == 10
        clock = []
        for connection, log_ns, raw in reader.messages():
            message = rz.TYPESTORE.deserialize_cdr(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "/clock":
                clock.append((log_ns, message.clock.sec + message.clock.nanosec * 1e-9))
            if connection.topic == "/swarmcast/markers":
                assert sum(m.ns == "robots" for m in message.markers) == robots
                assert sum(m.ns == "people" for m in message.markers) == people
            if connection.topic == "/tf":
                assert len(message.transforms) == robots + people
        assert reader.message_count == sum(counts.values())
    # Wall-clock log times: this year, not 1970; simulated time from 0 over the episode.
    wall = np.array([c[0] for c in clock]) * 1e-9
    sim = np.array([c[1] for c in clock])
    assert abs(wall[0] - time.time()) < 3600, wall[0]
    assert sim[0] == 0.0 and abs(sim[-1] - simulated_s) < 0.051, (sim[0], sim[-1])
    assert np.all(np.diff(sim) > 0)
    # The mcap reference reader: profile, schemas (parsed by rosbags' .msg parser), messages.
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1, files
    with files[0].open("rb") as f:
        r = make_reader(f)
        header = r.get_header()
        assert header.profile == "ros2"
        summary = r.get_summary()
        assert summary.statistics.message_count == sum(counts.values())
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            types = get_types_from_msg(schema.data.decode(), schema.name)
            assert schema.name in types
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            assert "offered_qos_profiles" in channel.metadata
        n = sum(1 for _ in r.iter_messages())
        assert n == sum(counts.values())
    return counts


def test_a_lockstep_launch_records_every_topic_as_a_rosbag2_bag(tmp_path):
    bag = tmp_path / "bag"
    swarmcast("launch", "--scenario", "asymmetric-swap", "--planner", "rnn", "--lockstep",
              "--record", str(bag), "--out", str(tmp_path / "run"))
    t = np.load(tmp_path / "run" / "episode.npz")["t_s"]
    counts = check_bag(bag, robots=6, people=0, simulated_s=t[-1])
    steps = len(t) - 1
    for i in range(6):
        for topic in ("cmd_vel", "cmd_vel_stamped", "plan", "markers", "status", "goal"):
            assert counts.get(f"/robot_{i}/{topic}", 0) >= steps, (topic, counts)
        assert counts[f"/robot_{i}/predictions/robot_{(i + 1) % 6}"] >= steps
    # One clock per step flown (the final frame is not flown).
    assert counts["/clock"] == steps


def test_a_real_time_launch_and_exported_episodes_are_bags_too(tmp_path):
    bag = tmp_path / "live"
    swarmcast("launch", "--scenario", "asymmetric-swap", "--planner", "rnn", "--record", str(bag),
              "--out", str(tmp_path / "run"))
    t = np.load(tmp_path / "run" / "episode.npz")["t_s"]
    counts = check_bag(bag, robots=6, people=0, simulated_s=t[-1])
    assert counts["/robot_5/markers"] >= 0.9 * (len(t) - 1), counts
    # An episode with people, flown in process and exported.
    scenario = rz.REPO / "examples" / "scenarios" / "lab-four.toml"
    swarmcast("run", "--scenario", str(scenario), "--planner", "cvm", "--record",
              str(tmp_path / "recorded"), "--out", str(tmp_path / "lab"))
    t = np.load(tmp_path / "lab" / "episode.npz")["t_s"]
    check_bag(tmp_path / "recorded", robots=4, people=2, simulated_s=t[-1])
    exported = tmp_path / "exported"
    swarmcast("export", "--episode", str(tmp_path / "lab" / "episode.npz"),
              "--rosbag2", str(exported))
    counts = check_bag(exported, robots=4, people=2, simulated_s=t[-1])
    assert counts["/clock"] == len(t) and counts["/mocap/person_1/pose"] == len(t)
    assert counts["/robot_3/cmd_vel"] == len(t) - 1 and counts["/robot_3/plan"] == len(t) - 1
    # A folder that already holds files is refused, and nothing is written into it.
    p = subprocess.run([rz.swarmcast_bin(), "export", "--episode",
                        str(tmp_path / "lab" / "episode.npz"), "--rosbag2", str(exported)],
                       capture_output=True, text=True)
    assert p.returncode != 0 and "not empty" in p.stderr, p.stderr
    assert sorted(x.name for x in exported.iterdir()) == ["exported_0.mcap", "metadata.yaml"]
