"""Checks of lesson 04 (inverse kinematics): the base yaw with the shoulder's lateral offset (both branches),
the elbow of a two-link chain from the law of cosines (both bends, a refusal out of reach), the relaxed
posture's cubic in cos(beta), and a table point within the links' length that a joint limit keeps out of
reach. Each compares with ``arpa.ik`` (``planar.branches``, ``planar.curl``, ``planar.bend_polynomial``,
``ik.solve``); angles are radians, lengths metres.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from arpa import ik
from arpa.exercises.core import Wrong, as_array, attempt, call, close, exercise, explained, rng_for, wrong_at
from arpa.ik import planar
from arpa.kinematics import wrap_angle
from arpa.model import load_arm

TOL = 1e-9  # radians and metres: the student's floats and the package's agree to rounding


def same_angles(got, want) -> bool:
    """True when the angles (rad) got and want (same shapes) agree within TOL up to whole turns."""
    return bool(np.all(np.abs(wrap_angle(np.asarray(got, float) - np.asarray(want, float))) <= TOL))


def modelled_mistake(mistakes, tested, same, cases, got) -> str | None:
    """The message of the first (model, message) in mistakes whose model(*case) is the student's answer at
    every case, compared by same(answer, value); else the degrees mistake where the answers are the
    tested(*case) in degrees; else None."""
    in_radians = [np.radians(g) for g in got]
    degrees = [(tested, "looks like degrees where radians are expected")]
    return explained(mistakes, cases, got, same) or explained(degrees, cases, in_radians, same)


def refusal_mistake(student, args, what: str) -> str | None:
    """Why the student's answer to an impossible case is not a clear ValueError, or None when it is one."""
    result, error = attempt(student, *args)
    if error is None:
        return f"{what}: raise ValueError saying why, instead of returning {type(result).__name__}"
    if not isinstance(error, ValueError):
        return f"{what}: raise ValueError saying why, not {type(error).__name__}"
    if "math domain error" in str(error) or not str(error).strip():
        return (
            f"{what}: that ValueError says nothing useful (math's 'math domain error' or an empty "
            "message); test the case yourself and say in the message what is wrong"
        )
    return None


# Exercise 4.2: the base yaw with the lateral offset.


def offset_arm(e: float) -> planar.PlanarArm:
    """The default arm's planar form with a lateral offset of e metres (base offset 0, limits +-90 deg)."""
    return dataclasses.replace(load_arm("arpa2018").planar, lateral=float(e))


def tested_yaw(x, y, e):
    """The package's (facing, away) base angles (rad) for a table point (x, y) m and lateral offset e m."""
    return [b.q1 for b in planar.branches(offset_arm(e), (x, y, 0.0))]


def yaw_cases() -> list[tuple[float, float, float]]:
    """(x, y, e) in metres: seven edge cases (no offset, behind the base, on the offset circle), 12 random."""
    edges = [
        (0.12, 0.05, 0.03),
        (0.12, 0.05, 0.0),
        (-0.10, 0.05, 0.03),
        (0.05, -0.12, -0.02),
        (0.0, 0.15, 0.03),
        (-0.08, -0.06, 0.0),
        (0.03, 0.04, 0.05),
    ]
    rng = rng_for("04", "base_yaw")
    rho, azimuth, e = rng.uniform(0.05, 0.3, 12), rng.uniform(-np.pi, np.pi, 12), rng.uniform(-0.04, 0.04, 12)
    points = [(float(r * math.cos(a)), float(r * math.sin(a)), float(o)) for r, a, o in zip(rho, azimuth, e)]
    return edges + points


def _no_offset(x, y, e):
    return math.atan2(y, x), math.atan2(y, x) - math.pi


def _offset_sign(x, y, e):
    return tested_yaw(x, y, -e)


def _half_turn(x, y, e):
    return tested_yaw(x, y, e)[0], tested_yaw(x, y, e)[0] + math.pi


def _swapped(x, y, e):
    return tested_yaw(x, y, e)[::-1]


def _atan(x, y, e):
    turn = math.atan(y / x) - math.atan2(y, x) if x else 0.0
    return [q + turn for q in tested_yaw(x, y, e)]


YAW_MISTAKES = [
    (_no_offset, "right when e = 0, wrong otherwise: the offset turns the base by asin(e / rho) from atan2"),
    (_offset_sign, "the offset's correction has the wrong sign: put psi into -x sin(psi) + y cos(psi) = e"),
    (_swapped, "the two branches are swapped: return the facing one first, then the one turned away"),
    (
        _half_turn,
        (
            "the facing branch is right; the away branch is not the facing one turned half a turn: the "
            "offset stays on the same side of the arm, so its correction changes sign (pi - asin)"
        ),
    ),
    (_atan, "right in front of the base (x > 0), wrong behind it: atan(y / x) loses the quadrant; use atan2"),
]


def yaw_mistake(cases, got, good) -> str:
    """The kind of mistake in wrong base angles that no model of a mistake explains, from where they are
    right and wrong (never their values)."""
    first = [same_angles(g[0], tested_yaw(*case)[0]) for g, case in zip(got, cases)]
    if all(first):
        return wrong_at(cases, good, "the facing branch is right everywhere; the away branch")
    plane = [abs(-x * math.sin(g[0]) + y * math.cos(g[0]) - e) <= TOL for g, (x, y, e) in zip(got, cases)]
    if all(plane):
        return "your first angle puts the plane through the target, but it is the branch turned away: swap"
    return wrong_at(cases, good, "the facing branch")


@exercise("04", "base_yaw", answer="base_yaw")
def base_yaw(student):
    """student(x, y, e) -> (facing, away) base angles (rad) putting the arm plane, offset e m sideways,
    through the table point (x, y) m; ValueError when the point is closer to the base axis than |e|."""
    cases = yaw_cases()
    got = [as_array(call(student, *case), (2,), "the two base angles") for case in cases]
    good = [same_angles(g, tested_yaw(*case)) for g, case in zip(got, cases)]
    if not all(good):
        kind = modelled_mistake(YAW_MISTAKES, tested_yaw, same_angles, cases, got)
        raise Wrong(kind or yaw_mistake(cases, got, good))
    for args in ((0.01, 0.01, 0.03), (0.0, 0.0, 0.02), (0.0, -0.02, -0.025)):
        if why := refusal_mistake(student, args, "a point nearer the base axis than |e| is in no arm plane"):
            raise Wrong(why)


# Exercise 4.3: the elbow from the law of cosines.


def tested_elbow(L1, L2, r, h):
    """The package's two (theta1, bend) postures (rad) of links L1, L2 (m) reaching (r, h) m: planar.curl."""
    return planar.curl((L1, L2), complex(r, h))


def elbow_cases() -> list[tuple[float, float, float, float]]:
    """(L1, L2, r, h) in metres: five edge cases (straight up, behind and below, folded), then 12 random."""
    edges = [
        (0.069, 0.109, 0.10, 0.05),
        (0.069, 0.109, 0.0, 0.15),
        (0.1, 0.1, -0.05, -0.12),
        (0.08, 0.08, 0.01, 0.0),
        (0.069, 0.109, -0.17, 0.02),
    ]
    rng = rng_for("04", "elbow")
    out = []
    for L1, L2 in rng.uniform(0.03, 0.15, (12, 2)):
        d, a = rng.uniform(abs(L1 - L2) * 1.02 + 0.002, (L1 + L2) * 0.98), rng.uniform(-np.pi, np.pi)
        out.append((float(L1), float(L2), float(d * math.cos(a)), float(d * math.sin(a))))
    return edges + out


def same_postures(got, want) -> bool:
    """True when the student's two (theta1, bend) rows are the package's two, in either order."""
    return any(same_angles(got[list(order)], np.array(want)) for order in ((0, 1), (1, 0)))


def _inside_angle(L1, L2, r, h):
    inside = math.pi - abs(tested_elbow(L1, L2, r, h)[0][1])
    aim = math.atan2(h, r)
    return [(aim - math.atan2(L2 * math.sin(g), L1 + L2 * math.cos(g)), g) for g in (inside, -inside)]


def _shoulder_sign(L1, L2, r, h):
    (t1, b1), (t2, b2) = tested_elbow(L1, L2, r, h)
    return [(t2, b1), (t1, b2)]


def _atan_elbow(L1, L2, r, h):
    turn = math.atan(h / r) - math.atan2(h, r) if r else 0.0
    return [(t + turn, b) for t, b in tested_elbow(L1, L2, r, h)]


ELBOW_MISTAKES = [
    (
        _inside_angle,
        (
            "that bend is the triangle's inside angle at the elbow: the bend is the turn from "
            "link 1 to link 2 (0 when straight), cos(bend) = (D^2 - L1^2 - L2^2) / (2 L1 L2)"
        ),
    ),
    (
        _shoulder_sign,
        (
            "each shoulder angle belongs to the other elbow: theta1 = atan2(h, r) - "
            "atan2(L2 sin(bend), L1 + L2 cos(bend)) with the same bend in both places"
        ),
    ),
    (_atan_elbow, "right in front of the shoulder (r > 0), wrong behind it: atan(h / r) loses the quadrant"),
]


def elbow_mistake(cases, got, good) -> str:
    """The kind of mistake in wrong elbow postures that no model of one explains (never their values)."""
    bends = [
        close(np.sort(np.abs(g[:, 1])), np.sort([abs(b) for _, b in tested_elbow(*c)]), TOL)
        for g, c in zip(got, cases)
    ]
    if all(bends):
        if any(close(g[0, 1], g[1, 1], TOL) for g in got):
            return "both rows have the same bend: one elbow bends by +bend, the other by -bend"
        return wrong_at(cases, good, "the bends are right; the shoulder angle")
    return wrong_at(cases, good, "the elbow's bend")


@exercise("04", "elbow", answer="elbow")
def elbow(student):
    """student(L1, L2, r, h) -> two (theta1, bend) postures (rad), bend positive and negative, of links L1,
    L2 (m) from the shoulder to (r, h) m; ValueError when that point is out of the links' reach."""
    cases = elbow_cases()
    got = []
    for case in cases:
        value = call(student, *case)
        if np.shape(value) == (2,):
            raise Wrong("return both elbows, [(theta1, bend), (theta1, -bend)] (two rows), not one posture")
        got.append(as_array(value, (2, 2), "the two elbows"))
    good = [same_postures(g, tested_elbow(*case)) for g, case in zip(got, cases)]
    if not all(good):
        kind = modelled_mistake(ELBOW_MISTAKES, tested_elbow, same_postures, cases, got)
        raise Wrong(kind or elbow_mistake(cases, got, good))
    for args, what in (
        ((0.069, 0.109, 0.2, 0.0), "a point farther than L1 + L2 from the shoulder"),
        ((0.069, 0.109, 0.02, 0.01), "a point closer than |L1 - L2| to the shoulder"),
    ):
        if why := refusal_mistake(student, args, what + " is out of reach"):
            raise Wrong(why)


# Exercise 4.1: the relaxed posture's cubic in c = cos(beta).


def cubic_cases() -> list[tuple[float, ...]]:
    """Four link lengths (m): both 2018 arms, equal links, a two-link chain (zeros), then 12 random."""
    rng = rng_for("04", "bend_cubic")
    edges = [(0.069, 0.109, 0.0615, 0.029), (0.075, 0.115, 0.073, 0.025), (0.08,) * 4, (0.1, 0.05, 0.0, 0.0)]
    return edges + [tuple(float(v) for v in rng.uniform(0.02, 0.15, 4)) for _ in range(12)]


def _reversed_cubic(*L):
    return planar.bend_polynomial(L)[::-1]


def _sum_without_two(*L):
    return (np.array(planar.bend_polynomial(L)) + [sum(v * v for v in L), 0.0, 0.0, 0.0]) / 2


CUBIC_MISTAKES = [
    (
        _reversed_cubic,
        ("those are the coefficients highest power first (np.roots' order): return c^0, c^1, c^2, c^3"),
    ),
    (
        _sum_without_two,
        (
            "|z|^2 = a0 + 2 (a1 cos(beta) + a2 cos(2 beta) + a3 cos(3 beta)): each a_m appears "
            "twice, as L_k L_{k+m} e^{i m beta} and as its conjugate"
        ),
    ),
]
POWER_HINTS = (
    "c^0 is wrong: cos(2 beta) = 2c^2 - 1 brings a constant -a2 (twice)",
    "c^1 is wrong: cos(beta) gives 2 a1 c, and cos(3 beta) = 4c^3 - 3c brings -3c (times 2 a3)",
    "c^2 is wrong: cos(2 beta) = 2c^2 - 1 gives 2c^2 (times 2 a2)",
    "c^3 is wrong: cos(3 beta) = 4c^3 - 3c gives 4c^3 (times 2 a3)",
)


def cubic_mistake(cases, got, good) -> str:
    """The kind of mistake in a wrong cubic: which model or which power is off (never the coefficients)."""
    for model, message in CUBIC_MISTAKES:
        if all(close(g, model(*L), TOL) for g, L in zip(got, cases)):
            return message
    wrong = [
        k
        for k in range(4)
        if not all(close(g[k], planar.bend_polynomial(L)[k], TOL) for g, L in zip(got, cases))
    ]
    if len(wrong) == 1:
        return "only the coefficient of " + POWER_HINTS[wrong[0]]
    if good[3] and not any(good[:3]):
        return "right for a two-link chain (the law of cosines), wrong for four links: a2 and a3 count too"
    powers = ", ".join(f"c^{k}" for k in wrong)
    return wrong_at(cases, good, "the cubic") + f"; the coefficients of {powers} are off"


@exercise("04", "bend_cubic", answer="bend_cubic")
def bend_cubic(student):
    """student(L1, L2, L3, L4) -> (p0, p1, p2, p3): |z(beta)|^2 = p0 + p1 c + p2 c^2 + p3 c^3, c = cos(beta),
    for z(beta) = L1 + L2 e^{i beta} + L3 e^{2i beta} + L4 e^{3i beta} (m, so m^2 coefficients)."""
    cases = cubic_cases()
    got = [as_array(call(student, *L), (4,), "the four coefficients") for L in cases]
    good = [close(g, planar.bend_polynomial(L), TOL) for g, L in zip(got, cases)]
    if not all(good):
        raise Wrong(cubic_mistake(cases, got, good))


# Exercise 4.4: a table point within the links' length that a joint limit keeps out of reach.


@exercise("04", "limit_stops", answer="limit_stops")
def limit_stops(student):
    """student() -> ([x, y, z] m, joint name): a table point the default arm cannot reach although it is
    within the links' total length of the shoulder, and the joint whose limit stops it."""
    arm = load_arm("arpa2018")
    answer = call(student)
    if not isinstance(answer, (tuple, list)) or len(answer) != 2 or not isinstance(answer[1], str):
        raise Wrong("return two things: the point [x, y, z] (metres) and the joint's name (a string)")
    point, joint = as_array(answer[0], (3,), "the point"), answer[1]
    if point[2] != 0.0:
        raise Wrong("a table point has z = 0 exactly: a point below (or above) the table is not the question")
    if math.dist(point, (0.0, 0.0, arm.d[0])) >= arm.reach:
        raise Wrong("that point is farther from the shoulder than the links' total length: pick a closer one")
    result = ik.solve(arm, point)
    if result.ok:
        raise Wrong("the arm reaches that point: pick another")
    if joint not in arm.joint_names:
        raise Wrong(f"name the joint as the arm does, one of {', '.join(arm.joint_names)}")
    if "limit" not in result.reason:
        raise Wrong("the solver stops at that point for another reason than a joint limit: pick another")
    if f"needs {joint} at" not in result.reason:
        raise Wrong("that joint is not the one whose limit stops the arm there: solve it and read the reason")
