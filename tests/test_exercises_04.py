"""Lesson 04's checks accept the right answers and reject plausible wrong ones, naming the kind of mistake and
never printing an expected value."""

import math

import numpy as np
import pytest

from arpa.exercises import lesson04 as check
from arpa.ik import planar

# Exercise 4.2: the base yaw with the lateral offset.


def good_yaw(x, y, e):
    rho = math.hypot(x, y)
    if rho < abs(e):
        raise ValueError(f"the point is {rho:.3f} m from the base axis, less than the {abs(e):.3f} m offset")
    shift, azimuth = math.asin(e / rho), math.atan2(y, x)
    return azimuth - shift, azimuth - math.pi + shift


def yaw_leaks():
    return [v for case in check.yaw_cases()[:3] for v in check.tested_yaw(*case)]


def test_base_yaw_accepts_the_formula_and_matches_the_plane_equation(judge):
    assert judge(check.base_yaw, good_yaw, leaks=yaw_leaks())[0]
    for x, y, e in check.yaw_cases():
        for psi in check.tested_yaw(x, y, e):
            assert abs(-x * math.sin(psi) + y * math.cos(psi) - e) < 1e-12


def yaw_no_refusal(x, y, e):
    rho = max(math.hypot(x, y), abs(e))
    return math.atan2(y, x) - math.asin(e / rho), math.atan2(y, x) - math.pi + math.asin(e / rho)


def yaw_domain_error(x, y, e):
    shift, azimuth = math.asin(e / math.hypot(x, y)), math.atan2(y, x)
    return azimuth - shift, azimuth - math.pi + shift


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda x, y, e: (math.atan2(y, x), math.atan2(y, x) - math.pi), "right when e = 0"),
        (lambda x, y, e: good_yaw(x, y, -e), "wrong sign"),
        (lambda x, y, e: (good_yaw(x, y, e)[0], good_yaw(x, y, e)[0] + math.pi), "not the facing one turned"),
        (lambda x, y, e: good_yaw(x, y, e)[::-1], "swapped"),
        (lambda x, y, e: tuple(math.degrees(v) for v in good_yaw(x, y, e)), "degrees"),
        (lambda x, y, e: good_yaw(x, y, e)[0], "shape (2,)"),
        (yaw_no_refusal, "raise ValueError saying why, instead of returning"),
        (yaw_domain_error, "math domain error"),
    ],
)
def test_base_yaw_rejects_wrong_answers(judge, wrong, kind):
    passed, printed = judge(check.base_yaw, wrong, leaks=yaw_leaks())
    assert not passed and kind in printed, printed


def test_base_yaw_names_atan_behind_the_base(judge):
    def with_atan(x, y, e):
        turn = math.atan(y / x) - math.atan2(y, x) if x else 0.0
        return tuple(v + turn for v in good_yaw(x, y, e))

    passed, printed = judge(check.base_yaw, with_atan, leaks=yaw_leaks())
    assert not passed and "use atan2" in printed


# Exercise 4.3: the elbow from the law of cosines.


def good_elbow(L1, L2, r, h):
    c = (r * r + h * h - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if abs(c) > 1:
        raise ValueError(f"({r}, {h}) m is out of reach of links {L1} m and {L2} m")
    bend = math.acos(c)
    aim = math.atan2(h, r)
    return [(aim - math.atan2(L2 * math.sin(b), L1 + L2 * math.cos(b)), b) for b in (bend, -bend)]


def elbow_leaks():
    return [v for case in check.elbow_cases()[:2] for pair in check.tested_elbow(*case) for v in pair]


def test_elbow_accepts_the_law_of_cosines_in_either_order(judge):
    assert judge(check.elbow, good_elbow, leaks=elbow_leaks())[0]
    assert judge(check.elbow, lambda *args: good_elbow(*args)[::-1])[0]
    for case in check.elbow_cases():
        for theta1, bend in check.tested_elbow(*case):
            end = planar.chain_end(case[:2], (theta1, theta1 + bend))
            assert abs(end - complex(*case[2:])) < 1e-12


def inside_angle(L1, L2, r, h):
    c = (L1 * L1 + L2 * L2 - r * r - h * h) / (2 * L1 * L2)
    g = math.acos(c)
    return [(math.atan2(h, r) - math.atan2(L2 * math.sin(b), L1 + L2 * math.cos(b)), b) for b in (g, -g)]


def shoulder_sign(L1, L2, r, h):
    (t1, b1), (t2, b2) = good_elbow(L1, L2, r, h)
    return [(t2, b1), (t1, b2)]


def numpy_nan(L1, L2, r, h):
    b = np.arccos(np.clip((r * r + h * h - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1, 1))
    return [(math.atan2(h, r) - math.atan2(L2 * math.sin(s), L1 + L2 * math.cos(s)), s) for s in (b, -b)]


def acos_domain(L1, L2, r, h):
    b = math.acos((r * r + h * h - L1 * L1 - L2 * L2) / (2 * L1 * L2))
    return [(math.atan2(h, r) - math.atan2(L2 * math.sin(s), L1 + L2 * math.cos(s)), s) for s in (b, -b)]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (inside_angle, "inside angle"),
        (shoulder_sign, "belongs to the other elbow"),
        (lambda *args: good_elbow(*args)[0], "return both elbows"),
        (lambda *args: [good_elbow(*args)[0]] * 2, "same bend"),
        (lambda *args: np.degrees(good_elbow(*args)), "degrees"),
        (numpy_nan, "farther than L1 + L2"),
        (acos_domain, "math domain error"),
    ],
)
def test_elbow_rejects_wrong_answers(judge, wrong, kind):
    passed, printed = judge(check.elbow, wrong, leaks=elbow_leaks())
    assert not passed and kind in printed, printed


def test_elbow_names_atan_behind_the_shoulder(judge):
    def with_atan(L1, L2, r, h):
        turn = math.atan(h / r) - math.atan2(h, r) if r else 0.0
        return [(t + turn, b) for t, b in good_elbow(L1, L2, r, h)]

    passed, printed = judge(check.elbow, with_atan)
    assert not passed and "atan(h / r)" in printed


# Exercise 4.1: the relaxed posture's cubic.


def good_cubic(L1, L2, L3, L4):
    a0, a1 = L1**2 + L2**2 + L3**2 + L4**2, L1 * L2 + L2 * L3 + L3 * L4
    a2, a3 = L1 * L3 + L2 * L4, L1 * L4
    return a0 - 2 * a2, 2 * a1 - 6 * a3, 4 * a2, 8 * a3


def cubic_leaks():
    return [v for L in check.cubic_cases()[:1] for v in planar.bend_polynomial(L)]


def test_bend_cubic_accepts_the_expansion(judge):
    assert judge(check.bend_cubic, good_cubic, leaks=cubic_leaks())[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda *L: good_cubic(*L)[::-1], "highest power first"),
        (
            lambda L1, L2, L3, L4: np.array(good_cubic(L1, L2, L3, L4)) + [0, 6 * L1 * L4, 0, 0],
            "c^1 is wrong",
        ),
        (
            lambda L1, L2, L3, L4: np.array(good_cubic(L1, L2, L3, L4)) + [2 * (L1 * L3 + L2 * L4), 0, 0, 0],
            "c^0 is wrong",
        ),
        (lambda L1, L2, L3, L4: (L1**2 + L2**2 + L3**2 + L4**2, 2 * L1 * L2, 0, 0), "two-link chain"),
        (
            lambda *L: (np.array(good_cubic(*L)) + [sum(v * v for v in L), 0, 0, 0]) / 2,
            "each a_m appears twice",
        ),
        (lambda *L: good_cubic(*L)[:3], "shape (4,)"),
    ],
)
def test_bend_cubic_rejects_wrong_answers(judge, wrong, kind):
    passed, printed = judge(check.bend_cubic, wrong, leaks=cubic_leaks())
    assert not passed and kind in printed, printed


# Exercise 4.4: a table point a joint limit keeps out of reach.


def test_limit_stops_accepts_a_point_the_shoulder_limit_stops(judge):
    assert judge(check.limit_stops, lambda: ([0.22, 0.0, 0.0], "shoulder"))[0]
    assert judge(check.limit_stops, lambda: ((0.0, 0.0, 0.0), "elbow"))[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda: ([0.22, 0.0, -0.02], "shoulder"), "z = 0 exactly"),
        (lambda: ([0.22, 0.0, 0.0], ""), "name the joint"),
        (lambda: ([0.22, 0.0, 0.0], "elbow"), "not the one whose limit"),
        (lambda: ([0.12, 0.0, 0.0], "shoulder"), "the arm reaches"),
        (lambda: ([0.30, 0.0, 0.0], "shoulder"), "farther from the shoulder"),
        (lambda: [0.22, 0.0, 0.0], "return two things"),
    ],
)
def test_limit_stops_rejects_wrong_answers(judge, wrong, kind):
    passed, printed = judge(check.limit_stops, wrong, leaks=["needs shoulder at"])
    assert not passed and kind in printed, printed
