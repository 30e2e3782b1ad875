"""Lesson 09's checks accept the right answers and reject plausible wrong ones, naming the kind of mistake and
never printing an expected value."""

import numpy as np
import pytest

from arpa.exercises import lesson09 as check
from arpa.exercises.grade import lesson_exercises
from arpa.kinematics import jacobian, joint_frames
from arpa.singularities import position_rank
from arpa.statics import GRAVITY, point_jacobian

# Exercise 9.1: one column of the geometric Jacobian.


def good_column(arm, q, i):
    frames = joint_frames(arm, q)
    z, origin, tip = frames[i, :3, 2], frames[i, :3, 3], frames[-1, :3, 3]
    return np.concatenate([np.cross(z, tip - origin), z])


def column_leaks():
    arm, q, i = check.column_cases()[7]
    return [float(v) for v in jacobian(arm, q)[:, i] if abs(v) > 1e-3]


def test_jacobian_column_accepts_the_cross_product(judge):
    assert judge(check.jacobian_column, good_column, leaks=column_leaks())[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda arm, q, i: good_column(arm, q, i) * np.array([-1, -1, -1, 1, 1, 1]), "points the wrong way"),
        (lambda arm, q, i: good_column(arm, q, i + 1), "next joint's frame"),
        (
            lambda arm, q, i: np.concatenate(
                [np.cross([0, 0, 1.0], good_column(arm, q, i)[:3] * 0 + 1), [0, 0, 1]]
            ),
            "wrong at every test case",
        ),
        (lambda arm, q, i: np.concatenate([good_column(arm, q, i)[:3], np.zeros(3)]), "angular velocity"),
        (
            lambda arm, q, i: np.concatenate(
                [
                    np.cross(joint_frames(arm, q)[i, :3, 2], joint_frames(arm, q)[-1, :3, 3]),
                    joint_frames(arm, q)[i, :3, 2],
                ]
            ),
            "from the joint's origin",
        ),
        (
            lambda arm, q, i: np.concatenate([good_column(arm, q, i)[:3] * 1.01, good_column(arm, q, i)[3:]]),
            "angular part",
        ),
    ],
)
def test_jacobian_column_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.jacobian_column, wrong, leaks=column_leaks())
    assert not passed and kind in printed, printed


def classic_dh_column(arm, q, i):
    frames = joint_frames(arm, q)
    z, origin = (frames[i - 1, :3, 2], frames[i - 1, :3, 3]) if i else (np.array([0, 0, 1.0]), np.zeros(3))
    return np.concatenate([np.cross(z, frames[-1, :3, 3] - origin), z])


def test_the_classic_dh_habit_is_named(judge):
    passed, printed = judge(check.jacobian_column, classic_dh_column, leaks=column_leaks())
    assert not passed and "classic D-H" in printed, printed


def test_the_base_z_mistake_is_named(judge):
    def base_axis(arm, q, i):
        frames = joint_frames(arm, q)
        z = np.array([0.0, 0.0, 1.0])
        return np.concatenate([np.cross(z, frames[-1, :3, 3] - frames[i, :3, 3]), z])

    passed, printed = judge(check.jacobian_column, base_axis)
    assert not passed and "its own axis" in printed, printed


# Exercise 9.2: the torques that hold the masses.


def good_torques(arm, q, masses):
    frames = joint_frames(arm, q)
    tau = np.zeros(arm.n_joints)
    for link, point, mass in masses:
        tau -= point_jacobian(arm, frames, link, point).T @ (mass * GRAVITY)
    return tau


def torque_leaks():
    arm, q, masses = check.mass_cases()[1]
    return [float(v) for v in good_torques(arm, q, masses) if abs(v) > 1e-3]


def test_holding_torques_accepts_minus_j_transpose_m_g(judge):
    assert judge(check.holding_torques, good_torques, leaks=torque_leaks())[0]


def at_the_tip(arm, q, masses):
    return good_torques(arm, q, [(arm.n_joints, np.zeros(3), m) for _, _, m in masses])


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda arm, q, masses: -good_torques(arm, q, masses), "the torque gravity puts on each joint"),
        (lambda arm, q, masses: good_torques(arm, q, masses) / 9.81, "a mass is not a force"),
        (at_the_tip, "its own point"),
        (lambda arm, q, masses: good_torques(arm, q, masses[:1]), "masses are left out"),
        (lambda arm, q, masses: good_torques(arm, q, masses) * 1.01, "wrong at"),
        (lambda arm, q, masses: good_torques(arm, q, [(k, 0 * p, m) for k, p, m in masses]), "origin"),
        (
            lambda arm, q, masses: good_torques(arm, q, [x for x in masses if x[0] < arm.n_joints]),
            "masses are left out",
        ),
    ],
)
def test_holding_torques_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.holding_torques, wrong, leaks=torque_leaks())
    assert not passed and kind in printed, printed


def test_holding_torques_shows_the_students_own_error(judge):
    def j_not_transposed(arm, q, masses):
        frames = joint_frames(arm, q)
        return -sum(point_jacobian(arm, frames, k, p) @ (m * GRAVITY) for k, p, m in masses)

    passed, printed = judge(check.holding_torques, j_not_transposed)
    assert not passed and "raised ValueError" in printed, printed


# Exercise 9.3: the rank of the position Jacobian.


def good_rank(arm, q, tol):
    return int(np.sum(np.linalg.svd(jacobian(arm, q)[:3], compute_uv=False) > tol))


def test_position_rank_accepts_the_singular_values_above_tol(judge):
    assert judge(check.position_rank, good_rank)[0]
    for arm, q, tol in check.rank_cases():
        assert good_rank(arm, q, tol) == position_rank(arm, q, tol)


def test_the_rank_cases_hold_every_rank():
    ranks = {position_rank(arm, q, tol) for arm, q, tol in check.rank_cases()}
    assert ranks == {1, 2, 3}


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda arm, q, tol: int(np.linalg.matrix_rank(jacobian(arm, q), tol)), "whole 6-row Jacobian"),
        (
            lambda arm, q, tol: int(np.sum(np.linalg.svd(jacobian(arm, q)[:3], compute_uv=False) > 0.0)),
            "above tol, not above zero",
        ),
        (
            lambda arm, q, tol: int(np.sum(np.linalg.norm(jacobian(arm, q)[:3], axis=0) > tol)),
            "parallel columns",
        ),
        (lambda arm, q, tol: 3, "above tol"),  # what counting above zero gives: rounding
        (lambda arm, q, tol: good_rank(arm, q, tol) + 0.5, "whole number"),
    ],
)
def test_position_rank_names_the_mistake(judge, wrong, kind):
    passed, printed = judge(check.position_rank, wrong)
    assert not passed and kind in printed, printed


def test_every_exercise_of_the_lesson_is_registered():
    assert {e.name for e in lesson_exercises("09")} == {"jacobian_column", "holding_torques", "position_rank"}
