"""The demo with a servo unit: the records say where the modelled shafts were; --servo-errors and --ideal."""

import json

import numpy as np
import pytest

import arpa.demo
from arpa.arm_interface import command_pulses
from arpa.cli import main
from arpa.controller import ControllerConfig
from arpa.demo import run_demo
from arpa.kinematics import tip_position
from arpa.model import load_arm
from arpa.sag import commands_for
from arpa.servo_model import DEFAULT_UNIT, ServoErrors, ServoModel

TARGETS = [(0.12, 0.04), (0.10, -0.06)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    quiet = dict(targets=TARGETS, out_dir=out, log=lambda *a: None, arm_calibration=False)
    quiet["config"] = ControllerConfig(
        correction_steps=0
    )  # the unit as it comes: no calibration, no correction
    return run_demo(json_path=str(out / "run.json"), **quiet), run_demo(servo_errors=None, **quiet)


def test_the_records_give_the_modelled_shafts_and_the_modelled_tips_distance(runs):
    unit, _ = runs
    arm = load_arm()
    for record, target in zip(unit.records, TARGETS):
        assert record["ok"], record["reason"]
        q = np.array(record["q_touch"])
        tip = tip_position(arm, q)
        np.testing.assert_allclose(record["tip_xyz"], tip, atol=1e-9)
        assert record["error_mm"] == pytest.approx(np.hypot(*(tip[:2] - target)) * 1000, abs=1e-6)


def test_the_default_unit_misses_by_what_its_errors_make_and_the_exact_twin_does_not(runs):
    unit, exact = runs
    arm = load_arm()
    for with_errors, ideal in zip(unit.records, exact.records):
        assert ideal["error_mm"] < 1.0 and with_errors["error_mm"] > 10.0
        # the same plan (the planner saw the same marker), its commands raised by the modelled sag
        # (arpa.sag): the unit's shafts are their setpoints, sagged
        command = commands_for(arm, np.array(ideal["q_touch"]))
        at_rest = ServoModel(arm, ServoErrors.draw(DEFAULT_UNIT)).reset(command_pulses(arm, command))
        e = ServoErrors.draw(DEFAULT_UNIT)
        play = (e.backlash_rad + e.deadband_us / np.array([s.us_per_rad for s in arm.servos])) / 2
        assert np.all(np.abs(np.array(with_errors["q_touch"]) - at_rest) <= play + 2e-3)


@pytest.fixture
def captured(monkeypatch):
    calls = []

    def fake_run_demo(**kwargs):
        calls.append(kwargs)
        return arpa.demo.DemoOutputs([], None, None, None, 0)

    monkeypatch.setattr(arpa.demo, "run_demo", fake_run_demo)
    return calls


@pytest.mark.parametrize(
    "argv, expected", [([], DEFAULT_UNIT), (["--servo-errors", "42"], 42), (["--ideal"], None)]
)
def test_the_command_line_picks_the_unit(captured, argv, expected):
    assert main(["demo", *argv]) == 0
    assert captured[0]["servo_errors"] == expected
    assert captured[0]["arm_calibration"] is True


def test_the_command_line_can_skip_the_arm_calibration(captured):
    assert main(["demo", "--no-arm-calibration"]) == 0
    assert captured[0]["arm_calibration"] is False


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--servo-errors", "-1"], "--servo-errors must be a whole number in 0..4294967295, got -1"),
        (["--servo-errors", "3", "--ideal"], "not allowed with argument"),
        (["--servo-errors", "x"], "invalid int value"),
    ],
)
def test_bad_unit_options_are_bad_usage(captured, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(["demo", *argv])
    assert exc.value.code == 2 and message in capsys.readouterr().err and captured == []


def test_the_json_records_have_q_touch_in_radians(runs):
    lines = runs[0].json_path.read_text().splitlines()
    for line, record in zip(lines, runs[0].records):
        assert json.loads(line)["q_touch"] == record["q_touch"]
        assert len(record["q_touch"]) == 5 and max(abs(v) for v in record["q_touch"]) < np.pi
