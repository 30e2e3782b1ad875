"""Checks of lesson 09 (Jacobian, statics and singularities): one column of the geometric Jacobian, the
torques that hold the arm's masses against gravity (tau = -sum J^T m g), and the rank of the position
Jacobian.

Each check runs the student's function on seeded random arms and poses plus edge cases (home, a straight
arm, the tip on the base axis) and compares it with the package's tested version
(``arpa.kinematics.jacobian``, ``arpa.statics.torques_for_forces``, ``arpa.singularities.position_rank``).
When answers are wrong, the first known mistake that reproduces all of them is named; no expected value is
shown.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from arpa import singularities
from arpa.exercises.arms import varied_arms
from arpa.exercises.core import Wrong, as_array, call, close, exercise, explained, rng_for, wrong_at
from arpa.kinematics import jacobian, joint_frames
from arpa.model import ArmModel
from arpa.statics import GRAVITY, torques_for_forces
from arpa.urdf import link_masses

TOL = 1e-9  # m/rad and N m: the student's numpy and the package's agree to rounding


def poses(rng: np.random.Generator, arm: ArmModel, n: int) -> list[np.ndarray]:
    """n random in-limit configurations (rad) of arm."""
    return list(rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (n, arm.n_joints)))


# Exercise 9.1: one column of the geometric Jacobian.


def column_cases() -> list[tuple[ArmModel, np.ndarray, int]]:
    """(arm, q rad, joint index): every joint of a few random poses of random arms, and of home."""
    rng = rng_for("09", "jacobian_column")
    cases = []
    for arm in varied_arms(rng, 3):
        for q in [arm.home, *poses(rng, arm, 2)]:
            cases += [(arm, q, i) for i in range(arm.n_joints)]
    return cases


def _column_from(arm, q, i, frame: int, sign: float = 1.0, axis=None, lever_from_origin=True):
    """A column built the way a mistake builds it (for the feedback only)."""
    frames = joint_frames(arm, q)  # frame i - 1 of joint 0 is index -1, the tool, as in the student's code
    z = frames[frame, :3, 2] if axis is None else np.asarray(axis, float)
    lever = frames[-1, :3, 3] - (frames[frame, :3, 3] if lever_from_origin else 0.0)
    return np.concatenate([sign * np.cross(z, lever), z])


def _classic_column(arm, q, i):
    """The column of classic D-H's habit, joint i about z_{i-1}, the base frame's for joint 0 (feedback)."""
    if i > 0:
        return _column_from(arm, q, i, i - 1)
    return _column_from(arm, q, i, -1, axis=[0.0, 0.0, 1.0], lever_from_origin=False)


COLUMN_MISTAKES = [
    (
        lambda arm, q, i: _column_from(arm, q, i, i, sign=-1.0),
        "the linear part points the wrong way: it is z_i x (p_tip - o_i), the axis crossed with the lever "
        "from the joint to the tip (not the lever crossed with the axis, not the tip to the joint)",
    ),
    (
        lambda arm, q, i: _column_from(arm, q, i, i + 1),
        "that is the next joint's frame: joint_frames(arm, q)[0] is frame 1, joint 1's axis, so joint i "
        "(counted from 0) is index i",
    ),
    (
        lambda arm, q, i: _column_from(arm, q, i, i - 1),
        "that is the previous joint's frame: joint_frames(arm, q)[0] is frame 1, so joint i (from 0) is "
        "index i",
    ),
    (
        _classic_column,
        "that is classic D-H's habit, joint i about z_(i-1) of the frame before it; the course's frames are "
        "Craig's modified D-H (lesson 03), where frame i sits on joint i and z_i is its axis: index i of "
        "joint_frames(arm, q) for joint i counted from 0",
    ),
    (
        lambda arm, q, i: _column_from(arm, q, i, i, axis=[0.0, 0.0, 1.0]),
        "each joint turns about its own axis z_i (column 2 of its frame's rotation), not the base's z",
    ),
    (
        lambda arm, q, i: _column_from(arm, q, i, i, lever_from_origin=False),
        "the lever arm runs from the joint's origin o_i to the tip, not from the base origin",
    ),
    (
        lambda arm, q, i: np.concatenate([jacobian(arm, q)[:3, i], np.zeros(3)]),
        "the linear part is right; the bottom three rows are the angular velocity per rad/s: z_i",
    ),
]


@exercise("09", "jacobian_column", answer="jacobian_column")
def jacobian_column(student):
    """student(arm, q, i) -> column i (6,) of the geometric Jacobian at q: [z_i x (p - o_i); z_i]."""
    cases = column_cases()
    got = [as_array(call(student, arm, q.copy(), i), (6,), "the column") for arm, q, i in cases]
    good = [close(g, jacobian(arm, q)[:, i], TOL) for g, (arm, q, i) in zip(got, cases)]
    if all(good):
        return
    message = explained(COLUMN_MISTAKES, cases, got, lambda g, w: close(g, w, TOL))
    if message is None and all(close(g[3:], jacobian(a, q)[3:, i], TOL) for g, (a, q, i) in zip(got, cases)):
        message = "the angular part (z_i) is right, the linear part is not: v = z_i x (p_tip - o_i)"
    raise Wrong(message or wrong_at(cases, good, "the column"))


# Exercise 9.2: the torques that hold the masses.


def mass_cases() -> list[tuple[ArmModel, np.ndarray, list]]:
    """(arm, q rad, masses [(link, point (3,) m in the link frame, mass kg)]): the arm's own masses at a few
    poses, then random masses on random links of random arms."""
    rng = rng_for("09", "holding_torques")
    arms = varied_arms(rng, 4)
    own = [(k, com, mass) for k, (mass, com) in enumerate(link_masses(arms[0]))]
    cases = [(arms[0], q, own) for q in [arms[0].home, *poses(rng, arms[0], 3)]]
    for arm in arms[1:]:
        for q in poses(rng, arm, 2):
            links = rng.integers(0, arm.n_joints + 1, size=int(rng.integers(1, 5)))
            masses = [(int(k), rng.uniform(-0.05, 0.1, 3), float(rng.uniform(0.005, 0.1))) for k in links]
            cases.append((arm, q, masses))
    return cases


def torques_with(arm, q, masses, g=GRAVITY, sign=1.0, at_tip=False, at_origin=False) -> np.ndarray:
    """Holding torques (n,) N m computed the way a mistake computes them (for the feedback only)."""
    forces = [
        (arm.n_joints if at_tip else k, np.zeros(3) if at_tip or at_origin else p, m * np.asarray(g))
        for k, p, m in masses
    ]
    return sign * torques_for_forces(arm, q, forces)


def some_left_out(arm, q, masses) -> list[np.ndarray]:
    """The holding torques of every part of the masses, none and all included (for the feedback only)."""
    parts = [c for k in range(len(masses) + 1) for c in itertools.combinations(masses, k)]
    return [torques_with(arm, q, list(part)) for part in parts]


MASS_MISTAKES = [
    (
        lambda arm, q, m: torques_with(arm, q, m, sign=-1.0),
        "that is the torque gravity puts on each joint; the servo must give the opposite to hold the pose: "
        "tau = - sum J_k^T F_k",
    ),
    (
        lambda arm, q, m: torques_with(arm, q, m, g=GRAVITY / -GRAVITY[2]),
        "a mass is not a force: multiply by g (F = m g, in newtons, g = GRAVITY in m/s^2)",
    ),
    (
        lambda arm, q, m: torques_with(arm, q, m, at_tip=True),
        "each mass pulls at its own point: use that point's Jacobian (point_jacobian), not the tip's",
    ),
    (
        lambda arm, q, m: torques_with(arm, q, m, at_origin=True),
        "each mass pulls at its own point p, given in its link's frame (for the arm's own links, the centre "
        "of mass), not at the link frame's origin: pass p to point_jacobian",
    ),
]


@exercise("09", "holding_torques", answer="holding_torques")
def holding_torques(student):
    """student(arm, q, masses) -> the torques (n,) N m the servos give to hold the masses at q."""
    cases = mass_cases()
    got = [
        as_array(call(student, arm, q.copy(), masses), (arm.n_joints,), "the torques")
        for arm, q, masses in cases
    ]
    want = [torques_with(arm, q, masses) for arm, q, masses in cases]
    good = [close(g, w, TOL) for g, w in zip(got, want)]
    if all(good):
        return
    message = explained(MASS_MISTAKES, cases, got, lambda g, w: close(g, w, TOL))
    if message is None and any(np.any(g) for g in got):  # right, or some masses short (not all, everywhere)
        parts = [some_left_out(*case) for case in cases]
        if all(any(close(g, c, TOL) for c in cs) for g, cs in zip(got, parts)):
            message = (
                "at some poses masses are left out: add a pull for every (link, point, mass) in masses, on "
                "any link from 0 to n (n is the tool), whatever its link"
            )
    raise Wrong(message or wrong_at(cases, good, "the torques"))


# Exercise 9.3: the rank of the position Jacobian.


def on_the_axis(arm: ArmModel, shoulder: float, yaw: float) -> np.ndarray:
    """A pose (rad) with the tip on the base axis: the elbow bends the straight forearm back over it."""
    rest = float(np.sum(arm.a[3:]))
    elbow = math.asin(-arm.a[2] * math.sin(shoulder) / rest) - shoulder
    return np.array([yaw, shoulder, elbow, 0.0, 0.0])


def rank_cases() -> list[tuple[ArmModel, np.ndarray, float]]:
    """(arm, q rad, tol m/rad): home, straight arms, tips on the base axis, near-singular and random poses."""
    rng = rng_for("09", "position_rank")
    cases = []
    for arm in varied_arms(rng, 2)[:3]:
        cases += [(arm, arm.home, 1e-6), (arm, np.array([0.7, 0, 0, 0, 0]), 1e-6)]
        cases += [(arm, np.array([0.2, 0.6, 0, 0, 0]), 1e-6), (arm, on_the_axis(arm, 0.3, -0.4), 1e-6)]
        cases += [(arm, np.array([0.2, 0.6, 1e-4, 0, 0]), tol) for tol in (1e-9, 1e-3)]
        cases += [(arm, q, 1e-6) for q in poses(rng, arm, 3)]
    return cases


RANK_MISTAKES = [
    (
        lambda arm, q, tol: int(np.linalg.matrix_rank(jacobian(arm, q), tol)),
        "that is the rank of the whole 6-row Jacobian; the position Jacobian is its top three rows "
        "(the tip's linear velocity)",
    ),
    (
        lambda arm, q, tol: int(np.sum(np.linalg.svd(jacobian(arm, q)[:3], compute_uv=False) > 0.0)),
        "count the singular values above tol, not above zero: rounding leaves tiny non-zero ones where a "
        "direction is lost",
    ),
    (
        lambda arm, q, tol: int(np.sum(np.linalg.norm(jacobian(arm, q)[:3], axis=0) > tol)),
        "that counts the joints that move the tip; parallel columns move it along the same direction: use "
        "the singular values",
    ),
]


@exercise("09", "position_rank", answer="position_rank")
def position_rank(student):
    """student(arm, q, tol) -> the rank (int) of the position Jacobian at q: singular values above tol."""
    cases = rank_cases()
    got = [as_array(call(student, arm, q.copy(), tol), (), "the rank") for arm, q, tol in cases]
    if not all(float(g) == round(float(g)) for g in got):
        raise Wrong("a rank is a whole number: count the singular values above tol")
    good = [int(g) == singularities.position_rank(arm, q, tol) for g, (arm, q, tol) in zip(got, cases)]
    if all(good):
        return
    message = explained(RANK_MISTAKES, cases, got, lambda g, w: int(g) == w)
    raise Wrong(message or wrong_at(cases, good, "the rank"))
