"""Inverse kinematics (arpa.ik): FK round trips on seeded random poses for both arms, the rules at a given
pitch and the steepest rule, honest reasons for unreachable targets, the numerical solver, bad input."""

import dataclasses
import math

import numpy as np
import pytest

from arpa import ik
from arpa.ik import numerical, planar, rules
from arpa.kinematics import tip_position
from arpa.model import load_arm

ARMS = ["arpa2018", "report2018"]


def random_configs(arm, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (n, arm.n_joints))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def usable(arm, target):
    return [b for b in planar.branches(arm.planar, target) if b.fits]


def hand_postures(pa, branches, pitch, hand):
    """Every posture with the pointer at `pitch` and the hand link at pitch `hand` (rad): steps 2-4 of lesson
    04 (pointer joint, wrist, law of cosines), written here from the planar primitives."""
    out = []
    for b in branches:
        thetas = (planar.mirror(b.sigma, hand), planar.mirror(b.sigma, pitch) - pa.sign * pa.tool_offset)
        wrist = b.w - planar.chain_end(pa.lengths[2:], thetas)
        for aim, bend in planar.curl(pa.lengths[:2], wrist):
            out.append(rules.posture(pa, b, (aim, aim + bend) + thetas))
    return out


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return load_arm(request.param)


def test_planar_forward_kinematics_is_the_dh_chain(arm):
    """The arm plane's chain end, turned by the base and shifted by the lateral offset, is the D-H tip."""
    q = random_configs(arm, 500, seed=5)
    pa = arm.planar
    ends = np.array(
        [
            complex(pa.radial, pa.height) + planar.chain_end(pa.lengths, planar.link_angles(pa, row))
            for row in q.tolist()
        ]
    )
    psi = q[:, 0] + pa.offsets[0]
    tips = np.column_stack(
        [
            ends.real * np.cos(psi) - pa.lateral * np.sin(psi),
            ends.real * np.sin(psi) + pa.lateral * np.cos(psi),
            ends.imag,
        ]
    )
    np.testing.assert_allclose(tips, tip_position(arm, q), atol=1e-14)
    back = np.array([planar.joints(pa, row[0], planar.link_angles(pa, row)) for row in q.tolist()])
    np.testing.assert_allclose(back, q, atol=1e-12)  # joints() inverts link_angles() within the limits


def test_round_trip_with_the_pitch_given(arm):
    q_true = random_configs(arm, 2000, seed=1)
    targets, pitch = tip_position(arm, q_true), ik.pointer_pitch(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=pitch)
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9
    assert np.max(np.abs(wrap(ik.pointer_pitch(arm, q) - pitch))) < 1e-9


def test_single_solve_with_the_pitch_given(arm):
    q_true = random_configs(arm, 200, seed=4)
    for t, p in zip(tip_position(arm, q_true), ik.pointer_pitch(arm, q_true)):
        r = ik.solve(arm, t, pitch=p)
        assert r.ok and r.method == "closed_form" and r.reason == "" and arm.within_limits(r.q)
        assert np.linalg.norm(tip_position(arm, r.q) - t) < 1e-9 and r.error < 1e-9
        assert abs(wrap(r.pitch - p)) < 1e-9 and abs(wrap(ik.pointer_pitch(arm, r.q) - p)) < 1e-9


def test_round_trip_default_rule_10000(arm):
    q_true = random_configs(arm, 10_000, seed=3)
    targets = tip_position(arm, q_true)
    q, ok = ik.solve_many(arm, targets)
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9


def test_round_trip_steepest_rule(arm):
    targets = tip_position(arm, random_configs(arm, 150, seed=6))
    q, ok = ik.solve_many(arm, targets, pitch=ik.STEEPEST)
    assert ok.all() and arm.within_limits(q).all()
    assert np.max(np.linalg.norm(tip_position(arm, q) - targets, axis=1)) < 1e-9


def test_the_hand_rule_leaves_the_most_room(arm):
    """At a given pitch no hand pitch of a fine sweep leaves more room than the one the rule chose."""
    pa = arm.planar
    q_true = random_configs(arm, 40, seed=7)
    sweep = np.radians(np.arange(-180.0, 180.0, 0.25))
    for t, p in zip(tip_position(arm, q_true).tolist(), ik.pointer_pitch(arm, q_true)):
        chosen = rules.at_pitch(pa, usable(arm, t), p)
        rooms = [x.room for h in sweep for x in hand_postures(pa, usable(arm, t), p, h)]
        assert chosen.room >= max(rooms) - math.radians(0.05)


def test_solve_and_solve_many_agree(arm):
    targets = np.vstack([tip_position(arm, random_configs(arm, 150, seed=10)), [[0.12, 0.02, 0.0]]])
    for rule in (None, ik.STEEPEST, -1.2):
        q, ok = ik.solve_many(arm, targets[:40] if rule is not None else targets, pitch=rule)
        for k, t in enumerate(targets[: len(q)]):
            r = ik.solve(arm, t, pitch=rule)
            assert r.ok == ok[k]
            if r.ok:
                np.testing.assert_allclose(r.q, q[k], rtol=0, atol=1e-12)


def test_numerical_round_trip_batch(arm):
    targets = tip_position(arm, random_configs(arm, 2000, seed=6))
    q, res, conv = numerical.solve_batch(arm, targets)
    err = np.linalg.norm(tip_position(arm, q) - targets, axis=1)
    assert arm.within_limits(q).all() and np.mean(err < 1e-6) >= 0.999 and np.all(err[conv] < 1e-9)


def test_numerical_round_trip_with_pitch(arm):
    q_true = random_configs(arm, 1000, seed=7)
    targets, pitch = tip_position(arm, q_true), ik.pointer_pitch(arm, q_true)
    q, ok = ik.solve_many(arm, targets, pitch=pitch, method="numerical")
    assert np.mean(ok) >= 0.999 and arm.within_limits(q[ok]).all()
    assert np.max(np.abs(wrap(ik.pointer_pitch(arm, q[ok]) - pitch[ok]))) < 1e-6


def test_numerical_single_solve_and_agreement_with_the_closed_form(arm):
    q_true = random_configs(arm, 150, seed=9)
    for t, p in zip(tip_position(arm, q_true), ik.pointer_pitch(arm, q_true)):
        a, b = ik.solve(arm, t, pitch=p), ik.solve(arm, t, pitch=p, method="numerical")
        assert a.ok and b.ok and b.method == "numerical" and arm.within_limits(b.q)
        np.testing.assert_allclose(tip_position(arm, b.q), tip_position(arm, a.q), atol=1e-6)
        assert abs(wrap(a.pitch - b.pitch)) < 1e-6


def test_reachability_verdicts_agree_with_the_numerical_solver_on_the_table(arm):
    """On a table grid the default rule says 'unreachable' nowhere the numerical solver (with 32 random
    restarts) reaches: the rule misses no reachable point."""
    xs = np.arange(-0.30, 0.301, 0.02)
    grid = np.array([[x, y, 0.0] for x in xs for y in xs])
    _, ok_cf = ik.solve_many(arm, grid)
    _, _, ok_num = numerical.solve_batch(arm, grid)
    assert ok_cf.sum() > 100
    assert not np.any(ok_num & ~ok_cf), grid[ok_num & ~ok_cf]
    assert np.sum(ok_cf != ok_num) <= 2, grid[ok_cf != ok_num]


def test_steepest_rule_points_straight_down_in_the_middle_of_the_table_band():
    arm = load_arm("arpa2018")
    for target in ([0.12, 0.0, 0.0], [0.10, 0.10, 0.0], [0.0, 0.15, 0.0], [0.12, -0.05, 0.01]):
        r = ik.solve(arm, target, pitch=ik.STEEPEST)
        assert r.ok and r.pitch == pytest.approx(-math.pi / 2, abs=1e-9)
        assert ik.lowest_link_height(arm, r.q) == pytest.approx(target[2], abs=1e-12)  # the tip is lowest


def test_steepest_rule_tilts_back_near_the_base_and_forward_far_out():
    arm = load_arm("arpa2018")
    pa = arm.planar
    for target, tilt in (([0.065, 0.0, 0.0], -1), ([0.19, 0.0, 0.0], 1)):
        r = ik.solve(arm, target, pitch=ik.STEEPEST)
        assert r.ok and tilt * (r.pitch + math.pi / 2) > 0.1
        steeper = rules.at_pitch(pa, usable(arm, target), r.pitch - tilt * math.radians(0.5))
        assert steeper is None or steeper.room < rules.COMFORT
        assert rules.at_pitch(pa, usable(arm, target), r.pitch).room >= rules.COMFORT


def test_a_seed_picks_the_nearest_branch():
    arm = load_arm("arpa2018")
    wide = dataclasses.replace(arm, joint_limits=np.radians([[-135, 135], [-45, 45]] + [[-90, 90]] * 3))
    target = [0.12 * math.cos(math.pi / 3), 0.12 * math.sin(math.pi / 3), 0.05]  # azimuth 60 deg
    facing = ik.solve(wide, target)
    away = ik.solve(wide, target, q_seed=[math.radians(-120), -0.3, -1.0, -1.0, 0.0])
    assert facing.ok and away.ok
    assert math.degrees(facing.q[0]) == pytest.approx(60, abs=1e-6)
    assert math.degrees(away.q[0]) == pytest.approx(-120, abs=1e-6)


def test_every_branch_at_a_pitch_and_hand_pitch_reaches_the_target():
    arm = load_arm("arpa2018")
    found = hand_postures(arm.planar, planar.branches(arm.planar, [0.12, 0.0, 0.05]), -1.2, -1.7)
    ways = [(p.branch.sigma, p.thetas[1] - p.thetas[0] > 0) for p in found]
    assert ways == [(1, True), (1, False), (-1, True), (-1, False)]
    for p in found:
        np.testing.assert_allclose(tip_position(arm, p.q), [0.12, 0.0, 0.05], atol=1e-12)
        base_inside = arm.joint_limits[0, 0] <= p.q[0] <= arm.joint_limits[0, 1]
        assert (p.room >= 0 and base_inside) == bool(arm.within_limits(p.q))
        assert p.pitches(arm.planar) == pytest.approx((-1.2, -1.7), abs=1e-12)


@pytest.mark.parametrize(
    "target, phrase",
    [
        ([0.40, 0.0, 0.10], "out of reach by 132 mm"),  # 0.400 m from the shoulder, reach 0.2685 m
        ([0.19, 0.26, 0.0], "out of reach by 65 mm"),  # the 2018 rig's far corner
        ([0.02, 0.0, 0.0], "needs "),  # too close to the base: a joint limit
        ([0.10, 0.0, -0.20], "out of reach by"),  # below the reachable region
    ],
)
def test_unreachable_targets_say_why_and_stay_in_limits(target, phrase):
    arm = load_arm("arpa2018")
    r = ik.solve(arm, target)
    assert not r.ok and phrase in r.reason
    assert r.q.shape == (5,) and arm.within_limits(r.q)
    assert r.error == pytest.approx(np.linalg.norm(tip_position(arm, r.q) - target)) and r.error > 1e-3
    q, ok = ik.solve_many(arm, np.array([target]))
    assert not ok[0] and np.isnan(q[0]).all()


def test_limit_reasons():
    arm = load_arm("arpa2018")
    low_far = ik.solve(arm, [0.22, 0.0, -0.02])  # within the links' reach (0.244 m from the shoulder)
    assert not low_far.ok and "needs shoulder at" in low_far.reason and "limit 45.0 deg" in low_far.reason
    level = ik.solve(arm, [0.03, 0.0, 0.03], pitch=0.0)  # pointing outwards, close to the base and low
    assert not level.ok and "needs elbow at" in level.reason and arm.within_limits(level.q)
    narrow = dataclasses.replace(arm, joint_limits=np.radians([[-45, 45], [-45, 45]] + [[-90, 90]] * 3))
    behind = ik.solve(narrow, [0.0, 0.12, 0.0])
    assert not behind.ok and "needs base_yaw at 90.0 deg, limit 45.0 deg" in behind.reason
    assert narrow.within_limits(behind.q)
    up = ik.solve(arm, [0.25, 0.0, 0.086], pitch=math.pi / 2)  # the pointer joint would be 0.252 m out
    assert not up.ok and "out of reach at pitch 90 deg" in up.reason


def test_offset_cylinder_reason():
    arm = load_arm("report2018")
    assert arm.planar.lateral == pytest.approx(0.03)
    r = ik.solve(arm, [0.0, 0.01, 0.1])
    assert not r.ok and "too close to the base axis: the 30 mm shoulder offset" in r.reason
    assert arm.within_limits(r.q)


def test_arm_outside_the_closed_form_uses_numerical():
    arm = load_arm("arpa2018")
    alpha = arm.alpha.copy()
    alpha[3] = math.radians(10)  # the wrist axis tilted: no longer four parallel pitch joints
    tilted = dataclasses.replace(arm, alpha=alpha)
    assert tilted.planar is None and "not all parallel" in planar.why_not_planar(tilted)
    target = tip_position(tilted, [0.3, 0.3, 0.5, 0.4, 0.2])
    r = ik.solve(tilted, target)
    assert r.ok and r.method == "numerical" and r.error < 1e-6
    q, ok = ik.solve_many(tilted, np.array([target]), pitch=ik.STEEPEST)
    assert ok[0] and np.linalg.norm(tip_position(tilted, q[0]) - target) < 1e-6
    with pytest.raises(ValueError, match="closed form does not cover"):
        ik.solve(tilted, target, method="closed_form")


def test_numerical_method_reads_steepest_as_straight_down_first():
    arm = load_arm("arpa2018")
    r = ik.solve(arm, [0.12, 0.0, 0.0], pitch=ik.STEEPEST, method="numerical")
    assert r.ok and r.method == "numerical" and r.pitch == pytest.approx(-math.pi / 2, abs=1e-6)
    targets = np.array([[0.12, 0.0, 0.0], [0.0, 0.1, 0.25]])
    q, ok = ik.solve_many(arm, targets, pitch=ik.STEEPEST, method="numerical")
    assert ok.all() and arm.within_limits(q).all()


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
        (dict(target_xyz="here"), "numbers"),
        (dict(target_xyz=[0.1, 0, 0], pitch=np.inf), "finite"),
        (dict(target_xyz=[0.1, 0, 0], pitch="down"), "unknown pitch rule 'down'"),
        (dict(target_xyz=[0.1, 0, 0], pitch=[0.1, 0.2]), "one angle"),
        (dict(target_xyz=[0.1, 0, 0], pitch=None, q_seed="home"), "numbers"),
        (dict(target_xyz=[0.1, 0, 0], method="fast"), "unknown method"),
        (dict(target_xyz=[0.1, 0, 0], q_seed=[0, 0, 0]), "5 joint angles"),
        (dict(target_xyz=[0.1, 0, 0], q_seed=[np.nan] * 5), "NaN"),
    ],
)
def test_bad_input_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ik.solve(load_arm("arpa2018"), **kwargs)


def test_bad_batch_input_raises():
    arm = load_arm("arpa2018")
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        ik.solve_many(arm, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        ik.solve_many(arm, np.array([[0.1, 0.0, np.inf]]))
    with pytest.raises(ValueError, match="pitch"):
        ik.solve_many(arm, np.zeros((4, 3)), pitch=np.zeros(3))
    with pytest.raises(ValueError, match="unknown pitch rule"):
        ik.solve_many(arm, np.zeros((2, 3)), pitch="lowest")
    with pytest.raises(ValueError, match="ArmModel"):
        ik.solve("arpa2018", [0.1, 0, 0])
    q, ok = ik.solve_many(arm, np.zeros((0, 3)))
    assert q.shape == (0, 5) and ok.shape == (0,)


def test_mains_run(capsys):
    for module in (ik, rules):
        module.main()
    out = capsys.readouterr().out
    assert "IKResult(ok=True" in out and "out of reach" in out and "hand pitch" in out
