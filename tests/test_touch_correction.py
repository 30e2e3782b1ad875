"""Closing the loop at the touch: on the exact twin the correction has nothing to do; on a servo unit with
errors it brings the tip nearer the marker; each step asks for the move the camera saw missing."""

import numpy as np
import pytest

from arpa.camera import TwinCamera
from arpa.controller import Controller, ControllerConfig, State
from arpa.demo import REFERENCE_XY, calibrate_in_twin
from arpa.fiducial import FIDUCIAL_OFFSET, fiducial_position
from arpa.model import load_arm
from arpa.servo_model import DEFAULT_UNIT
from arpa.sim import Twin
from arpa.touch_correction import MAX_STEP, correct, servo_step, shifted
from arpa.touch_plan import plan_touch

TARGETS = [(0.12, 0.05), (0.16, -0.06), (0.10, -0.10), (0.14, 0.10)]


def touches(servo_errors, config):
    """(records, true tip errors mm) of one cycle per target on a twin with the fiducial."""
    with Twin("arpa2018", servo_errors=servo_errors) as twin:
        camera = TwinCamera(twin)
        marker = twin.add_marker(REFERENCE_XY[0])
        calibration, _ = calibrate_in_twin(twin, camera, marker)
        twin.remove_marker(marker)
        twin.add_fiducial()
        tips = []
        seen_at_dwell = lambda state: state is State.DWELL and tips.append(twin.tip_position())  # noqa: E731
        controller = Controller(twin, camera, calibration, config, on_transition=seen_at_dwell)
        records, errors = [], []
        for xy in TARGETS:
            marker = twin.add_marker(xy)
            controller.ready()
            records.append(controller.run_cycle())
            errors.append(1000 * np.hypot(*(tips[-1][:2] - xy)))
            twin.remove_marker(marker)
    return records, np.array(errors)


def test_the_exact_twin_needs_no_correction():
    records, errors = touches(None, ControllerConfig())  # the exact twin: expect_sag decided False
    assert all(r.ok for r in records)
    assert all(r.correction_steps in (0, 1) for r in records), [r.correction_steps for r in records]
    assert errors.max() < 0.5


def test_on_a_unit_with_errors_the_correction_brings_the_tip_nearer():
    _, without = touches(4, ControllerConfig(correction_steps=0))
    records, corrected = touches(4, ControllerConfig(correction_steps=4))
    assert all(r.ok and r.correction_steps >= 1 for r in records)
    assert without.min() > 5.0  # an uncalibrated unit misses by millimetres
    # steps of at most 1.5 deg, 6 deg in all: the correction is for what calibration leaves, but it helps here
    assert np.all(corrected < without) and np.median(corrected) < np.median(without) / 2, (without, corrected)


def test_a_step_moves_the_fiducial_by_the_error_at_constant_height():
    arm = load_arm()
    q = plan_touch(arm, (0.13, 0.04), arm.home).q_approach
    error = np.array([0.0008, -0.0005])
    moved = fiducial_position(arm, q + servo_step(arm, q, error)) - fiducial_position(arm, q)
    np.testing.assert_allclose(moved, [*error, 0.0], atol=5e-5)
    big = servo_step(arm, q, [0.05, 0.0])
    assert np.abs(big).max() == pytest.approx(MAX_STEP)
    assert len(FIDUCIAL_OFFSET) == 3


def test_an_unsafe_correction_is_not_applied():
    arm = load_arm()
    plan = plan_touch(arm, (0.13, 0.04), arm.home)
    assert shifted(arm, plan, np.zeros(5), 0.02) is not None
    assert shifted(arm, plan, np.radians([0, 0, 0, 0, 120]), 0.02) is None  # beyond the pointer's limit


def test_the_demo_calibrates_the_arm_first_and_its_records_say_how_it_corrected(tmp_path):
    from arpa.demo import run_demo
    from arpa.paths import data_dir

    out = run_demo(targets=TARGETS[:2], out_dir=tmp_path, log=lambda *a: None)
    assert out.exit_code == 0
    for record in out.records:
        assert record["ok"] and record["correction_steps"] >= 0
        assert record["error_mm"] < 1.5  # the modelled tip to the marker's true centre
    unit_file = load_arm(data_dir() / "arms" / f"arpa2018_unit{DEFAULT_UNIT}.toml")
    assert unit_file.arm_calibration["poses"] >= 8 and unit_file.arm_calibration["rms_px"] <= 1.0


class CountingArm:
    """The twin's arm, counting the moves asked of it."""

    def __init__(self, twin):
        self.twin, self.model, self.moves = twin, twin.model, 0

    def move_to(self, q):
        self.moves += 1
        return self.twin.move_to(q)

    def wait_until_still(self, timeout):
        self.twin.wait_until_still(timeout)


def test_the_last_step_is_left_to_the_next_move_and_the_first_looks_cost_one_move_each():
    with Twin("arpa2018", servo_errors=4) as twin:
        camera = TwinCamera(twin)
        marker = twin.add_marker(REFERENCE_XY[0])
        calibration, _ = calibrate_in_twin(twin, camera, marker)
        twin.remove_marker(marker)
        twin.add_fiducial()
        q = plan_touch(twin.model, (0.13, 0.04), twin.model.home).q_approach
        twin.move_to(q)
        twin.wait_until_still()
        arm = CountingArm(twin)
        one = correct(arm, camera, calibration, q, steps=1)
        assert one.steps == 1 and arm.moves == 0 and np.abs(one.dq).max() > 0  # an uncalibrated unit is off
        np.testing.assert_allclose(twin.positions(), q, atol=1e-3)  # the arm has not moved
        three = correct(arm, camera, calibration, q, steps=3)
        assert three.steps == 3 and arm.moves == 2
