"""The secure bus of examples/zenoh/secure: a router (eclipse-zenoh, not swarmcast) with mutual
TLS and access control by certificate name; the arena and four robot processes as its clients
with their own certificates (made by make-certs.sh in the test's folder). An unauthenticated
session cannot connect; an authenticated one cannot publish where it is not allowed — a viewer
forging commands and motion capture, a robot forging another robot's commands — while the team
flies the lab swap unharmed."""

from __future__ import annotations

import json
import subprocess
import threading
import time

import pytest
import zenoh

import rmw_zenoh as rz
from test_rmw_zenoh_interop import Recorder, finish, processes, start  # noqa: F401

SECURE = rz.REPO / "examples" / "zenoh" / "secure"
SCENARIO = str(rz.REPO / "examples" / "scenarios" / "lab-four.toml")


def client(name: str, port: int, certs: str = "certs", protocol: str = "tls") -> zenoh.Session:
    config = zenoh.Config.from_file(str(SECURE / f"{name}.json5"))
    config.insert_json5("connect/endpoints", f'["{protocol}/127.0.0.1:{port}"]')
    config.insert_json5("transport/link/protocols", f'["{protocol}"]')
    for key in ("root_ca_certificate", "connect_private_key", "connect_certificate"):
        path = json.loads(config.get_json(f"transport/link/tls/{key}"))
        config.insert_json5(f"transport/link/tls/{key}", json.dumps(path.replace("certs", certs, 1)))
    return zenoh.open(config)


def test_only_known_processes_join_and_each_publishes_only_its_own_topics(
        tmp_path, processes, monkeypatch):  # noqa: F811
    subprocess.run([str(SECURE / "make-certs.sh"), str(tmp_path / "certs")], check=True,
                   capture_output=True)
    # Another authority's certificates, with the very same names.
    subprocess.run([str(SECURE / "make-certs.sh"), str(tmp_path / "outsider")], check=True,
                   capture_output=True)
    monkeypatch.chdir(tmp_path)
    port = rz.free_port()
    config = zenoh.Config.from_file(str(SECURE / "router.json5"))
    config.insert_json5("listen/endpoints", f'["tls/127.0.0.1:{port}"]')
    router = zenoh.open(config)

    # Unauthenticated: a certificate of another authority, or plain TCP.
    with pytest.raises(Exception):
        client("robot_0", port, certs="outsider")
    with pytest.raises(Exception):
        client("viewer", port, protocol="tcp")

    secure = lambda name: ["--zenoh-config", str(SECURE / f"{name}.json5"),  # noqa: E731
                           "--connect", f"tls/127.0.0.1:{port}"]
    arena = start(processes, ["arena", "--scenario", SCENARIO, *secure("arena"),
                              "--out", str(tmp_path / "run")], cwd=tmp_path)
    for i in range(4):
        start(processes, ["robot", "--scenario", SCENARIO, "--index", str(i), "--planner", "cvm",
                          *secure(f"robot_{i}")], cwd=tmp_path)

    # Authenticated but not allowed: a viewer forging commands and motion capture, and robot_1
    # forging robot_0's commands.
    viewer = client("viewer", port)
    seen = Recorder(viewer)
    impostor = client("robot_1", port)
    forgers = [
        (viewer, "/robot_0/cmd_vel", "geometry_msgs/msg/Twist", rz.twist(x=1.0)),
        (viewer, "/mocap/robot_1/pose", "geometry_msgs/msg/PoseStamped",
         rz.pose_stamped(0.0, (float("nan"), 0.0, 1.2))),
        (impostor, "/robot_0/cmd_vel", "geometry_msgs/msg/Twist", rz.twist(x=-1.0)),
    ]
    publishers = [(rz.Node(s, f"forger_{k}").publisher(topic, type_name), message)
                  for k, (s, topic, type_name, message) in enumerate(forgers)]
    stop = threading.Event()
    sent = {"n": 0}

    def forge():
        while not stop.is_set():
            for p, message in publishers:
                p.put(message)
                sent["n"] += 1
            time.sleep(0.005)

    flood = threading.Thread(target=forge)
    flood.start()
    try:
        out = finish(arena, 120)
    finally:
        stop.set()
        flood.join()
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    assert not metrics["collision"] and not metrics["timeout"], out
    steps = runtime["steps"]
    assert sent["n"] > 1000
    for robot in runtime["robots"]:
        assert robot["commands_on_time"] >= 0.95 * steps, robot
        # Only the robot's own commands arrived (one plain and one stamped per step, and the
        # hover commands around the episode): none of the thousands forged.
        assert robot["plain_commands_received"] <= steps + 5, robot
        assert robot["plain_commands_flown"] == 0, robot
    # The viewer reads everything, the robots never saw the forged motion capture.
    assert any("/clock/" in k for k in seen.samples) and any("/plan/" in k for k in seen.samples)
    statuses = [json.loads(rz.TYPESTORE.deserialize_cdr(v[-1][0], "std_msgs/msg/String").data)
                for k, v in seen.samples.items() if "/status/" in k and k.startswith("0/robot_")]
    assert len(statuses) == 4
    assert all(s.get("dropped", {}).get("non_finite", 0) == 0 for s in statuses), statuses
    for s in (viewer, impostor, router):
        s.close()
