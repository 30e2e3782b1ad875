"""Inverse kinematics: round trips FK -> IK -> FK, honest failures, agreement of the two solvers, bad input."""

import dataclasses
import math

import numpy as np
import pytest

from arpa import ik, ik_closed_form, ik_numerical
from arpa.kinematics import tip_position
from arpa.model import load_arm

ARMS = ["arpa2018", "report2018"]


def random_configs(arm, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (n, 5))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return load_arm(request.param)


def test_closed_form_round_trip_10000_arpa2018_with_pitch():
    arm = load_arm("arpa2018")
    q_true = random_configs(arm, 10_000, seed=1)
    targets = tip_position(arm, q_true)
    pitch = ik.pointer_pitch(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=pitch, method="closed_form")
    assert ok.all()
    assert arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9
    assert np.max(np.abs(wrap(ik.pointer_pitch(arm, q) - pitch))) < 1e-9


def test_closed_form_round_trip_report2018_with_shoulder_offset():
    arm = load_arm("report2018")
    assert ik_closed_form.planar_arm(arm).lateral == pytest.approx(0.03)
    q_true = random_configs(arm, 10_000, seed=2)
    targets = tip_position(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=ik.pointer_pitch(arm, q_true), method="closed_form")
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9


def test_closed_form_round_trip_pitch_free_10000(arm):
    """Position only, the default (relaxed) rule with the exact search behind it: every target, exactly."""
    q_true = random_configs(arm, 10_000, seed=3)
    targets = tip_position(arm, q_true)
    q, ok = ik.solve_many(arm, targets, method="closed_form")
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9


def test_closed_form_round_trip_steepest(arm):
    """Position only, the steepest rule: a seeded subset (its pitch scan costs ~1 ms per target)."""
    q_true = random_configs(arm, 1500, seed=3)
    targets = tip_position(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=ik.STEEPEST)
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9


def test_scalar_closed_form_solve_matches_and_is_exact(arm):
    q_true = random_configs(arm, 300, seed=4)
    targets = tip_position(arm, q_true)
    pitches = ik.pointer_pitch(arm, q_true)
    for t, p in zip(targets, pitches):
        r = ik.solve(arm, t, pitch=p)
        assert r.ok and r.method == "closed_form" and r.reason == ""
        assert arm.within_limits(r.q)
        assert np.linalg.norm(tip_position(arm, r.q) - t) < 1e-9 and r.error < 1e-9
        assert abs(wrap(r.pitch - p)) < 1e-9


def _compare_fast_path(arm, targets, pitch, seeds=None):
    """choose_one (scalar fast path) against choose (the general numpy path): identical wherever it answers."""
    pa = ik_closed_form.planar_arm(arm)
    ref = ik_closed_form.choose(pa, targets, pitch, seeds)
    answered = np.zeros(len(targets), bool)
    for k, t in enumerate(targets):
        one = ik_closed_form.choose_one(pa, *t.tolist(), float(pitch[k]), None if seeds is None else seeds[k].tolist())
        if one is None:
            continue
        answered[k] = True
        if one[0] is None:  # nothing within the limits at this pitch
            assert not ref.ok[k] and one[2] == 0.0, (t, pitch[k])
            continue
        assert ref.ok[k], (t, pitch[k])
        np.testing.assert_allclose(one[0], ref.q[k], rtol=0, atol=1e-12)
        assert abs(one[1] - ref.hand_pitch[k]) <= 1e-12 and abs(one[2] - ref.hand_range[k]) <= 1e-12
    # It leaves only near-ties (and targets off the offset cylinder) to the general path; report2018's
    # mirror-image base branches tie often.
    assert answered.sum() >= 0.7 * len(targets)
    return answered


def test_scalar_fast_path_matches_the_general_path_10000(arm):
    q_true = random_configs(arm, 10_000, seed=11)
    targets = tip_position(arm, q_true)
    _compare_fast_path(arm, targets, ik.pointer_pitch(arm, q_true))  # pitch given
    _compare_fast_path(arm, targets, np.full(len(targets), ik_closed_form.DOWN))  # the pitch-free first try
    rng = np.random.default_rng(12)
    r, a = np.sqrt(rng.uniform(0.05**2, 0.2**2, 2000)), rng.uniform(-np.pi, np.pi, 2000)
    table = np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(0.0, 0.05, 2000)])
    _compare_fast_path(arm, table, np.full(2000, ik_closed_form.DOWN), seeds=random_configs(arm, 2000, seed=13))


def test_batch_fast_path_matches_the_general_path_10000(arm):
    """choose_fast (vectorized, widest interval first) against choose on 10,000 targets, and solve_many."""
    pa = ik_closed_form.planar_arm(arm)
    q_true = random_configs(arm, 10_000, seed=16)
    targets = tip_position(arm, q_true)
    for pitch in (ik.pointer_pitch(arm, q_true), np.full(len(targets), ik_closed_form.DOWN)):
        q, hand, width, answered = ik_closed_form.choose_fast(pa, targets, pitch)
        ref = ik_closed_form.choose(pa, targets, pitch)
        assert not np.any(answered & ~ref.ok) and answered.sum() >= 0.7 * ref.ok.sum()
        np.testing.assert_allclose(q[answered], ref.q[answered], rtol=0, atol=1e-12)
        np.testing.assert_allclose(hand[answered], ref.hand_pitch[answered], rtol=0, atol=1e-12)
        np.testing.assert_allclose(width[answered], ref.hand_range[answered], rtol=0, atol=1e-12)
        assert np.isnan(q[~answered]).all()
    sub = targets[:1500]  # the steepest rule: the scan of the general path costs ~0.2 ms per target
    for pitch in (ik.STEEPEST, ik.pointer_pitch(arm, q_true[:1500])):
        q, ok = ik.solve_many(arm, sub, pitch=pitch)
        ref = ik_closed_form.choose(pa, sub, None if pitch is ik.STEEPEST else pitch)
        assert np.array_equal(ok, ref.ok)
        np.testing.assert_allclose(q[ok], ref.q[ok], rtol=0, atol=1e-12)


def test_scalar_solve_equals_the_general_path(arm):
    """solve() (fast path when it applies) returns the general path's q, steepest rule and pitch given, seeded
    or not."""
    pa = ik_closed_form.planar_arm(arm)
    q_true = random_configs(arm, 200, seed=14)
    targets = tip_position(arm, q_true)
    pitch = ik.pointer_pitch(arm, q_true)
    seeds = random_configs(arm, 200, seed=15)
    for k, t in enumerate(targets):
        for p, seed in ((ik.STEEPEST, None), (pitch[k], None), (ik.STEEPEST, seeds[k]), (pitch[k], seeds[k])):
            r = ik.solve(arm, t, pitch=p, q_seed=seed)
            c = ik_closed_form.choose(pa, t[None], None if p is ik.STEEPEST else np.array([p]),
                                      None if seed is None else seed[None])
            assert r.ok == bool(c.ok[0])
            if r.ok:
                np.testing.assert_allclose(r.q, c.q[0], rtol=0, atol=1e-12)
                assert r.pitch == pytest.approx(c.pitch[0], abs=1e-12)
                assert r.hand_pitch == pytest.approx(c.hand_pitch[0], abs=1e-12)


def test_planar_forward_kinematics_is_the_dh_chain(arm):
    q = random_configs(arm, 1000, seed=5)
    pa = ik_closed_form.planar_arm(arm)
    np.testing.assert_allclose(ik_closed_form.tip_positions(pa, q), tip_position(arm, q), atol=1e-14)



def test_numerical_round_trip_10000_batch(arm):
    q_true = random_configs(arm, 10_000, seed=6)
    targets = tip_position(arm, q_true)
    q, res, conv = ik_numerical.solve_batch(arm, targets)
    err = np.linalg.norm(tip_position(arm, q) - targets, axis=1)
    assert arm.within_limits(q).all()
    assert np.mean(err < 1e-6) >= 0.999


def test_numerical_round_trip_with_pitch_batch(arm):
    q_true = random_configs(arm, 2000, seed=7)
    targets = tip_position(arm, q_true)
    pitch = ik.pointer_pitch(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=pitch, method="numerical")
    assert arm.within_limits(q[ok]).all()
    assert np.mean(ok) >= 0.999
    assert np.max(np.abs(wrap(ik.pointer_pitch(arm, q[ok]) - pitch[ok]))) < 1e-6


def test_numerical_scalar_solve_subset(arm):
    """The scalar numerical path on a seeded subset of 1,000 (the 10,000 round trip runs in the batch test)."""
    q_true = random_configs(arm, 1000, seed=8)
    targets = tip_position(arm, q_true)
    results = [ik.solve(arm, t, method="numerical") for t in targets]
    assert all(arm.within_limits(r.q) for r in results)
    ok = np.array([r.ok and r.error < 1e-6 for r in results])
    assert ok.mean() >= 0.999


def test_closed_form_and_numerical_agree_where_both_succeed(arm):
    q_true = random_configs(arm, 300, seed=9)
    targets = tip_position(arm, q_true)
    pitch = ik.pointer_pitch(arm, q_true)
    for t, p in zip(targets, pitch):
        a = ik.solve(arm, t, pitch=p, method="closed_form")
        b = ik.solve(arm, t, pitch=p, method="numerical")
        if a.ok and b.ok:
            np.testing.assert_allclose(tip_position(arm, a.q), tip_position(arm, b.q), atol=1e-6)
            assert abs(wrap(a.pitch - b.pitch)) < 1e-6


def test_reachability_verdicts_agree_on_the_table(arm):
    """On a grid over the table plane the closed form says 'reachable' exactly where the numerical solver
    (with 32 random restarts) reaches the point: the closed form misses no solutions and invents none."""
    xs = np.arange(-0.30, 0.301, 0.02)
    grid = np.array([[x, y, 0.0] for x in xs for y in xs])
    _, ok_cf = ik.solve_many(arm, grid, method="closed_form")
    _, res, ok_num = ik_numerical.solve_batch(arm, grid)
    assert ok_cf.sum() > 100
    disagree = np.flatnonzero(ok_cf != ok_num)
    # A numerical miss of a reachable point is possible in principle; a numerical success the closed form
    # calls unreachable would be a closed-form bug.
    assert not np.any(ok_num & ~ok_cf), grid[ok_num & ~ok_cf]
    assert disagree.size <= 2, grid[disagree]


def test_steepest_rule_points_straight_down_in_the_middle_of_the_table_band():
    arm = load_arm("arpa2018")
    for target in ([0.12, 0.0, 0.0], [0.10, 0.10, 0.0], [0.0, 0.15, 0.0], [0.12, -0.05, 0.01]):
        r = ik.solve(arm, target, pitch=ik.STEEPEST)
        assert r.ok and r.pitch == pytest.approx(-math.pi / 2, abs=1e-9)
        assert ik.lowest_link_height(arm, r.q) == pytest.approx(target[2], abs=1e-12)  # the tip is lowest


def test_steepest_rule_tilts_back_near_the_base_and_forward_far_out():
    arm = load_arm("arpa2018")
    near = ik.solve(arm, [0.065, 0.0, 0.0], pitch=ik.STEEPEST)
    far = ik.solve(arm, [0.19, 0.0, 0.0], pitch=ik.STEEPEST)
    assert near.ok and far.ok
    assert near.pitch < -math.pi / 2 - 0.1  # leaning back towards the base
    assert far.pitch > -math.pi / 2 + 0.1  # tipped forwards


def test_seed_picks_the_nearest_branch():
    arm = load_arm("arpa2018")
    wide = dataclasses.replace(arm, joint_limits=np.radians([[-135, 135], [-45, 45], [-90, 90], [-90, 90], [-90, 90]]))
    target = [0.12 * math.cos(math.pi / 3), 0.12 * math.sin(math.pi / 3), 0.05]  # azimuth 60 deg: base at 60 deg (facing) or -120 deg (leaning back)
    facing = ik.solve(wide, target)
    away = ik.solve(wide, target, q_seed=[math.radians(-120), -0.3, -1.0, -1.0, 0.0])
    assert facing.ok and away.ok
    assert math.degrees(facing.q[0]) == pytest.approx(60, abs=1e-6)
    assert math.degrees(away.q[0]) == pytest.approx(-120, abs=1e-6)


def test_candidates_list_every_branch():
    arm = load_arm("arpa2018")
    c = ik.closed_form_candidates(arm, [0.12, 0.0, 0.05], pitch=-1.2, hand_pitch=-1.7)
    assert c.q.shape == (4, 5) and list(c.base_facing) == [True, True, False, False]
    for q, inl in zip(c.q, c.within_limits):
        if not np.isnan(q).any():
            np.testing.assert_allclose(tip_position(arm, q), [0.12, 0.0, 0.05], atol=1e-12)
            assert inl == bool(arm.within_limits(q))
    free = ik.closed_form_candidates(arm, [0.12, 0.0, 0.05], pitch=-1.2)
    assert len(free.q) >= 1 and arm.within_limits(free.q).all()


@pytest.mark.parametrize(
    "target, phrase",
    [
        ([0.40, 0.0, 0.10], "out of reach by 132 mm"),  # too far: 0.400 m from the shoulder, reach 0.2685 m
        ([0.19, 0.26, 0.0], "out of reach by"),  # the 2018 rig's far corner
        ([0.02, 0.0, 0.0], "needs"),  # too close to the base: a joint limit
        ([0.10, 0.0, -0.20], "out of reach"),  # below the reachable region
    ],
)
def test_unreachable_targets_say_why_and_stay_in_limits(target, phrase):
    arm = load_arm("arpa2018")
    r = ik.solve(arm, target)
    assert not r.ok and phrase in r.reason
    assert r.q.shape == (5,) and arm.within_limits(r.q)
    assert r.error == pytest.approx(np.linalg.norm(tip_position(arm, r.q) - target))
    assert r.error > 1e-3
    q, ok = ik.solve_many(arm, np.array([target]))
    assert not ok[0] and np.isnan(q[0]).all()


def test_behind_the_base_beyond_its_limit():
    arm = load_arm("arpa2018")
    narrow = dataclasses.replace(arm, joint_limits=np.radians([[-45, 45], [-45, 45], [-90, 90], [-90, 90], [-90, 90]]))
    r = ik.solve(narrow, [0.0, 0.12, 0.0])
    assert not r.ok and "base_yaw" in r.reason and narrow.within_limits(r.q)


def test_shoulder_limit_reason():
    arm = load_arm("arpa2018")
    r = ik.solve(arm, [0.22, 0.0, -0.02])  # within the links' reach (0.244 m from the shoulder), low and far
    assert not r.ok and "needs shoulder at" in r.reason and "limit 45 deg" in r.reason
    assert arm.within_limits(r.q)
    fixed = ik.solve(arm, [0.15, 0.0, 0.05], pitch=0.0, hand_pitch=0.0)
    assert not fixed.ok and "needs elbow at" in fixed.reason and arm.within_limits(fixed.q)


def test_offset_cylinder_reason():
    arm = load_arm("report2018")
    r = ik.solve(arm, [0.0, 0.01, 0.1])
    assert not r.ok and "shoulder offset" in r.reason and arm.within_limits(r.q)


def test_arm_outside_the_closed_form_uses_numerical():
    arm = load_arm("arpa2018")
    alpha = arm.alpha.copy()
    alpha[3] = math.radians(10)  # the wrist axis tilted: no longer four parallel pitch joints
    tilted = dataclasses.replace(arm, alpha=alpha)
    assert ik_closed_form.planar_arm(tilted) is None
    target = tip_position(tilted, [0.3, 0.3, 0.5, 0.4, 0.2])
    r = ik.solve(tilted, target)
    assert r.ok and r.method == "numerical" and r.error < 1e-6
    with pytest.raises(ValueError, match="closed form does not cover"):
        ik.solve(tilted, target, method="closed_form")


def test_pointer_pitch_and_lowest_link():
    arm = load_arm("arpa2018")
    assert ik.pointer_pitch(arm, arm.home) == pytest.approx(math.pi / 2)
    assert ik.lowest_link_height(arm, arm.home) == pytest.approx(0.086)
    r = ik.solve(arm, [0.12, 0.0, 0.0], pitch=-math.pi / 2)
    assert ik.lowest_link_height(arm, r.q) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(target_xyz=[np.nan, 0, 0]), "NaN"),
        (dict(target_xyz=[0.1, 0.0]), "shape"),
        (dict(target_xyz=[[0.1, 0.0, 0.0]]), "shape"),
        (dict(target_xyz=[0.1, 0, 0], pitch=np.inf), "finite"),
        (dict(target_xyz=[0.1, 0, 0], pitch="down"), "pitch"),
        (dict(target_xyz=[0.1, 0, 0], method="fast"), "unknown method"),
        (dict(target_xyz=[0.1, 0, 0], q_seed=[0, 0, 0]), "5 joint angles"),
        (dict(target_xyz=[0.1, 0, 0], q_seed=[np.nan] * 5), "NaN"),
        (dict(target_xyz=[0.1, 0, 0], hand_pitch=0.3), "needs the closed form and a pitch"),
    ],
)
def test_bad_input_raises(kwargs, match):
    arm = load_arm("arpa2018")
    with pytest.raises(ValueError, match=match):
        ik.solve(arm, **kwargs)


def test_bad_batch_input_raises():
    arm = load_arm("arpa2018")
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        ik.solve_many(arm, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        ik.solve_many(arm, np.array([[0.1, 0.0, np.inf]]))
    with pytest.raises(ValueError, match="pitch"):
        ik.solve_many(arm, np.zeros((4, 3)), pitch=np.zeros(3))
    with pytest.raises(ValueError, match="ArmModel"):
        ik.solve("arpa2018", [0.1, 0, 0])
    q, ok = ik.solve_many(arm, np.zeros((0, 3)))
    assert q.shape == (0, 5) and ok.shape == (0,)


def test_main_runs(capsys):
    ik.main()
    assert "IKResult" in capsys.readouterr().out
