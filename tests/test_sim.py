"""The twin: follows the motion law frame by frame, its tip is the model's FK.

It refuses what every arm refuses.
"""

import math
import time

import numpy as np
import pytest

from arpa.arm_interface import JointLimitError, command_pulses, pulses_to_angles
from arpa.kinematics import joint_frames, tip_position
from arpa.model import load_arm
from arpa.motion import FRAME_MS, move_timing_ms, pulses_at
from arpa.motion_limits import accel_limits_us_s2, speed_limits_us_s
from arpa.sim import Twin

RNG = np.random.default_rng(5)


@pytest.fixture
def twin():
    with Twin() as t:
        yield t


def random_q(model, n):
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    return RNG.uniform(lo, hi, size=(n, 5))


def test_tip_and_link_frames_equal_fk_after_every_move(twin):
    for q in random_q(twin.model, 8):
        twin.move_to(q)
        twin.wait_until_still()
        q_now = twin.positions()
        assert np.allclose(q_now, q, atol=math.radians(0.1))  # 1 us of pulse is about 0.1 deg
        assert np.linalg.norm(twin.tip_position() - tip_position(twin.model, q_now)) < 1e-6
        assert np.abs(twin.link_frames() - joint_frames(twin.model, q_now)).max() < 1e-6


def expected_frames(model, commands, n_frames):
    """The motion law written out from pulses_at.

    commands = [(frame index at which it is sent, q, duration ms)].
    """
    speed, accel = speed_limits_us_s(model), accel_limits_us_s2(model)
    current = command_pulses(model, model.home)
    start, target, T, ramp, sent_at = current, current, 0, 0, 0
    out = []
    pending = list(commands)
    for k in range(n_frames + 1):
        if k > sent_at:
            current = pulses_at(start, target, T, (k - sent_at) * FRAME_MS, ramp)
        out.append(pulses_to_angles(model, current))
        if pending and pending[0][0] == k:  # sent just after frame k
            _, q, dur = pending.pop(0)
            start, target, sent_at = current, command_pulses(model, q), k
            T, ramp = move_timing_ms(start, target, speed, accel, dur)
    return np.array(out)


def test_joints_follow_the_motion_law_every_frame(twin):
    m = twin.model
    qa, qb, qc = np.radians([[60, 30, -45, 20, 10], [-30, -20, 70, 0, -60], [0, 10, 10, 10, 10]])
    commands = [
        (0, qa, 0),
        (40, qb, 0),
        (55, qc, 1500),
    ]  # the second interrupts a move, the third is stretched
    want = expected_frames(m, commands, 200)
    got = [twin.joint_angles()]
    for k in range(1, 201):
        for sent_at, q, dur in commands:
            if sent_at == k - 1:
                twin.move_to(q, dur / 1000 if dur else None)
        twin.sleep(FRAME_MS / 1000)
        got.append(twin.joint_angles())
    err_deg = np.degrees(np.abs(np.array(got) - want)).max()
    assert err_deg < 0.1
    assert np.allclose(twin.trajectory.q[-201:], want)  # the recorder logs the same frames
    assert np.allclose(np.diff(twin.trajectory.t), FRAME_MS / 1000)


def test_command_between_frames_starts_at_the_next_frame(twin):
    twin.sleep(0.013)
    q = np.radians([20, 0, 0, 0, 0])
    planned = twin.move_to(q)
    start, target = command_pulses(twin.model, twin.model.home), command_pulses(twin.model, q)
    T, ramp = move_timing_ms(start, target, speed_limits_us_s(twin.model), accel_limits_us_s2(twin.model))
    assert planned == pytest.approx(T / 1000)
    twin.sleep(0.007)  # t = 0.020: the first frame after the command
    assert np.allclose(twin.pulses, pulses_at(start, target, T, FRAME_MS, ramp))
    twin.wait_until_still()
    assert twin.now() == pytest.approx(0.020 * math.ceil(T / FRAME_MS))


def test_simulated_time_is_faster_than_real_time(twin):
    planned = twin.move_to(np.radians([90, 45, 90, 90, 90]))
    wall = time.perf_counter()
    twin.wait_until_still()
    wall = time.perf_counter() - wall
    assert planned > 0.5 and twin.now() >= planned
    assert wall < planned / 5
    assert not twin.is_moving()


def test_realtime_twin_follows_the_wall_clock():
    with Twin(realtime=True) as t:
        t0, wall = t.now(), time.monotonic()
        planned = t.move_to(np.radians([10, 0, 0, 0, 0]))
        t.wait_until_still()
        wall = time.monotonic() - wall
        assert wall >= planned - 0.02
        assert t.now() - t0 == pytest.approx(wall, abs=0.05)


def test_wait_until_still_times_out_in_simulated_time(twin):
    twin.move_to(np.radians([90, 0, 0, 0, 0]))
    with pytest.raises(TimeoutError):
        twin.wait_until_still(timeout=0.2)
    assert twin.now() <= 0.2 + 1e-9
    twin.stop()
    twin.sleep(0.04)
    assert not twin.is_moving()


def test_sleep_advances_simulated_time_frame_by_frame(twin):
    start, frames = twin.now(), len(twin.trajectory)
    wall = time.monotonic()
    twin.sleep(30.0)  # half a minute of simulated time, at once
    assert time.monotonic() - wall < 5.0
    assert twin.now() == pytest.approx(start + 30.0)
    assert len(twin.trajectory) - frames == 30_000 // FRAME_MS  # one sample per frame
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match="seconds"):
            twin.sleep(bad)
    assert twin.now() == pytest.approx(start + 30.0)


@pytest.mark.parametrize(
    "q, error",
    [
        (np.radians([0, 50, 0, 0, 0]), JointLimitError),  # shoulder limit is 45 deg
        (np.radians([-91, 0, 0, 0, 0]), JointLimitError),
        ([0, 0, 0, float("nan"), 0], ValueError),
        ([0, 0, 0, 0], ValueError),
        ("up", ValueError),
    ],
)
def test_bad_commands_are_refused_and_nothing_moves(twin, q, error):
    planned = twin.move_to(np.radians([10, 10, 10, 10, 10]))
    twin.sleep(planned / 2)  # mid-move
    before_q, before_n, before_pulses = twin.positions(), len(twin.trajectory), twin.pulses
    with pytest.raises(error):
        twin.move_to(q)
    assert np.array_equal(twin.pulses, before_pulses) and len(twin.trajectory) == before_n
    twin.wait_until_still()
    assert np.allclose(twin.positions(), np.radians([10, 10, 10, 10, 10]), atol=math.radians(0.1))
    assert not np.allclose(before_q, twin.positions())  # the earlier, valid move went on


@pytest.mark.parametrize("duration", [-1.0, float("nan"), "2 s"])
def test_bad_duration_is_refused(twin, duration):
    with pytest.raises(ValueError):
        twin.move_to(np.zeros(5), duration)
    assert not twin.is_moving()


def test_reset_teleports_and_is_checked(twin):
    q = np.radians([30, 20, 10, 0, -10])
    twin.reset(q)
    assert np.allclose(twin.joint_angles(), q, atol=math.radians(0.1)) and not twin.is_moving()
    with pytest.raises(JointLimitError):
        twin.reset(np.radians([0, 90, 0, 0, 0]))
    assert np.allclose(twin.joint_angles(), q, atol=math.radians(0.1))


def test_home_returns_straight_up(twin):
    twin.move_to(np.radians([30, 20, 10, 0, -10]))
    twin.wait_until_still()
    twin.home()
    twin.wait_until_still()
    assert np.allclose(twin.tip_position(), [0, 0, 0.3545], atol=1e-6)


def test_position_drive_lags_the_law_so_the_kinematic_drive_is_the_default():
    """Stiff position control reaches the target but trails the law by more than 0.1 deg while moving."""
    with Twin(drive="position") as t:
        t.move_to(np.radians([-40, 40, 60, -50, 30]))
        lag = []
        for _ in range(120):
            t.sleep(FRAME_MS / 1000)
            lag.append(np.abs(t.joint_angles() - t.positions()).max())
        assert math.degrees(lag[-1]) < 0.05  # settled (gravity sag only)
        assert math.degrees(max(lag)) > 0.1  # fails the frame-by-frame criterion


def test_close_twice_is_safe():
    t = Twin()
    t.close()
    t.close()
    with pytest.raises(RuntimeError):
        t.tip_position()


def test_bad_drive_is_refused():
    with pytest.raises(ValueError, match="drive"):
        Twin(drive="torque")


def test_the_twin_builds_the_arm_that_was_loaded_not_the_one_of_the_same_name(tmp_path):
    """An arm file that keeps the name arpa2018 but has a 20 mm longer upper arm: the twin's tip is where the
    loaded model puts it (no URDF looked up by name), and a new arm without any URDF file works too."""
    text = load_arm("arpa2018").source.read_text()
    longer, renamed = tmp_path / "longer.toml", tmp_path / "brand_new.toml"
    longer.write_text(text.replace("a = 0.069", "a = 0.089", 1))
    renamed.write_text(text.replace('name = "arpa2018"', 'name = "brand_new"', 1))
    q = np.radians([10, 30, 40, 20, 0])
    for path in (longer, renamed):
        model = load_arm(path)
        with Twin(model) as twin:
            twin.move_to(q)
            twin.wait_until_still()
            np.testing.assert_allclose(twin.tip_position(), tip_position(model, twin.positions()), atol=2e-4)
    assert load_arm(longer).name == "arpa2018" and load_arm(longer).a[2] == pytest.approx(0.089)


def test_another_arm_file_brings_its_speed_and_acceleration_limits(twin):
    import dataclasses

    from arpa.path_load import shortest_move_s

    nominal = twin.model
    gentle = dataclasses.replace(nominal, accel_deg_s2=(500.0,) * 5)
    q = np.radians([30, 20, 10, 0, 0])
    assert shortest_move_s(gentle, gentle.home, q) > shortest_move_s(nominal, nominal.home, q) + 0.1
    twin.model = gentle  # as SerialArm sends SPEED and ACCEL from its file when it connects
    assert twin.move_to(q) == pytest.approx(shortest_move_s(gentle, gentle.home, q))


def test_the_twin_camera_runs_at_its_frame_rate_on_whole_milliseconds(twin):
    from arpa.camera import TwinCamera

    camera = TwinCamera(twin)
    t0 = twin.now()
    for _ in range(30):
        camera.read()
    assert twin.now() - t0 == pytest.approx(1.0, abs=0.0011)  # 30 frames at 30 fps: one second
