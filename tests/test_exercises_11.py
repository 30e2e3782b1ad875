"""Lesson 11's checks: each accepts a correct answer written the way a student would, and rejects plausible
wrong answers naming the kind of mistake without printing any expected value."""

import math
import operator

import numpy as np
import pytest

from arpa.exercises import lesson11 as check
from arpa.exercises.core import rng_for
from arpa.ik import solve
from arpa.motion import move_timing_ms


def leaked(values, k=8):
    flat = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values])[: 5 * k]
    return [float(v) for v in flat] + [str(int(v)) for v in flat if v == int(v) and abs(v) >= 100]


# --- 11.1 ---------------------------------------------------------------------------------------------


def trapezoid_from(d, speed_us_s, accel_us_s2, flat=lambda area: area == 0):
    """The lesson's formula as a student writes it, on distances d (us); flat(area) says when there is no
    ramp."""
    cruise = int(np.max((d * 1000 + speed_us_s - 1) // speed_us_s))
    area = int(np.max((d * 1_000_000 + accel_us_s2 - 1) // accel_us_s2))
    if flat(area):
        return cruise, 0
    ramp = (area + cruise - 1) // cruise
    if ramp > cruise:
        ramp = math.isqrt(area - 1) + 1  # a negative area: ValueError
        cruise = ramp
    return cruise + ramp, ramp


def timing_right(start_us, target_us, speed_us_s, accel_us_s2):
    return trapezoid_from(np.abs(target_us - start_us), speed_us_s, accel_us_s2)


def timing_own(start_us, target_us, speed_us_s, accel_us_s2):
    return max(
        timing_right(*(np.array([x]) for x in args))
        for args in zip(start_us, target_us, speed_us_s, accel_us_s2)
    )


def timing_no_triangle(start_us, target_us, speed_us_s, accel_us_s2):
    d = np.abs(target_us - start_us)
    cruise = int(np.max(np.ceil(d * 1000 / speed_us_s)))
    ramp = int(math.ceil(np.max(d * 1e6 / accel_us_s2) / cruise)) if cruise else 0
    return cruise + ramp, ramp


def timing_floats(start_us, target_us, speed_us_s, accel_us_s2):
    d = np.abs(target_us - start_us)
    cruise, area = np.max(d / speed_us_s), np.max(d / accel_us_s2)
    if area == 0:
        return cruise * 1000, 0.0
    if cruise**2 >= area:
        return (cruise + area / cruise) * 1000, area / cruise * 1000
    return 2000 * math.sqrt(area), 1000 * math.sqrt(area)


def timing_no_abs(start_us, target_us, speed_us_s, accel_us_s2):  # and guarded: every joint moving down
    return trapezoid_from(target_us - start_us, speed_us_s, accel_us_s2, flat=lambda area: area <= 0)


def timing_leaks():
    return leaked([move_timing_ms(*args) for _, args in check.timing_cases(rng_for("11", "synced_timing"))])


def test_synced_timing_accepts_the_shared_trapezoid(judge):
    passed, printed = judge(check.synced_timing, timing_right)
    assert passed, printed


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (timing_own, "each joint's own"),
        (timing_no_triangle, "triangle"),
        (timing_floats, "fractions of a millisecond"),
        (timing_no_abs, "|target - start|"),
        (lambda s, t, v, a: [timing_right(s, t, v, a)] * 5, "not one per joint"),
    ],
)
def test_synced_timing_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.synced_timing, wrong, leaks=timing_leaks())
    assert not passed and kind in printed, printed


def test_an_error_in_the_students_code_says_at_which_kind_of_case(judge):
    def no_abs_as_written(start_us, target_us, speed_us_s, accel_us_s2):  # the lesson's formula, no abs
        return trapezoid_from(np.asarray(target_us) - np.asarray(start_us), speed_us_s, accel_us_s2)

    passed, printed = judge(check.synced_timing, no_abs_as_written, leaks=timing_leaks())
    assert (
        not passed
        and "raised ValueError at a test case: a random move, 5 of its 5 joints moving down" in printed
    )


# --- 11.2 ---------------------------------------------------------------------------------------------


def scaling_as_written(duration_ms, ramp_ms, elapsed_ms, divide=operator.truediv):
    """The three phases as a student writes them, each share computed with divide."""
    t, total, r = elapsed_ms, duration_ms, ramp_ms
    if t >= total:
        return 1.0
    u = total - r
    if t < r:
        return divide(t**2, 2 * r * u)
    if t <= u:
        return divide(2 * t - r, 2 * u)
    return 1 - divide((total - t) ** 2, 2 * r * u)


def scaling_right(duration_ms, ramp_ms, elapsed_ms):
    return scaling_as_written(duration_ms, ramp_ms, elapsed_ms)


def scaling_constant(duration_ms, ramp_ms, elapsed_ms):
    return min(elapsed_ms / duration_ms, 1.0)


def scaling_unclamped(duration_ms, ramp_ms, elapsed_ms):
    return scaling_right(duration_ms, ramp_ms, min(elapsed_ms, duration_ms - 1e-9)) + (
        0.5 if elapsed_ms > duration_ms else 0.0
    )


def scaling_half_ramp(duration_ms, ramp_ms, elapsed_ms):
    u = duration_ms - ramp_ms
    if ramp_ms <= elapsed_ms <= u and elapsed_ms < duration_ms:
        return elapsed_ms / u
    return scaling_right(duration_ms, ramp_ms, elapsed_ms)


def scaling_whole(duration_ms, ramp_ms, elapsed_ms):  # // where the share needs /
    return scaling_as_written(duration_ms, ramp_ms, elapsed_ms, operator.floordiv)


def scaling_leaks():
    cases = check.scaling_cases(rng_for("11", "time_scaling"))
    return leaked([check.scaling_reference(*args) for _, args in cases[:8]])


def test_time_scaling_accepts_the_three_phases(judge):
    passed, printed = judge(check.time_scaling, scaling_right)
    assert passed, printed


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (scaling_constant, "constant speed"),
        (scaling_half_ramp, "half a ramp"),
        (scaling_unclamped, ": right at"),
        (scaling_whole, "0 or 1"),
        (lambda T, r, t: np.array([scaling_right(T, r, t)] * 2), "one number"),
    ],
)
def test_time_scaling_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.time_scaling, wrong, leaks=scaling_leaks())
    assert not passed and kind in printed, printed


# --- 11.3 ---------------------------------------------------------------------------------------------


def descent_right(arm, top_xyz, bottom_xyz, pitch, n, q_seed):
    poses, q = [], q_seed
    for k in range(1, n + 1):
        q = solve(arm, top_xyz + (bottom_xyz - top_xyz) * k / n, pitch=pitch, q_seed=q).q
        poses.append(q)
    return np.array(poses)


def descent_from_top(arm, top_xyz, bottom_xyz, pitch, n, q_seed):
    return descent_right(arm, top_xyz, bottom_xyz, pitch, n, q_seed)[::-1]


def descent_joint_space(arm, top_xyz, bottom_xyz, pitch, n, q_seed):
    q_bottom = solve(arm, bottom_xyz, pitch=pitch, q_seed=q_seed).q
    return np.array([q_seed + (q_bottom - q_seed) * k / n for k in range(1, n + 1)])


def descent_with_top(arm, top_xyz, bottom_xyz, pitch, n, q_seed):
    return np.array([q_seed, *descent_right(arm, top_xyz, bottom_xyz, pitch, n, q_seed)[:-1]])


def descent_without_pitch(arm, top_xyz, bottom_xyz, pitch, n, q_seed):
    poses, q = [], q_seed
    for k in range(1, n + 1):
        q = solve(arm, top_xyz + (bottom_xyz - top_xyz) * k / n, q_seed=q).q
        poses.append(q)
    return np.array(poses)


def test_descent_poses_accepts_ik_at_equal_steps(judge):
    passed, printed = judge(check.descent_poses, descent_right)
    assert passed, printed


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (descent_with_top, "the first pose is the top"),
        (descent_joint_space, ": right at"),
        (descent_without_pitch, "pitch=pitch"),  # the right points at another pitch: named, not "steps"
        (lambda arm, a, b, pitch, n, q: descent_right(arm, a, b, pitch, n, q)[:, :4], "shape (n, 5)"),
    ],
)
def test_descent_poses_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.descent_poses, wrong)
    assert not passed and kind in printed, printed


def test_descent_poses_from_the_bottom_up_is_named(judge):
    passed, printed = judge(check.descent_poses, descent_from_top)
    assert not passed and "bottom up" in printed, printed
