"""The feed-forward for sag and play: commands whose shafts come to rest on the plan."""

from dataclasses import replace

import numpy as np
import pytest

from arpa.arm_calibration import model_params, shaft_angles
from arpa.arm_interface import command_pulses
from arpa.cycle import ControllerConfig
from arpa.kinematics import tip_position
from arpa.model import load_arm
from arpa.sag import arrival_directions, commands_for, compensated, resting_tip
from arpa.servo_model import ServoErrors, ServoModel
from arpa.touch_plan import plan_touch

ARM = load_arm()


def test_arrival_directions_keep_a_joints_last_direction_until_it_moves():
    path = [[0, 0], [0.1, 0], [0.05, 0], [0.05, 0.2]]
    np.testing.assert_array_equal(arrival_directions(path), [[1, 0], [-1, 0], [-1, 1]])


@pytest.mark.parametrize("came", [-1.0, 0.0, 1.0])
def test_the_commands_come_to_rest_on_the_planned_pose(came):
    q = np.random.default_rng(3).uniform(
        *np.radians([[-60, -30, -60, -60, -60], [60, 30, 60, 60, 60]]), (20, 5)
    )
    arm = replace(ARM, arm_calibration={"play_deg": [0.8, 0.4, 0.6, 0.7, 0.5]})
    commands = commands_for(arm, q, came)
    np.testing.assert_allclose(shaft_angles(arm, model_params(arm), commands, came), q, atol=1e-9)
    assert np.abs(commands - q).max() > np.radians(0.3)  # sag and play are not nothing


def test_a_servo_unit_without_offsets_rests_on_the_compensated_plan_and_misses_the_plain_one():
    plan = plan_touch(ARM, (0.16, 0.03), ARM.home)
    raised = compensated(ARM, plan, ARM.home)
    servos = ServoModel(ARM, ServoErrors.none())  # no offset, deadband or play: only the sag

    def tip_mm(q):
        return tip_position(ARM, servos.reset(command_pulses(ARM, q))) * 1000

    planned = tip_position(ARM, plan.q_touch) * 1000
    assert np.linalg.norm(tip_mm(raised.q_touch) - planned) < 0.5  # whole-us pulses: up to 0.05 deg a joint
    assert np.linalg.norm(tip_mm(plan.q_touch) - planned) > 3.0  # the sag the compensation takes out
    assert len(raised.came) == 1 + len(raised.descent) and "sag" in raised.notes[-1]
    # the record's tip (CycleResult.tip_xyz) is where the model puts it, not the raised command's tip
    assert np.linalg.norm(resting_tip(ARM, raised, raised.q_touch) * 1000 - tip_mm(raised.q_touch)) < 0.5
    assert np.linalg.norm(tip_position(ARM, raised.q_touch) * 1000 - tip_mm(raised.q_touch)) > 3.0


def test_a_correction_place_that_does_not_exist_is_refused_by_name():
    with pytest.raises(ValueError, match="correction_at must be one of"):
        ControllerConfig(correction_at="below").check()


def test_a_command_past_a_limit_is_held_at_it_and_the_notes_say_which_joint():
    plan = plan_touch(ARM, (0.16, 0.03), ARM.home)
    lo, hi = ARM.joint_limits.T
    tight = replace(ARM, joint_limits=np.c_[lo, np.maximum(plan.q_touch, lo + 1e-3)])
    raised = compensated(tight, plan, ARM.home)
    assert np.all(tight.within_limits(np.array([raised.q_approach, *raised.descent])))
    assert any("held at the limit" in note for note in raised.notes)


def test_whether_to_expect_sag_is_the_arms_unless_the_config_says():
    from arpa.mirror import Mirror
    from arpa.sim import Twin

    with Twin(ARM) as exact, Twin(ARM, servo_errors=4) as unit:
        assert ControllerConfig().for_arm(exact).expect_sag is False
        assert ControllerConfig().for_arm(unit).expect_sag is True
        assert ControllerConfig().for_arm(Mirror([exact])).expect_sag is False
        assert ControllerConfig().for_arm(object()).expect_sag is True  # a real arm (SerialArm) has no model
        assert ControllerConfig(expect_sag=True).for_arm(exact).expect_sag is True
