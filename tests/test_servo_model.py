"""The servo model: each effect against its formula, the unit draws, the datasheets, the Twin hook."""

import dataclasses
import math

import numpy as np
import pytest

from arpa.arm_interface import command_pulses
from arpa.kinematics import tip_position
from arpa.model import ArmFileError, load_arm, parse_arm
from arpa.motion import FRAME_S
from arpa.servo_datasheet import KGF_CM
from arpa.servo_model import SPREADS, SUBSTEPS, ServoErrors, ServoModel, servo_specs
from arpa.statics import gravity_torques

ARM = load_arm("arpa2018")
N = ARM.n_joints
US_PER_RAD = np.array([s.us_per_rad for s in ARM.servos])


def errors(**fields) -> ServoErrors:
    return dataclasses.replace(ServoErrors.none(N), **{k: np.asarray(v, float) for k, v in fields.items()})


def settle(model: ServoModel, q, frames: int = 50) -> np.ndarray:
    pulses = command_pulses(ARM, q)
    for _ in range(frames):
        shaft = model.frame(pulses)
    return shaft


def at_rest(model: ServoModel, q_from, q_to) -> np.ndarray:
    """The shafts at rest after resting at q_from, then at q_to (rad)."""
    model.reset(command_pulses(ARM, q_from))
    return settle(model, q_to)


def nominal(q) -> np.ndarray:
    """The angles the rounded pulses of q mean nominally (rad)."""
    return np.array([s.to_rad(p) for s, p in zip(ARM.servos, command_pulses(ARM, q))])


YAW_MOVE = (np.radians([-20, 0, 0, 0, 0]), np.radians([25, 0, 0, 0, 0]))  # the base yaw carries no load


def test_offset_and_scale_move_the_shaft_to_one_plus_s_times_q_plus_o():
    model = ServoModel(ARM, errors(offset_rad=[0.1, 0, 0, 0, 0], scale=[0.03, 0, 0, 0, 0]))
    shaft = at_rest(model, *YAW_MOVE)
    assert shaft[0] == pytest.approx(1.03 * nominal(YAW_MOVE[1])[0] + 0.1, abs=1e-9)


@pytest.mark.parametrize("sign", [1, -1])
def test_deadband_stops_the_shaft_half_a_deadband_short_on_the_side_it_came_from(sign):
    model = ServoModel(ARM, errors(deadband_us=[6.0, 0, 0, 0, 0]))
    start, end = YAW_MOVE if sign > 0 else YAW_MOVE[::-1]
    shaft = at_rest(model, start, end)
    assert shaft[0] == pytest.approx(nominal(end)[0] - sign * 3.0 / US_PER_RAD[0], abs=1e-9)


def test_backlash_leaves_the_output_half_a_gap_behind_and_a_reversal_smaller_than_the_gap_does_not_move_it():
    b = math.radians(1.0)
    model = ServoModel(ARM, errors(backlash_rad=[b, 0, 0, 0, 0]))
    shaft = at_rest(model, *YAW_MOVE)
    assert shaft[0] == pytest.approx(nominal(YAW_MOVE[1])[0] - b / 2, abs=1e-9)
    back = YAW_MOVE[1] - np.radians([0.8, 0, 0, 0, 0])  # less than the gap of 1 deg
    assert settle(model, back)[0] == pytest.approx(shaft[0], abs=1e-12)
    further = YAW_MOVE[1] - np.radians([3.0, 0, 0, 0, 0])
    assert settle(model, further)[0] == pytest.approx(nominal(further)[0] + b / 2, abs=1e-9)


LEAN = np.radians([10, 35, 30, 20, 10])


def test_sag_is_the_static_load_torque_over_the_stiffness():
    model = ServoModel(ARM, ServoErrors.none(N))
    shaft = at_rest(model, ARM.home, LEAN)
    tau = gravity_torques(ARM, shaft)
    k = np.array([s.stiffness_nm_per_rad for s in servo_specs(ARM)])
    assert abs(tau[1]) > 0.1  # the shoulder really is loaded in this pose
    np.testing.assert_allclose(shaft, nominal(LEAN) - tau / k, atol=1e-9)
    np.testing.assert_allclose(model.reset(command_pulses(ARM, LEAN)), shaft, atol=1e-6)  # reset: at rest too


def weak_shoulder(stall_nm: float):
    spec = ARM.servo_datasheets["Sanwa ERG-VZ"]
    sheets = dict(
        ARM.servo_datasheets, weak=dataclasses.replace(spec, model="weak", stall_torque_nm=stall_nm)
    )
    servos = list(ARM.servos)
    servos[1] = dataclasses.replace(servos[1], model="weak")
    return dataclasses.replace(ARM, servos=tuple(servos), servo_datasheets=sheets)


def test_a_servo_asked_for_more_than_its_stall_torque_stops_where_it_is():
    arm = weak_shoulder(0.05)  # the shoulder's load at LEAN is ~0.2 N m
    model = ServoModel(arm, ServoErrors.none(N))
    model.reset(command_pulses(arm, LEAN))
    before = model.shaft.copy()
    assert abs(model.load()[1]) > 0.05
    after = settle(model, np.radians([20, 10, 30, 20, 10]))
    assert after[1] == before[1]  # stalled: not a micro-radian of motion
    assert after[0] != before[0]  # the others move on


def test_the_slew_speed_drops_with_load_on_the_torque_speed_line():
    model = ServoModel(ARM, ServoErrors.none(N))
    model.reset(command_pulses(ARM, LEAN))
    x0, tau = model.servo.copy(), model.load()
    model.frame(command_pulses(ARM, np.radians([-30, -5, -10, -20, -30])))  # far: every drive saturated
    speed = np.array([s.no_load_speed_rad_s for s in servo_specs(ARM)])
    stall = np.array([s.stall_torque_nm for s in servo_specs(ARM)])
    np.testing.assert_allclose(model.servo - x0, -speed * (1 + tau / stall) * FRAME_S, rtol=1e-9)
    assert abs(model.servo[1] - x0[1]) < speed[1] * FRAME_S * 0.95  # the loaded shoulder is slower


def test_inside_the_band_the_servo_is_a_first_order_lag_of_band_over_no_load_speed():
    model = ServoModel(ARM, ServoErrors.none(N))
    model.reset(command_pulses(ARM, ARM.home))
    step = np.radians([1.0, 0, 0, 0, 0])  # inside the base servo's 2 deg band
    model.frame(command_pulses(ARM, step))
    lag = servo_specs(ARM)[0].lag_s
    e0 = nominal(step)[0]
    expected = e0 * (1 - FRAME_S / SUBSTEPS / lag) ** SUBSTEPS  # the 1 ms steps of e' = -e / T
    assert e0 - model.shaft[0] == pytest.approx(expected, rel=1e-9)
    assert abs(expected - e0 * math.exp(-FRAME_S / lag)) < 0.015 * e0  # Euler: within 1.5 % of the step


def test_units_are_drawn_from_the_seed_within_the_documented_spreads():
    a, b, c = ServoErrors.draw(3), ServoErrors.draw(3), ServoErrors.draw(4)
    np.testing.assert_array_equal(a.offset_rad, b.offset_rad)
    assert not np.array_equal(a.offset_rad, c.offset_rad)
    many = [ServoErrors.draw(s) for s in range(50)]
    offsets = np.degrees([u.offset_rad for u in many])
    lo, hi = SPREADS["offset_deg"]
    assert offsets.min() >= lo and offsets.max() <= hi and np.median(np.abs(offsets)) > 3.0
    backlash = np.degrees([u.backlash_rad for u in many])
    assert backlash.min() >= SPREADS["backlash_deg"][0] and backlash.max() <= SPREADS["backlash_deg"][1]


@pytest.mark.parametrize("seed", [-1, 1.5, True, "1"])
def test_a_bad_seed_is_refused(seed):
    with pytest.raises(ValueError, match="seed"):
        ServoErrors.draw(seed)


def test_explicit_errors_are_checked_field_by_field():
    with pytest.raises(ValueError, match="backlash_rad"):
        ServoModel(ARM, errors(backlash_rad=[-0.01, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="offset_rad"):
        ServoModel(ARM, dataclasses.replace(ServoErrors.none(N), offset_rad=np.zeros(3)))


def test_the_datasheets_load_in_si_with_their_source():
    spec = ARM.servo_datasheets["Savox SC0252MG"]
    assert spec.stall_torque_nm == pytest.approx(10.5 * KGF_CM)
    assert spec.no_load_speed_rad_s == pytest.approx(math.radians(60) / 0.19)
    assert "Savox" in spec.source and spec.supply_v == 6.0


def arm_data(**datasheet):
    import tomllib

    data = tomllib.loads(ARM.source.read_text(encoding="utf-8"))
    data["servo_datasheet"]["Savox SC0252MG"].update(datasheet)
    return data


@pytest.mark.parametrize(
    "field, value", [("stall_torque_kgf_cm", -1.0), ("no_load_s_per_60deg", float("nan")), ("band_deg", "3")]
)
def test_a_bad_datasheet_figure_is_an_arm_file_error_naming_it(field, value):
    with pytest.raises(ArmFileError, match=field):
        parse_arm(arm_data(**{field: value}))


def test_a_datasheet_without_a_source_is_refused():
    with pytest.raises(ArmFileError, match="source"):
        parse_arm(arm_data(source=""))


def test_an_arm_without_datasheets_loads_but_has_no_servo_model_and_no_loads():
    from arpa.path_load import has_stall_torques, stall_torques

    arm = dataclasses.replace(ARM, servo_datasheets={})
    with pytest.raises(ValueError, match="servo_datasheet.*base_yaw"):
        ServoModel(arm, ServoErrors.none(N))
    assert not has_stall_torques(arm)
    with pytest.raises(ValueError, match="servo_datasheet.*base_yaw.*loads are unknown"):
        stall_torques(arm)


def test_the_twin_keeps_the_law_as_its_belief_and_shows_the_modelled_shaft():
    from arpa.sim import Twin

    q = np.radians([-20, 30, 40, 30, 20])
    with Twin(servo_errors=7) as twin, Twin() as exact:
        for t in (twin, exact):
            t.move_to(q)
            t.wait_until_still()
            t.sleep(0.5)
        np.testing.assert_array_equal(twin.pulses, exact.pulses)  # the firmware's motion law, unchanged
        np.testing.assert_array_equal(twin.positions(), exact.positions())
        model = ServoModel(twin.model, ServoErrors.draw(7))
        expected = model.reset(twin.pulses)
        play = model.errors.backlash_rad / 2 + model.deadband_rad / 2  # at rest, up to the play and deadband
        assert np.all(np.abs(twin.joint_angles() - expected) <= play + 1e-6)
        assert np.max(np.abs(twin.joint_angles() - twin.positions())) > math.radians(2)
        np.testing.assert_allclose(
            twin.tip_position(), tip_position(twin.model, twin.joint_angles()), atol=1e-6
        )
        np.testing.assert_allclose(twin.shaft_trajectory.q[-1], twin.joint_angles(), atol=1e-9)
        np.testing.assert_array_equal(exact.shaft_trajectory.q, exact.trajectory.q)  # exact: shaft = law


def test_the_camera_sees_the_modelled_arm():
    from arpa.sim import Twin

    q = np.radians([0, 30, 40, 30, 20])
    with Twin(servo_errors=7) as twin, Twin() as exact:
        for t in (twin, exact):
            t.reset(q)
        assert np.mean(np.abs(twin.camera.render().astype(int) - exact.camera.render().astype(int))) > 0.5
        np.testing.assert_allclose(twin.joint_angles(), twin.shaft_trajectory.q[-1], atol=1e-9)


def test_the_servo_model_needs_the_kinematic_drive():
    from arpa.sim import Twin

    with pytest.raises(ValueError, match="kinematic"):
        Twin(drive="position", servo_errors=1)
