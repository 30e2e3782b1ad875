"""The straight descent, the torque-aware return, the cycle bound and the records that carry them."""

import math

import numpy as np
import pytest

from arpa.kinematics import joint_frames, tip_position
from arpa.model import load_arm
from arpa.motion import FRAME_S
from arpa.path_load import (
    LOAD_SHARE,
    fastest_within,
    inertia_about_joints,
    load_share,
    path_time_s,
    peak_share,
    shortest_move_s,
    stall_torques,
)
from arpa.statics import gravity_torques
from arpa.touch_plan import (
    LINE_TOLERANCE,
    cycle_bound_s,
    home_candidates,
    line_deviation,
    plan_touch,
    return_home_waypoints,
    straight_line,
    touch_bound_s,
)
from arpa.urdf import link_masses

ARM = load_arm("arpa2018")
TARGETS = [(0.12, 0.04), (0.08, -0.10), (0.17, 0.0), (0.05, 0.09), (0.15, -0.09)]


@pytest.mark.parametrize("xy", TARGETS)
def test_the_descent_is_a_vertical_line_of_the_tip_within_its_tolerance(xy):
    plan = plan_touch(ARM, xy, ARM.home, approach_height=0.04)
    assert plan.ok, plan.reason
    top, bottom = tip_position(ARM, plan.q_approach), tip_position(ARM, plan.q_touch)
    np.testing.assert_allclose(top[:2], bottom[:2], atol=1e-6)  # one vertical line
    path = [plan.q_approach, *plan.descent]
    for a, b in zip(path, path[1:]):
        s = np.linspace(0, 1, 101)[:, None]
        tips = tip_position(ARM, (1 - s) * a + s * b)
        assert np.hypot(*(tips[:, :2] - bottom[:2]).T).max() <= LINE_TOLERANCE + 2e-5
        assert np.all(np.diff(tips[:, 2]) <= 1e-9)  # always going down
    np.testing.assert_array_equal(plan.descent[-1], plan.q_touch)
    assert len(plan.lift) == len(plan.descent)
    assert all(np.array_equal(a, b) for a, b in zip(plan.lift, [*plan.descent[-2::-1], plan.q_approach]))


def test_one_joint_space_move_would_stray_from_the_line_so_the_descent_is_split():
    plan = plan_touch(ARM, (0.12, 0.04), ARM.home, approach_height=0.04)
    top, bottom = tip_position(ARM, plan.q_approach), tip_position(ARM, plan.q_touch)
    assert line_deviation(ARM, plan.q_approach, plan.q_touch, top, bottom) > LINE_TOLERANCE
    assert len(plan.descent) >= 2
    loose = straight_line(ARM, plan.q_approach, plan.q_touch, plan.pitch, tolerance=0.01)
    assert len(loose) == 1  # a loose tolerance: one move


def test_the_torque_rule_picks_the_fastest_way_home_within_the_load_share():
    plan = plan_touch(ARM, (0.17, 0.0), ARM.home)
    q = plan.q_approach
    steps = return_home_waypoints(ARM, q)
    candidates = home_candidates(ARM, q)
    times = [path_time_s(ARM, [q, *c]) for c in candidates]
    peaks = [peak_share(ARM, [q, *c]).max() for c in candidates]
    within = [t for t, p in zip(times, peaks) if p <= LOAD_SHARE]
    assert path_time_s(ARM, [q, *steps]) == min(within)
    assert peak_share(ARM, [q, *steps]).max() <= LOAD_SHARE
    np.testing.assert_array_equal(steps[-1], ARM.home)
    fold = return_home_waypoints(ARM, q, home_rule="2018")
    assert path_time_s(ARM, [q, *fold]) > 2 * path_time_s(ARM, [q, *steps])


def test_a_stricter_share_rules_out_paths_and_none_within_gives_the_lowest_peak():
    q = np.radians([0, 45, 60, 30, 0])
    candidates = home_candidates(ARM, q)
    peaks = [peak_share(ARM, [q, *c]).max() for c in candidates]
    strict = sorted(peaks)[1] - 1e-6  # only the lowest-peak path is within
    assert np.allclose(fastest_within(ARM, q, candidates, strict), candidates[int(np.argmin(peaks))])
    assert np.allclose(fastest_within(ARM, q, candidates, 0.0), candidates[int(np.argmin(peaks))])
    with pytest.raises(ValueError, match="home_rule must be one of"):
        return_home_waypoints(ARM, q, home_rule="fast")


def test_load_share_is_holding_plus_accelerating_over_the_datasheet_stall_torque():
    q = np.radians([10, 30, 40, -20, 5])
    stall = stall_torques(ARM)
    assert stall[1] == pytest.approx(6.0 * 9.80665 / 100)  # Sanwa ERG-VZ: 6 kgf cm
    inertia = inertia_about_joints(ARM, q)
    want = (np.abs(gravity_torques(ARM, q)) + inertia * np.radians(ARM.accel_deg_s2)) / stall
    np.testing.assert_allclose(load_share(ARM, q), want)
    # the inertia about the shoulder: every link mass beyond it times its squared distance from the axis
    masses = link_masses(ARM)
    frames = joint_frames(ARM, q)
    points = [frames[k, :3, :3] @ com + frames[k, :3, 3] for k, (_, com) in enumerate(masses)]
    axis, origin = frames[1, :3, 2], frames[1, :3, 3]
    by_hand = sum(m * np.sum(np.cross(p - origin, axis) ** 2) for (m, _), p in zip(masses[1:], points[1:]))
    assert inertia[1] == pytest.approx(by_hand)
    assert 0.002 < inertia[1] < 0.008  # kg m^2: about 0.3 kg at 10-15 cm
    straight_up = load_share(ARM, ARM.home)
    assert straight_up[1] == pytest.approx(
        inertia_about_joints(ARM, ARM.home)[1] * np.radians(1500) / stall[1]
    )


def test_the_cycle_bound_is_the_four_moves_at_the_limits_plus_the_fixed_time():
    plan = plan_touch(ARM, (0.12, 0.04), ARM.home)
    moves = [
        (ARM.home, plan.q_approach),
        (plan.q_approach, plan.q_touch),
        (plan.q_touch, plan.q_approach),
        (plan.q_approach, ARM.home),
    ]
    want = sum(shortest_move_s(ARM, a, b) for a, b in moves) + 0.7
    assert cycle_bound_s(ARM, ARM.home, plan, 0.7) == pytest.approx(want)
    first_two = sum(shortest_move_s(ARM, a, b) for a, b in moves[:2])
    assert touch_bound_s(ARM, ARM.home, plan, 0.2) == pytest.approx(first_two + 0.2)
    # each move's time is the law's: about the largest joint angle at 150 deg/s plus one ramp
    biggest = np.degrees(np.abs(plan.q_approach - ARM.home)).max()
    assert biggest / 150 < shortest_move_s(ARM, ARM.home, plan.q_approach) < biggest / 150 + 0.11
    assert path_time_s(ARM, [ARM.home, plan.q_approach]) == pytest.approx(
        math.ceil(shortest_move_s(ARM, ARM.home, plan.q_approach) / FRAME_S) * FRAME_S
    )


def test_a_cycle_records_its_bound_and_peak_load_and_descends_straight(home_rig):
    import dataclasses

    from arpa.controller import Controller, ControllerConfig

    twin, camera, calibration = home_rig
    twin.add_marker((0.15, -0.07))
    controller = Controller(twin, camera, calibration, ControllerConfig())
    controller.ready()
    t0 = twin.now()
    result = controller.run_cycle(timeout=1)
    assert result.ok, result.reason
    # at most 20 ms a move sooner (its first frame at the next servo tick), at most 30 % later
    assert result.cycle_bound_s - 4 * 0.02 <= result.cycle_s <= 1.3 * result.cycle_bound_s
    # ready -> touch: its two moves at the limits, the acquisition's 3 frames (the first three showed the
    # marker alone and steady) and the look's 2 (30 fps)
    assert result.correction_steps == 0  # the exact twin: one look, no step
    plan = plan_touch(ARM, result.detected_xy, ARM.home)
    assert result.touch_bound_s == pytest.approx(touch_bound_s(ARM, ARM.home, plan, 5 / 30), abs=1e-3)
    # within a few servo frames of it, either side: a move's first frame comes at the next 20 ms tick after
    # the command (up to 20 ms early against the bound), its last at a whole frame; twin frames are whole ms
    assert abs(result.touch_s - result.touch_bound_s) <= 0.06
    assert len(result.peak_load) == 5 and max(result.peak_load) <= LOAD_SHARE
    traj = twin.trajectory
    q = traj.q[traj.t >= t0]
    assert result.peak_load == pytest.approx(load_share(ARM, q).max(axis=0).tolist())
    # the last 2 cm above the touch: the tip within the line tolerance of the vertical through it, plus what
    # the pulses' 1 us resolution adds (about 0.1 deg per joint: up to 0.5 mm at the tip)
    tips = tip_position(ARM, q)
    low = tips[:, 2] < result.tip_xyz[2] + controller.config.approach_height - 1e-4
    off = np.hypot(*(tips[low, :2] - np.asarray(result.tip_xyz[:2])).T)
    assert low.sum() >= 4 and off.max() <= LINE_TOLERANCE + 0.0005
    bare = dataclasses.replace(twin.model, servo_datasheets={})
    with pytest.raises(ValueError, match="stall torques"):
        Controller(_ArmWithModel(twin, bare), camera, calibration, ControllerConfig())
    Controller(_ArmWithModel(twin, bare), camera, calibration, ControllerConfig(home_rule="direct"))


class _ArmWithModel:
    """The twin seen through another arm model (here one without servo datasheets)."""

    def __init__(self, arm, model):
        self._arm, self.model = arm, model

    def __getattr__(self, name):
        return getattr(self._arm, name)


def test_path_time_rounds_each_move_up_to_whole_frames_in_whole_milliseconds(monkeypatch):
    """140 ms is 7 frames of 20 ms; a float division (0.14 / 0.02 = 7.000000000000001) made it 8."""
    import arpa.path_load as path_load

    monkeypatch.setattr(path_load, "shortest_move_s", lambda model, a, b: 0.14)
    assert path_load.path_time_s(None, [0, 1]) == pytest.approx(0.14)
    monkeypatch.setattr(path_load, "shortest_move_s", lambda model, a, b: 0.141)
    assert path_load.path_time_s(None, [0, 1, 2]) == pytest.approx(0.32)
