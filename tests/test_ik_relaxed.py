"""The relaxed rule (the default of arpa.ik.solve with the pitch free): exact, within limits with room, the
posture it promises, the same in its scalar and batch forms, and the exact search behind it."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from arpa import ik, ik_closed_form, ik_relaxed
from arpa.kinematics import tip_position
from arpa.model import load_arm

ARMS = ["arpa2018", "report2018"]


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return load_arm(request.param)


def joint_space_targets(arm, n, seed):
    rng = np.random.default_rng(seed)
    return tip_position(arm, rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (n, 5)))


def table_targets(n, seed):
    rng = np.random.default_rng(seed)
    r, a = np.sqrt(rng.uniform(0.05**2, 0.2**2, n)), rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(0.0, 0.05, n)])


def bends(arm, q):
    """Link-to-link bends of joints 3, 4, 5 (rad): joint angle plus its D-H offset."""
    return q[:, 2:5] + arm.theta_offset[2:5]


def test_answers_are_exact_and_keep_room_to_every_limit(arm):
    pa = ik_closed_form.planar_arm(arm)
    targets = np.vstack([joint_space_targets(arm, 10_000, 1), table_targets(2000, 2)])
    q, sigma, family, margin = ik_relaxed.relaxed_many(pa, targets)
    found = family >= 0
    assert found.mean() > 0.9 and set(margin[found]) <= set(ik_relaxed.MARGINS)
    qf = q[found]
    assert np.max(np.linalg.norm(tip_position(arm, qf) - targets[found], axis=1)) < 1e-12
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    assert np.all(qf[:, 0] >= lo[0] - 1e-12) and np.all(qf[:, 0] <= hi[0] + 1e-12)  # the base: set by the target
    m = margin[found][:, None] - 1e-12
    assert np.all(qf[:, 1:] >= lo[1:] + m) and np.all(qf[:, 1:] <= hi[1:] - m)
    assert np.isnan(q[~found]).all() and np.all(sigma[~found] == 0)


def test_each_family_is_the_posture_it_promises(arm):
    pa = ik_closed_form.planar_arm(arm)
    q, _, family, margin = ik_relaxed.relaxed_many(pa, np.vstack([joint_space_targets(arm, 5000, 3),
                                                                     table_targets(2000, 4)]))
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    relaxed, pinned, corner = (q[family == k] for k in range(3))
    m_pinned, m_corner = margin[family == 1], margin[family == 2]
    assert len(relaxed) and len(pinned)
    b = bends(arm, relaxed)
    np.testing.assert_allclose(b[:, 1], b[:, 0], atol=1e-12)  # elbow = wrist = pointer
    np.testing.assert_allclose(b[:, 2], b[:, 0], atol=1e-12)
    at_limit = lambda v, j, m: np.minimum(np.abs(v - (lo[j] + m)), np.abs(v - (hi[j] - m)))  # noqa: E731
    assert np.all(at_limit(pinned[:, 1], 1, m_pinned) < 1e-12)  # shoulder at the margin inside a limit
    b = bends(arm, pinned)
    np.testing.assert_allclose(b[:, 2], b[:, 1], atol=1e-12)  # wrist = pointer
    if len(corner):
        assert np.all(at_limit(corner[:, 1], 1, m_corner) < 1e-12) and np.all(at_limit(corner[:, 2], 2, m_corner) < 1e-12)


def test_the_cubic_gives_the_bend_a_direct_root_search_finds():
    """Independent check of the derivation: |z(beta)| = d solved by bracketing instead of the cubic in cos."""
    arm = load_arm("arpa2018")
    pa = ik_closed_form.planar_arm(arm)
    L1, L2, L3, L4 = pa.lengths
    reach = lambda beta: abs(L1 + L2 * np.exp(1j * beta) + L3 * np.exp(2j * beta) + L4 * np.exp(3j * beta))  # noqa: E731
    cubic = ik_relaxed._constants(pa, ik_relaxed.MARGINS[0]).cubic
    for d in np.linspace(0.10, 0.26, 17):
        roots = ik_relaxed._cubic_roots1(cubic[0], cubic[1], cubic[2], cubic[3] - d * d)
        assert len(roots) == 1  # |z| falls monotonically with the bend for these lengths
        expected = brentq(lambda b: reach(b) - d, 0.0, math.pi, xtol=1e-15)
        assert math.acos(roots[0]) == pytest.approx(expected, abs=1e-9)


def test_without_a_seed_it_takes_the_candidate_with_the_most_room():
    arm = load_arm("arpa2018")
    pa = ik_closed_form.planar_arm(arm)
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    for t in joint_space_targets(arm, 300, 5):
        hit = ik_relaxed.relaxed_one(pa, *t.tolist())
        if hit is None or hit[2] != 0:
            continue
        const = ik_relaxed._constants(pa, hit[3])
        q = np.array(hit[0])
        room = np.min(np.minimum(q[1:] - lo[1:], hi[1:] - q[1:]))
        for q1, R, H, _ in ik_closed_form._branches1(pa.scalar, *t.tolist(), 0.0):
            for cand in ik_relaxed._candidates1(0, const, R, H):
                assert cand[0] <= room + 1e-9


def test_scalar_and_batch_forms_agree(arm):
    pa = ik_closed_form.planar_arm(arm)
    targets = np.vstack([joint_space_targets(arm, 3000, 6), table_targets(1000, 7)])
    rng = np.random.default_rng(8)
    seeds = rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (len(targets), 5))
    for sd in (None, seeds):
        q, sigma, family, margin = ik_relaxed.relaxed_many(pa, targets, sd)
        for k, t in enumerate(targets):
            one = ik_relaxed.relaxed_one(pa, *t.tolist(), None if sd is None else sd[k].tolist())
            if one is None:
                assert family[k] == -1
                continue
            assert (one[1], one[2], one[3]) == (sigma[k], family[k], margin[k])
            np.testing.assert_allclose(one[0], q[k], rtol=0, atol=1e-12)


def test_ties_go_to_the_base_facing_the_target_and_a_seed_picks_the_nearest():
    arm = load_arm("arpa2018")
    target = [0.0, 0.12, 0.2]  # azimuth 90 deg: the base can face it (+90 deg) or turn away (-90 deg), mirror images
    plain = ik.solve(arm, target)
    away = ik.solve(arm, target, q_seed=np.radians([-90, 20, -60, -60, -60]))
    assert plain.ok and away.ok
    assert math.degrees(plain.q[0]) == pytest.approx(90, abs=1e-9)
    assert math.degrees(away.q[0]) == pytest.approx(-90, abs=1e-9)
    np.testing.assert_allclose(away.q[1:], -plain.q[1:], atol=1e-12)


def test_solve_uses_the_relaxed_posture_and_reports_its_pitch(arm):
    pa = ik_closed_form.planar_arm(arm)
    for t in joint_space_targets(arm, 200, 9):
        hit = ik_relaxed.relaxed_one(pa, *t.tolist())
        r = ik.solve(arm, t)
        assert r.ok and r.method == "closed_form"
        if hit is not None:
            np.testing.assert_allclose(r.q, hit[0], rtol=0, atol=0)
            assert r.pitch == pytest.approx(float(ik.pointer_pitch(arm, r.q)), abs=1e-12)
            again = ik.solve(arm, t, pitch=r.pitch, hand_pitch=r.hand_pitch)  # the same posture, pitch given
            np.testing.assert_allclose(tip_position(arm, again.q), t, atol=1e-12)


def test_where_no_family_fits_the_steepest_rule_decides():
    arm = load_arm("arpa2018")
    pa = ik_closed_form.planar_arm(arm)
    target = [0.0572, 0.0, 0.0]  # on the table at the inner edge of the ring: every relaxed posture breaks a limit
    assert ik_relaxed.relaxed_one(pa, *target) is None
    r, steep = ik.solve(arm, target), ik.solve(arm, target, pitch=ik.STEEPEST)
    assert r.ok and np.array_equal(r.q, steep.q) and r.pitch == steep.pitch
    q, ok = ik.solve_many(arm, np.array([target]))
    assert ok[0] and np.allclose(q[0], steep.q, atol=1e-12)


def test_batch_front_door_matches_the_scalar_one(arm):
    targets = np.vstack([joint_space_targets(arm, 300, 10), table_targets(100, 11)])
    q, ok = ik.solve_many(arm, targets)
    for k, t in enumerate(targets):
        r = ik.solve(arm, t)
        assert r.ok == ok[k]
        if r.ok:
            np.testing.assert_allclose(r.q, q[k], rtol=0, atol=1e-12)


def test_unknown_pitch_rule_is_refused():
    arm = load_arm("arpa2018")
    with pytest.raises(ValueError, match="unknown pitch rule 'down'"):
        ik.solve(arm, [0.1, 0.0, 0.0], pitch="down")
    with pytest.raises(ValueError, match="unknown pitch rule"):
        ik.solve_many(arm, np.zeros((2, 3)), pitch="lowest")
    with pytest.raises(ValueError, match="pitch angle"):
        ik.solve(arm, [0.1, 0.0, 0.0], pitch=ik.STEEPEST, hand_pitch=0.2)


def test_numerical_method_reads_steepest_as_down_first():
    arm = load_arm("arpa2018")
    r = ik.solve(arm, [0.12, 0.0, 0.0], pitch=ik.STEEPEST, method="numerical")
    assert r.ok and r.method == "numerical" and r.pitch == pytest.approx(-math.pi / 2, abs=1e-6)
    q, ok = ik.solve_many(arm, np.array([[0.12, 0.0, 0.0], [0.0, 0.1, 0.25]]), pitch=ik.STEEPEST, method="numerical")
    assert ok.all() and arm.within_limits(q).all()


def test_main_runs(capsys):
    ik_relaxed.main()
    assert "relaxed" in capsys.readouterr().out


def test_other_geometries_offsets_wide_limits_and_no_tool_length():
    """The rule on arms unlike the 2018 one: a bent wrist at rest with wider limits (joints no longer share
    one bend array), and a zero-length tool (the cubic degenerates: only the exact search is left)."""
    import dataclasses

    base = load_arm("arpa2018")
    bent = dataclasses.replace(base, theta_offset=base.theta_offset + np.radians([0, 0, 0, 10, -5, 0]),
                               joint_limits=np.radians([[-90, 90], [-60, 60], [-120, 120], [-100, 80], [-90, 90]]))
    no_tool = dataclasses.replace(base, a=np.concatenate([base.a[:5], [0.0]]))
    for arm in (bent, no_tool):
        pa = ik_closed_form.planar_arm(arm)
        targets = joint_space_targets(arm, 400, 12)
        q, sigma, family, margin = ik_relaxed.relaxed_many(pa, targets)
        found = family >= 0
        if arm is no_tool:
            assert not found.any()
        else:
            assert found.mean() > 0.9
            assert np.max(np.linalg.norm(tip_position(arm, q[found]) - targets[found], axis=1)) < 1e-12
            assert arm.within_limits(q[found]).all()
            b = bends(arm, q[family == 0])
            np.testing.assert_allclose(b - b[:, :1], 0.0, atol=1e-12)
        for k, t in enumerate(targets[:100]):
            one = ik_relaxed.relaxed_one(pa, *t.tolist())
            assert (one is None) == (family[k] < 0)
            if one is not None:
                np.testing.assert_allclose(one[0], q[k], atol=1e-12)
        qs, ok = ik.solve_many(arm, targets[:100])
        assert ok.all() and np.max(np.linalg.norm(tip_position(arm, qs) - targets[:100], axis=1)) < 1e-9
