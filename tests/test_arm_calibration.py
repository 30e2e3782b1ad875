"""Calibrating the arm with its camera: the fit finds each servo unit's centre offsets and scales, the unit's
arm file keeps them, the calibrated arm touches where the nominal one misses, bad fits are refused."""

import io

import cv2
import numpy as np
import pytest

from arpa.arm_calibration import (
    ArmCalibrationError,
    calibrate_arm,
    calibrated_model,
    checked_fit,
    fit_joint_errors,
    identity_params,
    model_params,
    observability,
    predict_pixels,
)
from arpa.arm_calibration_file import parse_arm_calibration, write_unit_arm_file
from arpa.calibration import fit_homography
from arpa.camera import TwinCamera
from arpa.demo import REFERENCE_XY, calibrate_in_twin, random_reachable_targets
from arpa.fiducial import FIDUCIAL_RGB, detect_fiducial
from arpa.model import ArmFileError, load_arm
from arpa.pinhole import project
from arpa.sag import compensated
from arpa.sim import Twin
from arpa.sim_camera import CameraConfig, camera_pose, intrinsics
from arpa.touch_plan import plan_touch

UNITS = (3, 7)


def exact_table_calibration():
    """The default camera's table calibration from exact projections of table points, with K."""
    config = CameraConfig()
    K, T = intrinsics(config), camera_pose(config)
    xy = np.array([[0.0, -0.15], [0.3, -0.15], [0.0, 0.15], [0.3, 0.15], [0.15, 0.0]])
    return fit_homography(project(K, T, np.c_[xy, np.zeros(5)]), xy, K=K)


@pytest.fixture(scope="module", params=UNITS)
def unit(request):
    """(twin of the unit, its camera, table calibration, the fit, the progress text) per servo unit."""
    twin = Twin("arpa2018", servo_errors=request.param)
    camera = TwinCamera(twin)
    marker = twin.add_marker(REFERENCE_XY[0])
    table, report = calibrate_in_twin(twin, camera, marker)
    assert report.passed
    twin.remove_marker(marker)
    twin.add_fiducial()
    progress = io.StringIO()
    result = calibrate_arm(twin, camera, table, out=progress)
    yield twin, camera, table, result, progress.getvalue()
    twin.close()


def test_the_fit_finds_each_units_centre_offsets_and_scales(unit):
    twin, _, _, result, _ = unit
    truth = twin.servo_model.errors
    error_deg = np.degrees(np.abs(result.offset - truth.offset_rad))
    # a deadband under a load that always pulls one way looks like an offset of its half-band
    assert np.all(error_deg <= 0.5), error_deg
    assert np.all(np.abs(result.scale - (1 + truth.scale)) <= 0.01)
    assert result.rms_px <= 1.0 and result.seconds <= 60.0
    assert np.all(result.offset_sigma > 0) and np.all(result.offset_sigma < np.radians(0.5))
    # the base carries no load: it stops short by half its backlash and half its deadband, from either side
    base_play = truth.backlash_rad[0] / 2 + twin.servo_model.deadband_rad[0] / 2
    assert np.degrees(abs(result.play[0] - base_play)) < 0.1, (result.play, base_play)
    assert np.all(result.play >= 0) and np.all(result.play < np.radians(2.0))


def test_the_procedure_shows_its_progress_on_one_line(unit):
    *_, progress = unit
    assert progress.count("\n") == 1 and progress.endswith("24/24\n") and "arm poses" in progress


def test_the_calibrated_arm_touches_where_the_nominal_one_misses(unit):
    twin, _, _, result, _ = unit
    nominal = twin.model
    misses = {}
    for name, model in (("nominal", nominal), ("calibrated", calibrated_model(nominal, result))):
        twin.model, arm, errors = model, twin, []  # the host drives the same servos with another arm file
        for xy in random_reachable_targets(nominal, 6, seed=4):
            plan = plan_touch(arm.model, xy, arm.positions())
            plan = compensated(arm.model, plan, arm.positions())  # as the controller sends it
            for q in [plan.q_approach, *plan.descent]:
                arm.move_to(q)
                arm.wait_until_still()
            twin.sleep(0.3)
            errors.append(1000 * np.hypot(*(twin.tip_position()[:2] - xy)))
            arm.move_to(plan.q_approach)
            arm.wait_until_still()
        misses[name] = np.array(errors)
    twin.model = nominal
    assert np.median(misses["nominal"]) > 5.0
    # what is left (a deadband a load takes up, the fit's own error) the camera's look above the marker closes
    # (tests/test_touch_correction.py); bench_touch.py measures it over 20 units
    assert np.median(misses["calibrated"]) < 1.5 and misses["calibrated"].max() < 3.0, misses


def test_the_units_arm_file_keeps_the_fit_and_loads(unit, tmp_path):
    twin, _, _, result, _ = unit
    calibrated = calibrated_model(twin.model, result)
    path = write_unit_arm_file(twin.model, calibrated, result, "unit9", tmp_path / "mine.toml")
    back = load_arm(path)
    assert back.name == "arpa2018_unit9"
    for mine, theirs in zip(calibrated.servos, back.servos):
        assert theirs.center_us == pytest.approx(mine.center_us, abs=1e-3)
        assert theirs.us_per_rad == pytest.approx(mine.us_per_rad, abs=1e-3)
    section = back.arm_calibration
    assert section["rms_px"] == pytest.approx(result.rms_px, abs=1e-4)
    np.testing.assert_allclose(model_params(back)[10:], result.play, atol=1e-7)  # the planner's plays
    np.testing.assert_allclose(section["offset_sigma_deg"], np.degrees(result.offset_sigma), atol=1e-6)
    again = write_unit_arm_file(back, back, result, "again", tmp_path / "again.toml")  # a copy of a copy
    assert again.read_text().count("[arm_calibration]") == 1


def test_an_exact_measurement_gives_back_the_errors_and_full_rank():
    arm, table = load_arm(), exact_table_calibration()
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.6, 0.6, (20, 5)) * [1, 0.6, 1, 1, 1]
    truth = np.r_[np.radians([3, -5, 7, 2, -4]), [1.02, 0.97, 1.01, 1.03, 0.99]]
    result = fit_joint_errors(arm, table, q, predict_pixels(arm, table, truth, q))
    np.testing.assert_allclose(np.r_[result.offset, result.scale], truth, atol=1e-6)
    assert result.rms_px < 1e-6
    assert np.all(observability(arm, table, q) > 1.0)
    assert len(observability(arm, table, q, with_lengths=True)) == 14


def test_pixels_seen_from_both_sides_give_back_each_joints_play():
    arm, table = load_arm(), exact_table_calibration()
    q = np.random.default_rng(0).uniform(-0.6, 0.6, (20, 5)) * [1, 0.6, 1, 1, 1]
    truth = np.r_[
        np.radians([3, -5, 7, 2, -4]), [1.02, 0.97, 1.01, 1.03, 0.99], np.radians([0.8, 0.3, 0, 0.6, 1])
    ]
    sides = np.stack([predict_pixels(arm, table, truth, q, came) for came in (-1.0, 1.0)], axis=1)
    result = fit_joint_errors(arm, table, q, sides)
    np.testing.assert_allclose(np.r_[result.offset, result.scale, result.play], truth, atol=1e-6)
    np.testing.assert_allclose(result.pixels, sides.mean(axis=1))  # what the lesson refits without plays
    plain = fit_joint_errors(arm, table, q, sides.mean(axis=1))
    assert plain.play is None and np.abs(plain.offset - truth[:5]).max() < np.radians(1.0)


def test_a_fit_that_does_not_explain_the_pixels_is_refused():
    arm, table = load_arm(), exact_table_calibration()
    q = np.random.default_rng(1).uniform(-0.5, 0.5, (12, 5)) * [1, 0.6, 1, 1, 1]
    pixels = predict_pixels(arm, table, identity_params(5), q)
    noisy = pixels + np.random.default_rng(2).normal(0.0, 5.0, pixels.shape)
    with pytest.raises(ArmCalibrationError, match="Redo the table calibration"):
        checked_fit(arm, table, q, noisy, [], 1.0, 10.0)
    with pytest.raises(ArmCalibrationError, match="seen whole in only 5 poses"):
        checked_fit(arm, table, q[:5], pixels[:5], [], 1.0, 10.0)
    assert checked_fit(arm, table, q, pixels, [], 1.0, 10.0).rms_px < 1e-6


@pytest.mark.parametrize(
    "change, field",
    [
        ({"rms_px": -1.0}, "'rms_px'"),
        ({"offset_deg": [0.0] * 4}, "'offset_deg' must list 5"),
        ({"scale": [1.0, 1.0, 1.0, 1.0, 9.0]}, "'scale'"),
        ({"date": 5}, "'date'"),
    ],
)
def test_a_bad_calibration_section_is_refused_by_name(change, field):
    section = {
        "date": "2026-12-14T20:00:00Z",
        "rms_px": 0.2,
        "poses": 24,
        "arm_clock_s": 30.0,
        "offset_deg": [0.0] * 5,
        "offset_sigma_deg": [0.1] * 5,
        "scale": [1.0] * 5,
        "scale_sigma": [0.001] * 5,
    }
    assert parse_arm_calibration({"arm_calibration": section}, 5, "f")["poses"] == 24
    with pytest.raises(ArmFileError, match=field):
        parse_arm_calibration({"arm_calibration": {**section, **change}}, 5, "f")


def test_the_fiducial_counts_only_when_seen_whole():
    image = np.full((120, 160, 3), 200, np.uint8)
    bgr = tuple(int(255 * c) for c in FIDUCIAL_RGB[::-1])
    cv2.circle(image, (80, 60), 9, bgr, -1)
    seen = detect_fiducial(image, 9.0)
    assert seen is not None and np.hypot(seen.center[0] - 80, seen.center[1] - 60) < 0.1
    image[:, 80:] = 40  # the arm covers half the ball
    assert detect_fiducial(image, 9.0) is None
    with pytest.raises(ValueError, match="expected_radius"):
        detect_fiducial(image, float("nan"))
