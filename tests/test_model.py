"""The arm parameter files load, and a bad one is refused with a message that names the problem."""

import math
from pathlib import Path

import numpy as np
import pytest

from arpa.model import ArmFileError, available_arms, check_arm_name, load_arm


def test_both_2018_parameter_sets_ship():
    assert {"arpa2018", "report2018"} <= set(available_arms())


def test_arpa2018_geometry_and_limits():
    arm = load_arm("arpa2018")
    assert arm.joint_limits.shape == (5, 2)
    np.testing.assert_allclose(
        np.degrees(arm.joint_limits), [[-90, 90], [-45, 45], [-90, 90], [-90, 90], [-90, 90]]
    )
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


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("d = 0.086", "d = 'tall'", "'d' must be a finite number in -2.0..2.0, got 'tall'"),
        ("d = 0.086", "d = 1e308", "'d' must be a finite number in -2.0..2.0, got 1e\\+308"),
        ("direction = 1", "direction = -1.5", "'direction' must be a whole number in -1..1, got -1.5"),
        ("direction = 1", "direction = 0", "'direction' must be 1 or -1, got 0"),
        ("d = 0.086", "", "missing 'd'"),
        ("limits_deg = [-45, 45]", "limits_deg = [45, -45]", "lower limit 45.0 must be below"),
        ("limits_deg = [-45, 45]", "limits_deg = [-45]", "'limits_deg' must be"),
        ("direction = 1", "direction = 3", "'direction' must be a whole number in -1..1, got 3"),
        ("home_deg = [0, 0, 0, 0, 0]", "home_deg = [0, 80, 0, 0, 0]", "home pose lies outside"),
        ("\n[tool]\n", "\n[toolx]\n", "missing the \\[tool\\] table"),
        ('name = "arpa2018"', "name = ", "not valid TOML"),
    ],
)
def test_malformed_parameter_file_is_refused_with_the_reason(edited_arm_file, old, new, message):
    with pytest.raises(ArmFileError, match=message):
        load_arm(edited_arm_file(old, new))


def test_wrong_number_of_joints_is_refused(tmp_path):
    text = load_arm("arpa2018").source.read_text()
    first = text.index("[[joints]]")
    second = text.index("[[joints]]", first + 1)
    path = tmp_path / "four.toml"
    path.write_text(text[:first] + text[second:])
    with pytest.raises(ArmFileError, match="exactly 5 \\[\\[joints\\]\\] tables, got 4"):
        load_arm(path)


def test_shipped_arms_are_read_from_inside_the_package():
    import arpa

    for name in available_arms():
        source = load_arm(name).source
        assert Path(str(source)).resolve().is_relative_to(Path(arpa.__file__).resolve().parent / "arms")


@pytest.mark.parametrize("bad", ["../arpa2018", "/etc/passwd", "arpa 2018", "x" * 41, "a.b", ""])
def test_a_string_that_is_neither_an_arm_name_nor_a_toml_path_builds_no_path(bad):
    with pytest.raises(ArmFileError, match="neither an arm name .* nor a path to a .toml file"):
        load_arm(bad)


def test_arm_names_are_letters_digits_underscore_and_dash():
    assert check_arm_name("my-arm_2") == "my-arm_2" and check_arm_name("x" * 40) == "x" * 40
    for bad in ("x" * 41, "", "my arm", "../x", "ä", None, 7):
        with pytest.raises(ArmFileError, match="is not an arm name"):
            check_arm_name(bad)


def test_arpa_arm_takes_a_name_or_a_path(tmp_path, monkeypatch):
    path = tmp_path / "mine.toml"
    path.write_text(load_arm("arpa2018").source.read_text().replace('name = "arpa2018"', 'name = "mine"'))
    monkeypatch.setenv("ARPA_ARM", str(path))
    assert load_arm().name == "mine" and load_arm().source == path
    monkeypatch.setenv("ARPA_ARM", "../mine")
    with pytest.raises(ArmFileError, match="neither an arm name"):
        load_arm()


@pytest.mark.parametrize(
    "line, message",
    [
        ('name = "../../x"', "'../../x' is not an arm name"),
        ('name = "my arm"', "'my arm' is not an arm name"),
        ("name = 5", "5 is not an arm name"),
    ],
)
def test_the_name_inside_a_file_is_checked_too(edited_arm_file, line, message):
    path = edited_arm_file('name = "arpa2018"', line)
    with pytest.raises(ArmFileError, match=f'{path}: {message}.*name = "my_arm"'):
        load_arm(path)


def test_without_a_name_line_the_file_name_is_the_name_and_is_checked(tmp_path):
    text = load_arm("arpa2018").source.read_text().replace('name = "arpa2018"', "")
    (tmp_path / "bench-arm.toml").write_text(text)
    assert load_arm(tmp_path / "bench-arm.toml").name == "bench-arm"
    (tmp_path / "bench arm.toml").write_text(text)
    with pytest.raises(ArmFileError, match="'bench arm' is not an arm name"):
        load_arm(tmp_path / "bench arm.toml")


def test_unreadable_arm_files_are_refused_with_the_reason(tmp_path):
    with pytest.raises(ArmFileError, match="cannot read the arm file .*missing.toml"):
        load_arm(tmp_path / "missing.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(ArmFileError, match="cannot read the arm file"):
        load_arm(tmp_path / "folder.toml")
    (tmp_path / "latin1.toml").write_bytes('description = "bra\xe7o"\n'.encode("latin-1"))
    with pytest.raises(ArmFileError, match="not a UTF-8 text file"):
        load_arm(str(tmp_path / "latin1.toml"))
