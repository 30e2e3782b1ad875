"""The arm parameter files load, and a bad one is refused with a message that names the problem."""

import math

import numpy as np
import pytest

from arpa.model import ArmFileError, available_arms, load_arm


def test_both_2018_parameter_sets_ship():
    assert {"arpa2018", "report2018"} <= set(available_arms())


def test_arpa2018_geometry_and_limits():
    arm = load_arm("arpa2018")
    assert arm.joint_limits.shape == (5, 2)
    np.testing.assert_allclose(np.degrees(arm.joint_limits), [[-90, 90], [-45, 45], [-90, 90], [-90, 90], [-90, 90]])
    assert arm.joint_limits[1, 1] == pytest.approx(math.pi / 4, abs=1e-15)  # exact pi, not 3.14159
    np.testing.assert_allclose(arm.a[2:], [0.069, 0.109, 0.0615, 0.029])
    assert arm.d[0] == pytest.approx(0.086)
    assert arm.reach == pytest.approx(0.2685)
    np.testing.assert_array_equal(arm.home, np.zeros(5))
    assert [s.pin for s in arm.servos] == [2, 3, 4, 5, 6]


def test_default_arm_is_arpa2018_unless_environment_says_otherwise(monkeypatch):
    monkeypatch.delenv("ARPA_ARM", raising=False)
    assert load_arm().name == "arpa2018"
    monkeypatch.setenv("ARPA_ARM", "report2018")
    assert load_arm().name == "report2018"


def test_servo_mapping_matches_2018_at_centre_and_ends():
    arm = load_arm("arpa2018")
    base = arm.servos[0]
    assert base.to_us(0.0) == pytest.approx(1472, abs=0.5)  # Servo.write(90)
    assert base.to_us(-math.pi / 2) == pytest.approx(544, abs=0.5)  # write(0)
    assert base.to_us(math.pi / 2) == pytest.approx(2400, abs=0.5)  # write(180)
    assert base.to_rad(base.to_us(0.3)) == pytest.approx(0.3)
    np.testing.assert_allclose(arm.pulse_limits_us()[1], [1008, 1936], atol=0.5)  # shoulder +-45 deg


def test_student_arm_file_by_path(tmp_path):
    text = load_arm("arpa2018").source.read_text().replace('name = "arpa2018"', 'name = "mine"')
    path = tmp_path / "mine.toml"
    path.write_text(text.replace("a = 0.109", "a = 0.120"))
    arm = load_arm(path)
    assert arm.name == "mine" and arm.a[3] == pytest.approx(0.120)


def test_unknown_arm_name_lists_the_known_ones():
    with pytest.raises(ArmFileError, match="unknown arm 'nosucharm'.*arpa2018"):
        load_arm("nosucharm")


def _broken(tmp_path, old, new):
    text = load_arm("arpa2018").source.read_text()
    assert old in text
    path = tmp_path / "broken.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("d = 0.086", "d = 'tall'", "'d' must be a finite number"),
        ("d = 0.086", "", "missing 'd'"),
        ("limits_deg = [-45, 45]", "limits_deg = [45, -45]", "lower limit 45.0 must be below"),
        ("limits_deg = [-45, 45]", "limits_deg = [-45]", "'limits_deg' must be"),
        ("direction = 1", "direction = 3", "'direction' must be 1 or -1"),
        ("home_deg = [0, 0, 0, 0, 0]", "home_deg = [0, 80, 0, 0, 0]", "home pose lies outside"),
        ("\n[tool]\n", "\n[toolx]\n", "missing the \\[tool\\] table"),
        ("name = \"arpa2018\"", "name = ", "not valid TOML"),
    ],
)
def test_malformed_parameter_file_is_refused_with_the_reason(tmp_path, old, new, message):
    with pytest.raises(ArmFileError, match=message):
        load_arm(_broken(tmp_path, old, new))


def test_wrong_number_of_joints_is_refused(tmp_path):
    text = load_arm("arpa2018").source.read_text()
    first = text.index("[[joints]]")
    second = text.index("[[joints]]", first + 1)
    path = tmp_path / "four.toml"
    path.write_text(text[:first] + text[second:])
    with pytest.raises(ArmFileError, match="exactly 5 \\[\\[joints\\]\\] tables, got 4"):
        load_arm(path)
