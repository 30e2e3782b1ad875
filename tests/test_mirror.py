"""The mirror: one command stream, several arms, identical refusals, one trajectory per arm."""

import dataclasses
import math

import numpy as np
import pytest

from arpa.arm_interface import ArmInterface, JointLimitError
from arpa.mirror import Mirror, Trajectory, frame_trajectory, running_median, tracking_error
from arpa.model import load_arm
from arpa.sim import Twin

Q1 = np.radians([30, 20, 40, -30, 10])
Q2 = np.radians([-45, -10, 20, 60, 0])


class WallClockArm(ArmInterface):
    """An arm that keeps no trajectory of its own and runs on the wall clock, as a serial arm does."""

    def __init__(self, model=None):
        self._twin = Twin(model, realtime=True)
        self.model = self._twin.model

    def move_to(self, q, duration=None):
        return self._twin.move_to(q, duration)

    def positions(self):
        return self._twin.positions()

    def is_moving(self):
        return self._twin.is_moving()

    def wait_until_still(self, timeout=10.0):
        self._twin.wait_until_still(timeout)

    def stop(self):
        self._twin.stop()

    def now(self):
        return self._twin.now()

    def close(self):
        self._twin.close()


def test_two_twins_get_the_same_commands_and_record_the_same_motion():
    with Mirror([Twin(), Twin()]) as mirror:
        mirror.move_to(Q1)
        mirror.wait_until_still()
        mirror.move_to(Q2, duration=1.2)
        mirror.wait_until_still()
        a, b = mirror.trajectories
        assert len(a) == len(b) > 50
        assert np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)
        assert np.allclose(mirror.positions(), Q2, atol=math.radians(0.1))
        assert [c.planned[0] for c in mirror.commands] == [c.planned[1] for c in mirror.commands]
        assert mirror.commands[1].planned[0] == pytest.approx(1.2)


def test_refused_for_one_arm_means_refused_for_all():
    narrow = load_arm()
    limits = narrow.joint_limits.copy()
    limits[0] = np.radians([-20, 20])
    narrow = dataclasses.replace(narrow, joint_limits=limits)
    wide, small = Twin(), Twin(narrow)
    with Mirror([wide, small]) as mirror:
        with pytest.raises(JointLimitError, match="base_yaw"):
            mirror.move_to(np.radians([30, 0, 0, 0, 0]))  # fine for the first arm, not for the second
        assert not wide.is_moving() and not small.is_moving() and mirror.commands == []
        with pytest.raises(ValueError):
            mirror.move_to([0, 0, float("nan"), 0, 0])
        with pytest.raises(ValueError):
            mirror.move_to(np.zeros(5), duration=-1)
        assert not mirror.is_moving()


def test_an_arm_without_its_own_recorder_is_sampled_while_waiting():
    wall, twin = WallClockArm(), Twin()
    with Mirror([wall, twin]) as mirror:
        planned = mirror.move_to(np.radians([12, 0, 0, 0, 0]))
        mirror.wait_until_still()
        sampled, recorded = mirror.trajectories
        assert recorded is twin.trajectory
        assert len(sampled) > 5
        assert sampled.t[-1] - sampled.t[0] >= planned - 0.03
        assert np.allclose(sampled.q[-1], recorded.q[-1])
        # the sampled trajectory follows the motion law the twin logged, within the sampling delay
        t_rel = sampled.t - mirror.commands[0].times[0]
        law = recorded.at(t_rel + mirror.commands[0].times[1])
        step_rad = math.radians(twin.model.servos[0].speed_deg_s) * 0.02  # one frame at full speed
        assert np.abs(sampled.q - law).max() <= step_rad + math.radians(0.5)


def test_command_times_are_when_each_arm_took_the_command():
    with Mirror([Twin(realtime=True), Twin()]) as mirror:
        mirror.move_to(np.radians([5, 0, 0, 0, 0]))
        assert mirror.commands[0].times == tuple(a.last_command_time for a in mirror.arms)
        mirror.wait_until_still()


def test_trajectory_sample_and_hold():
    traj = Trajectory()
    with pytest.raises(ValueError):
        traj.at([0.0])
    traj.append(0.0, np.zeros(5))
    traj.append(0.02, np.ones(5))
    assert np.array_equal(traj.at([-1, 0.0, 0.01, 0.02, 5.0])[:, 0], [0, 0, 0, 1, 1])


def test_a_mirror_needs_arms():
    with pytest.raises(ValueError):
        Mirror([])


def test_running_median_removes_short_spikes_only():
    x = np.zeros((14, 5))
    x[0, 0] = 3.0  # at the very start: removed too
    x[3, 1] = 5.0  # one frame: removed
    x[6:8, 2] = 2.0  # two frames: removed by a width of 5
    x[9:12, 3] = 1.0  # three frames: kept
    m = running_median(x)
    assert not m[:, :3].any() and np.array_equal(m[:, 3], x[:, 3])
    assert np.array_equal(running_median(x, 3)[:, 2], x[:, 2])  # width 3 keeps the two-frame one
    with pytest.raises(ValueError):
        running_median(x, 4)
    assert running_median(np.ones((2, 5))).shape == (2, 5) and running_median(np.zeros((0, 5))).shape == (0, 5)


def test_tracking_error_matches_frames_after_each_command():
    """Two twins get the same commands at different moments of their clocks: frame-matched error is zero."""
    a, b = Twin(), Twin()
    b.step(0.013)  # b's commands arrive at another phase of its frame clock
    times_a, times_b = [], []
    for q in (Q1, Q2):
        times_a.append(a.now())
        times_b.append(b.now())
        a.move_to(q)
        b.move_to(q)
        a.wait_until_still()
        b.wait_until_still()
        b.step(0.1)  # b waits longer before the next command
    err = tracking_error(a.trajectory, times_a, b.trajectory, times_b)
    assert len(err) > 50 and np.abs(err).max() == 0.0
    late = tracking_error(a.trajectory, times_a, b.trajectory, [t + 0.02 for t in times_b])
    assert np.degrees(np.abs(running_median(late)).max()) > 1.0
    with pytest.raises(ValueError):
        tracking_error(a.trajectory, times_a, b.trajectory, times_b[:1])
    a.close()
    b.close()


def test_frame_trajectory_converts_pulses():
    model = load_arm()
    traj = frame_trajectory(model, [[1472] * 5, [1472 + 590.7832] * 5])
    assert np.allclose(traj.t, [0.0, 0.02]) and np.allclose(traj.q[1], 1.0)
