"""Each servo's usable pulse range: where its horn follows the pulse, short of its end stops.

A hobby servo turns only so far: past its end stop (or where the horn meets the arm's frame) it stops
following the pulse and strains against the stop at up to its stall current. The arm file's
``[servo_range]`` section gives, per joint (base first), the range of pulses (us) the servo follows,
``min_us`` and ``max_us``, inside 500..2500 us (the widest a hobby servo takes). Lesson 01 measures it
with ``find_end_stop`` and writes it with ``write_servo_range``. Without the section the range is
500..2500 us.

The joint limits must lie inside the range (``parse_servo_range`` refuses a file where they do not), and
the firmware's hard limits are the joint limits' pulses (``arpa.firmware.firmware_config``), so no pulse
the firmware sends reaches an end stop. ``write_servo_range`` clips the joint limits to a measured range
(``clipped_limits_deg``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from arpa.bounds import in_range
from arpa.model import ArmFileError, ArmModel, Servo, load_arm

PULSE_MIN_US, PULSE_MAX_US = 500, 2500  # the widest pulse range a hobby servo takes
# The section as write_servo_range writes it: its comment lines, the header, min_us, max_us.
SECTION = r"(?m)^(?:# servo_range:.*\n(?:#.*\n)*)?\[servo_range\]\nmin_us = \[[^\]]*\]\nmax_us = \[[^\]]*\]\n"


def joint_range(servo: Servo, range_us) -> tuple[float, float]:
    """The joint angles (rad, lower first) at the two ends of a pulse range (us) of this servo."""
    ends = sorted(float(v) for v in servo.to_rad(np.asarray(range_us, dtype=float)))
    return ends[0], ends[1]


def _pulses(table: dict, key: str, n: int, where: str) -> list[float]:
    values = table.get(key)
    if not (isinstance(values, list) and len(values) == n):
        raise ArmFileError(f"{where}: '{key}' must list {n} pulse widths (us), base first, got {values!r}")
    for v in values:
        if not in_range(v, PULSE_MIN_US, PULSE_MAX_US, whole=True):
            raise ArmFileError(
                f"{where}: '{key}' must be whole microseconds within {PULSE_MIN_US}..{PULSE_MAX_US}, "
                f"got {v!r}"
            )
    return [float(v) for v in values]


def parse_servo_range(section, servos, joint_limits, names, where: str) -> np.ndarray:
    """The ``[servo_range]`` section as an (n, 2) array of [min_us, max_us], checked: whole us within
    500..2500, each servo's centre inside (so min below max), each joint's limits (rad) inside; else
    ArmFileError naming the field."""
    n = len(servos)
    where = f"{where}: [servo_range]" if section is not None else f"{where} (no [servo_range]: 500..2500 us)"
    if section is None:
        ranges = np.tile([float(PULSE_MIN_US), float(PULSE_MAX_US)], (n, 1))
    elif isinstance(section, dict):
        ranges = np.column_stack([_pulses(section, "min_us", n, where), _pulses(section, "max_us", n, where)])
    else:
        raise ArmFileError(f"{where} must be a table with min_us and max_us")
    for name, servo, (lo_us, hi_us), limits in zip(names, servos, ranges, joint_limits):
        if not lo_us < servo.center_us < hi_us:
            raise ArmFileError(
                f"{where}: {name}'s centre {servo.center_us:g} us lies outside its range "
                f"min_us {lo_us:g} .. max_us {hi_us:g} (measure the range again, lesson 01)"
            )
        lo, hi = joint_range(servo, (lo_us, hi_us))
        pulses = np.sort(servo.to_us(limits))  # within half a microsecond: the firmware's are whole us
        if pulses[0] < lo_us - 0.5 or pulses[1] > hi_us + 0.5:
            raise ArmFileError(
                f"{where}: {name}'s limits_deg [{math.degrees(limits[0]):g}, {math.degrees(limits[1]):g}] "
                f"go past its servo's range {lo_us:g}..{hi_us:g} us = [{math.degrees(lo):.2f}, "
                f"{math.degrees(hi):.2f}] deg: narrow limits_deg to lie inside it"
            )
    return ranges


def find_end_stop(
    read_angle, start_us: int, limit_us: int, us_per_rad: float, step_us: int = 40, margin_us: int = 30
) -> int:
    """Step the pulse from ``start_us`` toward ``limit_us`` and find where the joint stops following.

    read_angle(pulse_us) sends the pulse, waits for the joint and returns the angle measured (rad: a
    protractor or an inclinometer on the horn). A step that turns the joint less than half of what the
    calibration (``us_per_rad``) predicts, confirmed by a second such step (or the last step), means the
    end stop lies within half a step of the last pulse that moved it. Returns the usable end (us): that
    pulse less half a step and ``margin_us`` toward ``start_us``, or ``limit_us`` when the joint followed
    all the way (then a stop less than one step inside ``limit_us`` may have gone unnoticed). With readings
    good to +-0.5 deg (one sigma), fewer than 1 % of searches end past the stop, by at most the margin
    (tests/test_servo_range.py).
    """
    if step_us <= 0 or start_us == limit_us:
        raise ValueError(f"need step_us > 0 and start_us != limit_us, got {step_us}, {start_us}, {limit_us}")
    sign = 1 if limit_us > start_us else -1
    steps = max(1, math.ceil(abs(limit_us - start_us) / step_us))  # equal steps of at most step_us
    pulses = [round(start_us + (limit_us - start_us) * k / steps) for k in range(steps + 1)]
    angles, stalled = [read_angle(pulses[0])], [False]
    for k in range(1, len(pulses)):
        angles.append(read_angle(pulses[k]))
        stalled.append(abs(angles[k] - angles[k - 1]) * us_per_rad < 0.5 * abs(pulses[k] - pulses[k - 1]))
        if stalled[k] and stalled[k - 1]:  # confirmed: the stop lies within half a step of pulses[k - 2]
            return pulses[k - 2] - sign * (step_us // 2 + margin_us)
        if stalled[k] and k == len(pulses) - 1:  # the last step, unconfirmed: a step more to spare
            return pulses[max(k - 2, 0)] - sign * (step_us // 2 + margin_us)
    return limit_us


def write_servo_range(arm: ArmModel, ranges_us, path) -> ArmModel:
    """Write a copy of the arm's file to ``path`` with its ``[servo_range]`` set to ``ranges_us`` (n, 2)
    (whole us) and each joint's limits_deg clipped to its range (rounded inward to 0.01 deg); returns the
    copy loaded (and so checked). The arm must have been read from a file (``arm.source``)."""
    if arm.source is None:
        raise ValueError(f"arm {arm.name!r} was not read from a file: load it with load_arm first")
    ranges = np.asarray(ranges_us, dtype=float)
    if ranges.shape != (arm.n_joints, 2) or not np.all(np.isfinite(ranges)):
        raise ValueError(f"ranges_us must be ({arm.n_joints}, 2) pulse widths (us), got {ranges_us!r}")
    text = with_limits_deg(arm.source.read_text("utf-8"), clipped_limits_deg(arm, ranges))
    section = (
        "# servo_range: the pulses (us) each servo follows, base first, measured in lesson 01; the joint\n"
        "# limits above lie inside them (clipped to them when they were written).\n[servo_range]\n"
        f"min_us = [{', '.join(str(round(v)) for v in ranges[:, 0])}]\n"
        f"max_us = [{', '.join(str(round(v)) for v in ranges[:, 1])}]\n"
    )
    text, found = re.subn(SECTION, lambda _: section, text)
    text = text if found else text.rstrip("\n") + "\n\n" + section
    Path(path).write_text(text, encoding="utf-8")
    return load_arm(Path(path))


def with_limits_deg(text: str, limits_deg) -> str:
    """An arm file's text with its ``limits_deg = [..]`` lines, in joint order, set to limits_deg (deg)."""
    limits = iter(limits_deg)
    line = r"(?m)^limits_deg = \[[^\]]*\]"
    return re.sub(line, lambda _: "limits_deg = [{:g}, {:g}]".format(*next(limits)), text)


def clipped_limits_deg(arm: ArmModel, ranges: np.ndarray) -> list[float]:
    """Each joint's limits (deg): as they are where their pulses lie inside the servo's range (within
    half a microsecond), else the range's end, rounded inward to 0.01 deg."""
    out = []
    for servo, limits, range_us in zip(arm.servos, arm.joint_limits, ranges):
        ends = joint_range(servo, range_us)
        inside = [abs(float(servo.to_us(q)) - np.clip(servo.to_us(q), *range_us)) <= 0.5 for q in limits]
        lo, hi = (math.degrees(q if ok else end) for q, ok, end in zip(limits, inside, ends))
        out.append(
            (lo if inside[0] else math.ceil(lo * 100) / 100, hi if inside[1] else math.floor(hi * 100) / 100)
        )
    return out
