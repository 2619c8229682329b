"""Motion-capture tracking and the Bebop command convention from Python, without middleware:
the pieces a ROS 2 node needs around `swarmcast.Robot`."""

import math

import numpy as np
import pytest

import swarmcast as sc


def test_the_namespace_is_the_api():
    assert set(dir(sc)) == set(sc.__all__)
    for name in ("np", "os", "Any", "dataclass", "annotations"):
        assert name not in dir(sc)
    for name in sc.__all__:
        assert hasattr(sc, name), name


def test_a_noisy_constant_velocity_track_gives_its_velocity():
    rng = np.random.default_rng(7)
    # A track that truly moves at constant velocity: little process noise.
    tracker = sc.Tracker(position_std_m=0.005, accel_psd=0.05)
    velocity = np.array([0.8, -0.5, 0.1])
    for k in range(240):  # 2 s at 120 Hz
        t = k / 120.0
        truth = np.array([1.0, 2.0, 1.0]) + velocity * t
        tracker.update(3, t, truth + rng.normal(0.0, 0.005, 3))
    t_end = 239 / 120.0
    est = tracker.estimates(t_end)[3]
    assert est["time_s"] == pytest.approx(t_end)
    error = np.abs(est["velocity_mps"] - velocity)
    assert error.max() < 0.1
    # The filter's own uncertainty covers its error.
    assert (error < 4.0 * est["velocity_std_mps"]).all()
    assert np.abs(est["position_m"] - (np.array([1.0, 2.0, 1.0]) + velocity * t_end)).max() < 0.01
    assert (est["velocity_std_mps"] > 0).all()
    # A stale body is not reported, and pruning forgets it.
    assert tracker.estimates(t_end + 2.0, max_age_s=0.5) == {}
    tracker.prune(t_end + 2.0, 0.5)
    assert tracker.estimates(t_end) == {}


def test_bad_samples_are_counted_and_bad_settings_named():
    tracker = sc.Tracker()
    tracker.update(1, 0.0, [0.0, 0.0, 1.0])
    tracker.update(1, 0.01, [math.nan, 0.0, 1.0])
    assert tracker.dropped(1) == 1
    tracker.update(1, 0.02, [5.0, 0.0, 1.0])  # a 5 m jump restarts the track
    assert tracker.resets(1) == 1
    with pytest.raises(ValueError, match="position_m: expected 3 numbers"):
        tracker.update(1, 0.03, [0.0, 1.0])
    with pytest.raises(ValueError, match="accel_psd"):
        sc.Tracker(accel_psd=-1.0)


def test_cmd_vel_follows_the_bebop_driver():
    tilt = math.radians(12.0)
    # Pitch forward accelerates along +x: +linear.x; positive roll accelerates along -y: -linear.y.
    linear, angular = sc.cmd_vel([tilt, tilt, 1.0])
    assert linear == pytest.approx([1.0, -1.0, 1.0])
    assert list(angular) == [0.0, 0.0, 0.0]
    # Halved settings double the fractions, clamped to [-1, 1]; NaN hovers.
    linear, _ = sc.cmd_vel([0.05, -0.1, 0.2], max_tilt_rad=0.2, max_vertical_speed_mps=0.5)
    assert linear == pytest.approx([-0.5, -0.25, 0.4])
    assert sc.cmd_vel([math.nan, 9.0, -9.0])[0] == pytest.approx([1.0, 0.0, -1.0])
    u = np.array([0.1, -0.05, 0.3])
    back = sc.control_from_cmd_vel(sc.cmd_vel(u)[0])
    assert back == pytest.approx(u, abs=1e-15)
    with pytest.raises(ValueError, match="max_tilt_rad"):
        sc.cmd_vel(u, max_tilt_rad=2.0)


def test_a_robot_flies_from_tracked_poses_to_cmd_vel():
    """Poses in, `cmd_vel` out: the loop of a ROS 2 node around one swarmcast robot."""
    robot = sc.Robot(0, planner="cvm")
    tracker = sc.Tracker()
    dt = 0.05
    me = np.array([0.0, 0.0, 1.0])
    goal = np.array([3.0, 0.0, 1.0])
    for k in range(20):
        t = k * dt
        tracker.update(0, t, me)
        tracker.update(1, t, [2.0, 2.0 - 0.5 * t, 1.0])
        est = tracker.estimates(t)
        cmd = robot.step(
            sc.Observation(
                t,
                est[0]["position_m"],
                est[0]["velocity_mps"],
                goal,
                robot_ids=[1],
                robot_positions=[est[1]["position_m"]],
                robot_velocities=[est[1]["velocity_mps"]],
            )
        )
        linear, _ = sc.cmd_vel(cmd.control)
        assert np.all(np.abs(linear) <= 1.0)
    # Heading for +x: the drone pitches forward.
    assert linear[0] > 0.0
