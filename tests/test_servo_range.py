"""Per-servo pulse ranges: measured by stepping the pulse (lesson 01), written to an arm file copy, checked
when the file loads (within 500..2500 us, centre and joint limits inside), and enforced by the firmware."""

import dataclasses
import math

import numpy as np
import pytest

import arpa.firmware as fw
from arpa.hardware import SerialArm
from arpa.model import ArmFileError, load_arm
from arpa.servo_range import find_end_stop, write_servo_range

ARM = load_arm("arpa2018")


def test_the_shipped_arms_give_a_range_the_joint_limits_lie_in():
    for name in ("arpa2018", "report2018"):
        arm = load_arm(name)
        assert arm.servo_range_us.tolist() == [[544, 2400]] * 5
        limits = arm.pulse_limits_us()
        assert np.all(limits[:, 0] >= arm.servo_range_us[:, 0] - 0.5)
        assert np.all(limits[:, 1] <= arm.servo_range_us[:, 1] + 0.5)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("min_us = [544,", "min_us = [400,", r"'min_us' must be whole microseconds within 500..2500"),
        ("max_us = [2400,", "max_us = [2600,", r"'max_us' must be whole microseconds within 500..2500"),
        ("min_us = [544,", "min_us = [544.5,", r"'min_us' must be whole microseconds"),
        ("min_us = [544, 544,", "min_us = [544,", r"'min_us' must list 5 pulse widths"),
        ("min_us = [544,", "min_us = [1500,", r"base_yaw's centre 1472 us lies outside its range"),
        ("min_us = [544,", "min_us = [700,", r"base_yaw's limits_deg \[-90, 90\] go past its servo's range"),
        ("max_us = [2400, 2400, 2400, 2400, 2400]", "max_us = [2400, 2400, 2400, 2400, 2000]", "pointer's"),
        ("min_us = [544, 544, 544, 544, 544]", 'min_us = "wide"', r"'min_us' must list 5 pulse widths"),
    ],
)
def test_a_bad_servo_range_is_refused_naming_the_field(edited_arm_file, old, new, message):
    with pytest.raises(ArmFileError, match=message):
        load_arm(edited_arm_file(old, new))


def test_without_a_range_the_joint_limits_must_stay_within_500_to_2500_us(tmp_path):
    text = ARM.source.read_text()
    start, end = text.index("[servo_range]"), text.index("max_us = [2400, 2400, 2400, 2400, 2400]\n")
    path = tmp_path / "no_range.toml"
    path.write_text(text[:start] + text[end + 40 :])
    assert load_arm(path).servo_range_us.tolist() == [[500, 2500]] * 5
    path.write_text(path.read_text().replace("limits_deg = [-90, 90]", "limits_deg = [-180, 180]", 1))
    with pytest.raises(ArmFileError, match=r"base_yaw's limits_deg \[-180, 180\] go past .*500..2500"):
        load_arm(path)


def _unit(seed):
    """A servo unit with end stops drawn inside 500..2500 us, read by a +-0.5 deg protractor."""
    rng = np.random.default_rng(seed)
    stops = (int(rng.uniform(560, 820)), int(rng.uniform(2150, 2460)))
    servo = ARM.servos[0]

    def read_angle(pulse):
        return float(servo.to_rad(np.clip(pulse, *stops)) + rng.normal(0, math.radians(0.5)))

    return stops, read_angle


def test_the_end_stop_search_stops_short_of_the_units_stops():
    """400 units, both ends: the search reaches the limit only when the stop lies beyond it (or less than
    a step inside); otherwise it ends at most 120 us short of the stop, and with a +-0.5 deg protractor
    fewer than 1 % of searches end past the stop, never by more than the 30 us margin."""
    short = []
    for seed in range(400):
        stops, read_angle = _unit(seed)
        for stop, limit, inward in ((stops[0], 544, 1), (stops[1], 2400, -1)):
            start = round(1472 + 0.6 * (limit - 1472))
            found = find_end_stop(read_angle, start, limit, ARM.servos[0].us_per_rad)
            if found == limit:
                assert (limit - stop) * inward >= -40, (seed, stop, found)
            else:
                short.append((found - stop) * inward)
    short = np.array(short)
    assert len(short) > 400 and short.max() <= 120
    assert np.mean(short < 0) < 0.01 and short.min() >= -30


def test_a_joint_that_never_moves_is_found_stopped_at_once():
    found = find_end_stop(lambda p: 0.0, 1472, 2400, 590.0)
    assert found < 1472


def test_a_single_step_search_that_stalls_ends_short_of_its_start_not_at_its_limit():
    found = find_end_stop(lambda p: 0.0, 1472, 1500, 590.0)  # one 28 us step, the joint did not follow
    assert found == 1472 - (40 // 2 + 30)


def test_the_copy_clips_the_joint_limits_to_the_measured_range_and_loads(tmp_path):
    ranges = ARM.servo_range_us.copy()
    ranges[0], ranges[2] = (700, 2200), (600, 2350)
    copy = write_servo_range(ARM, ranges, tmp_path / "my_arm.toml")
    assert copy.servo_range_us.tolist() == ranges.tolist()
    pulses = copy.pulse_limits_us()
    assert 700 <= pulses[0, 0] < 701 and 2199 < pulses[0, 1] <= 2200
    assert 600 <= pulses[2, 0] < 601 and 2349 < pulses[2, 1] <= 2350
    np.testing.assert_allclose(copy.joint_limits[[1, 3, 4]], ARM.joint_limits[[1, 3, 4]])  # inside already
    again = write_servo_range(copy, ranges, tmp_path / "again.toml")
    assert (tmp_path / "again.toml").read_text() == (tmp_path / "my_arm.toml").read_text()
    np.testing.assert_allclose(again.joint_limits, copy.joint_limits)


def test_a_range_that_leaves_the_home_pose_out_is_refused(tmp_path):
    ranges = ARM.servo_range_us.copy()
    ranges[0] = (1500, 2400)  # the base's centre (home) is outside
    with pytest.raises(ArmFileError, match="centre 1472 us lies outside"):
        write_servo_range(ARM, ranges, tmp_path / "my_arm.toml")


@pytest.mark.firmware
@pytest.mark.skipif(bool(fw.missing_tools()), reason=f"firmware tools missing: {fw.missing_tools()}")
def test_the_firmware_refuses_pulses_beyond_a_measured_range(tmp_path):
    from mega_link import Link, settle

    ranges = ARM.servo_range_us.copy()
    ranges[0] = (700, 2200)
    arm = write_servo_range(ARM, ranges, tmp_path / "narrow_base.toml")
    config = fw.firmware_config(arm)
    assert 700 <= config["ARPA_HARD_MIN_US"][0] and config["ARPA_HARD_MAX_US"][0] <= 2200
    assert "#define ARPA_HARD_MIN_US 701, 1008" in fw.config_header(arm)
    with fw.simulated(arm) as sim:
        link = Link(sim.port)
        for line, reply in [
            ("MOVE 2300 1472 1472 1472 1472", "ERR 3"),
            ("MOVE 650 1472 1472 1472 1472", "ERR 3"),
            ("MOVEDEG 1800 900 900 900 900", "ERR 3"),
            ("LIMIT 1 544 2400", "ERR 6"),
            ("LIMIT 1 700 2250", "ERR 6"),
            ("MOVE 2199 1472 1472 1472 1472", "OK MOVE"),
        ]:
            assert link.cmd(line).startswith(reply), line
        settle(sim, link)
        assert link.cmd("MOVE 701 1472 1472 1472 1472").startswith("OK MOVE")
        settle(sim, link)
        link.close()
        base = np.array([w for _, w in sim.pulse_widths(sim.pins[0])])
        assert base.max() == pytest.approx(2199, abs=2) and base.min() == pytest.approx(701, abs=2)
        with SerialArm(sim.port, arm) as client:  # the host refuses first, naming the joint
            with pytest.raises(ValueError, match="base_yaw"):
                client.move_to(np.radians([80, 0, 0, 0, 0]))


def test_bad_search_and_copy_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="step_us > 0"):
        find_end_stop(lambda p: 0.0, 1472, 1472, 590.0)
    with pytest.raises(ValueError, match="step_us > 0"):
        find_end_stop(lambda p: 0.0, 1472, 2400, 590.0, step_us=0)
    with pytest.raises(ValueError, match=r"ranges_us must be \(5, 2\)"):
        write_servo_range(ARM, [[544, 2400]] * 4, tmp_path / "x.toml")
    with pytest.raises(ValueError, match="not read from a file"):
        write_servo_range(dataclasses.replace(ARM, source=None), ARM.servo_range_us, tmp_path / "x.toml")
    assert not (tmp_path / "x.toml").exists()
