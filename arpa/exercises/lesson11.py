"""Checks of lesson 11 (trajectories): the synchronised trapezoid's timing, its time scaling, and the joint
poses of a straight descent.

Each check runs the student's function on seeded random cases plus edge cases against the package's tested
version (``arpa.motion.move_timing_ms``, ``arpa.motion.scaling_fraction``, ``arpa.touch_plan.line_poses``).
When answers are wrong, the first known mistake that reproduces all of them is named; otherwise the feedback
says what kind of case goes wrong first. No expected value is shown.
"""

from __future__ import annotations

import math

import numpy as np

from arpa.exercises.core import Wrong, call_at, exercise, explained, rng_for, wrong_at
from arpa.kinematics import tip_position
from arpa.model import load_arm
from arpa.motion import move_timing_ms, scaling_fraction
from arpa.touch_plan import line_poses, plan_touch

N_JOINTS = 5


def first_mistake(got, cases, mistakes, same) -> None:
    """Raise Wrong with the message of the first mistake whose answers equal got on every case (cases are
    (tag, args) pairs; ``arpa.exercises.core.explained``)."""
    message = explained(mistakes, [args for _, args in cases], got, same)
    if message is not None:
        raise Wrong(message)


def where_wrong(good, cases, what: str) -> Wrong:
    """A Wrong saying how many cases are right and the kind (tag) of the first wrong one."""
    return Wrong(f"{wrong_at(cases, good, what)}; the first wrong one is {cases[good.index(False)][0]}")


# --- exercise 11.1: the synchronised trapezoid's duration and ramp -----------------------------------


def timing_cases(rng: np.random.Generator, n: int = 12) -> list:
    """Moves (tag, (start_us, target_us, speed_us_s, accel_us_s2)): n random ones, then the edge cases."""
    cases = []
    for _ in range(n):
        start, target = rng.integers(700, 2300, (2, N_JOINTS))
        speed, accel = rng.integers(300, 3000, N_JOINTS), rng.integers(2000, 60000, N_JOINTS)
        down = int(np.sum(target < start))
        cases.append(
            (f"a random move, {down} of its {N_JOINTS} joints moving down", (start, target, speed, accel))
        )
    home, one = np.full(N_JOINTS, 1472), np.eye(N_JOINTS, dtype=np.int64)
    speed, accel = np.full(N_JOINTS, 1547), np.array([30933, 15467, 30933, 41244, 41244])
    short = home + 12 * one[1] - 5 * one[2]
    mixed = (np.array([1547, 5000, 1547, 1547, 1547]), np.array([60000, 2000, 30933, 41244, 41244]))
    return cases + [
        ("a move to where the joints already are", (home, home, speed, accel)),
        ("a short move that never reaches cruise speed", (home, short, speed, accel)),
        (
            "a joint limited by its speed and another by its acceleration",
            (home, home + 900 * one[0] + 300 * one[1], *mixed),
        ),
        ("a long move of the shoulder", (home, home - 460 * one[1], speed, accel)),
    ]


def own_trapezoids(start, target, speed, accel):
    """Mistake model: each joint's own shortest trapezoid, the longest of them."""
    each = [move_timing_ms([s], [t], [v], [a]) for s, t, v, a in zip(start, target, speed, accel)]
    return max(each)


def always_trapezoid(start, target, speed, accel):
    """Mistake model: ramp = ceil(A / U), T = U + ramp, even when the ramp is longer than U."""
    d = np.abs(np.asarray(target) - start)
    cruise = int(((d * 1000 + speed - 1) // speed).max())
    area = int(((d * 10**6 + accel - 1) // accel).max())
    ramp = -(-area // cruise) if cruise else 0
    return cruise + ramp, ramp


def rounded_down(start, target, speed, accel):
    """Mistake model: every division rounded down."""
    d = np.abs(np.asarray(target) - start)
    cruise, area = int((d * 1000 // speed).max()), int((d * 10**6 // accel).max())
    if area == 0 or cruise == 0:
        return cruise, 0
    ramp = area // cruise
    if ramp > cruise:
        ramp = cruise = math.isqrt(area)
    return cruise + ramp, ramp


def signed_distances(start, target, speed, accel):
    """Mistake model: D = target - start without abs, so a joint moving down counts for nothing; None
    (any answer) when no joint moves up: what the formulas give then depends on how they are written."""
    d = np.asarray(target) - start
    return move_timing_ms(np.zeros_like(d), np.maximum(d, 0), speed, accel) if np.any(d > 0) else None


def speed_over_accel(start, target, speed, accel):
    """Mistake model: the ramp of the slowest joint reaching its own speed limit, v / a."""
    d = np.abs(np.asarray(target) - start)
    need = (d * 1000 + speed - 1) // speed
    j = int(np.argmax(need))
    ramp = int(math.ceil(1000 * speed[j] / accel[j])) if need[j] else 0
    return int(need[j]) + ramp, ramp


TIMING_MISTAKES = [
    (
        own_trapezoids,
        "each joint's own shortest trapezoid: the joints then ramp at different times and do not arrive "
        "together; all joints share one time scaling, set by U = the largest D/v and A = the largest D/a",
    ),
    (
        always_trapezoid,
        "a short move gets a ramp longer than its cruise: when ceil(A / U) > U there is no time at cruise "
        "speed, and the move is a triangle, ramp = ceil(sqrt(A))",
    ),
    (rounded_down, "rounded down: round U, A, the ramp and the square root up, or a joint exceeds a limit"),
    (
        signed_distances,
        "a joint moving down (target below start) is timed as if it did not move: the time depends on the "
        "distance |target - start|",
    ),
    (
        speed_over_accel,
        "ramp = v / a is the time one joint needs to reach its own speed limit; with one shared time scaling "
        "the ramp is A / U (A = the largest D/a, U = the largest D/v)",
    ),
    (
        lambda s, t, v, a: tuple(x / 1000 for x in move_timing_ms(s, t, v, a)),
        "looks like seconds: the firmware counts whole milliseconds",
    ),
]


@exercise("11", "synced_timing", answer="synced_timing")
def synced_timing(student):
    """student(start_us, target_us, speed_us_s, accel_us_s2) -> (duration_ms, ramp_ms), whole ms."""
    cases = timing_cases(rng_for("11", "synced_timing"))
    got = [call_at(tag, student, *(np.copy(a) for a in args)) for tag, args in cases]
    if any(np.shape(g) != (2,) for g in got):
        raise Wrong("return two numbers: (duration_ms, ramp_ms) of the whole move, not one per joint")
    got = [tuple(float(v) for v in g) for g in got]
    good = [g == tuple(map(float, move_timing_ms(*args))) for g, (_, args) in zip(got, cases)]
    if all(good):
        return
    first_mistake(got, cases, TIMING_MISTAKES, lambda g, m: m is None or np.allclose(g, m, rtol=0, atol=1e-9))
    if not all(v == round(v) for g in got for v in g):
        raise Wrong("the times have fractions of a millisecond: the firmware rounds them up to whole ms")
    raise where_wrong(good, cases, "the timing")


# --- exercise 11.2: the trapezoid's time scaling -----------------------------------------------------


def scaling_reference(duration_ms, ramp_ms, elapsed_ms) -> float:
    """s(t) of the law: n / m of ``scaling_fraction``, 1 once the move is over."""
    if duration_ms <= 0 or elapsed_ms >= duration_ms:
        return 1.0
    n, m = scaling_fraction(duration_ms, ramp_ms, elapsed_ms)
    return n / m


def scaling_cases(rng: np.random.Generator, n: int = 15) -> list:
    """(tag, (duration_ms, ramp_ms, elapsed_ms)): n random times in every phase, then the edge cases."""
    cases = []
    for k in range(n):
        total = int(rng.integers(200, 3000))
        ramp = int(rng.integers(20, total // 2 + 1))
        phase = [(0, ramp), (ramp, total - ramp), (total - ramp, total)][k % 3]
        t = int(rng.integers(phase[0], max(phase[0] + 1, phase[1])))
        tag = ["accelerating", "cruising", "decelerating"][k % 3]
        cases.append((f"a time while {tag}", (total, ramp, t)))
    return cases + [
        ("the start of the move", (1000, 150, 0)),
        ("the end of the acceleration", (1000, 150, 150)),
        ("the start of the deceleration", (1000, 150, 850)),
        ("a triangle's middle (no cruise)", (400, 200, 200)),
        ("no acceleration limit (ramp 0): constant speed", (1000, 0, 330)),
        ("the end of the move", (1000, 150, 1000)),
        ("a frame after the end of the move", (1000, 150, 1020)),
    ]


def piecewise(accelerate, cruise, decelerate, clamp=True):
    """Mistake model from the three phases' formulas f(t, T, r, u)."""

    def s(total, ramp, t):
        if clamp and t >= total:
            return 1.0
        u = total - ramp
        if t < ramp:
            return accelerate(t, total, ramp, u)
        if t <= u:
            return cruise(t, total, ramp, u)
        return decelerate(t, total, ramp, u)

    return s


def right_acc(t, total, r, u):  # the right phases, to build the mistakes from
    return t * t / (2 * r * u)


def right_cruise(t, total, r, u):
    return (2 * t - r) / (2 * u)


def right_dec(t, total, r, u):
    return 1 - (total - t) ** 2 / (2 * r * u)


SCALING_MISTAKES = [
    (
        lambda T, r, t: min(t / T, 1.0),
        "that is constant speed, t / T: the speed then steps at the start and end",
    ),
    (
        piecewise(right_acc, lambda t, T, r, u: t / u, right_dec),
        "the cruise is off by half a ramp: the acceleration covered only half the distance cruising would "
        "have, so s = (2 t - ramp) / (2 u) there",
    ),
    (
        piecewise(right_acc, right_cruise, lambda t, total, r, u: (total - t) ** 2 / (2 * r * u)),
        "the deceleration is mirrored but not flipped: it ends at 1, so s = 1 - (T - t)^2 / (2 ramp u)",
    ),
    (
        piecewise(lambda t, T, r, u: t * t / (2 * r * r), right_cruise, right_dec),
        "the acceleration does not meet the cruise: its peak speed must be the cruise speed 1 / u, so "
        "s = t^2 / (2 ramp u)",
    ),
    (
        piecewise(right_acc, right_cruise, right_dec, clamp=False),
        "after the end of the move s must stay 1: the joints stay at the target",
    ),
    (
        piecewise(
            lambda t, total, r, u: t * t // (2 * r * u),
            lambda t, total, r, u: (2 * t - r) // (2 * u),
            lambda t, total, r, u: 1 - (total - t) ** 2 // (2 * r * u),
        ),
        "s comes out 0 or 1: // rounds the share down to a whole number; s is a fraction, n / m (the "
        "firmware keeps n and m apart and divides the pulse change by m, but s itself is n / m)",
    ),
]


@exercise("11", "time_scaling", answer="time_scaling")
def time_scaling(student):
    """student(duration_ms, ramp_ms, elapsed_ms) -> s in 0..1, the share of the way covered."""
    cases = scaling_cases(rng_for("11", "time_scaling"))
    got = [call_at(tag, student, *args) for tag, args in cases]
    if any(np.ndim(g) != 0 for g in got):
        raise Wrong("return one number s, the share of the way every joint has covered")
    got = [float(g) for g in got]
    good = [abs(g - scaling_reference(*args)) <= 1e-12 for g, (_, args) in zip(got, cases)]
    if all(good):
        return
    first_mistake(got, cases, SCALING_MISTAKES, lambda g, m: abs(g - m) <= 1e-12)
    raise where_wrong(good, cases, "s")


# --- exercise 11.3: the joint poses of a straight descent ------------------------------------------


def descent_cases(rng: np.random.Generator, n: int = 10) -> list:
    """(tag, (arm, top_xyz, bottom_xyz, pitch, n, q_seed)) on the course's arm: random table points,
    descents of 2 to 6 cm in 1 to 4 steps."""
    arm, cases = load_arm("arpa2018"), []
    while len(cases) < n:
        r, a = rng.uniform(0.08, 0.17), rng.uniform(-1.0, 1.0)
        height = float(rng.uniform(0.02, 0.06))
        plan = plan_touch(arm, (r * math.cos(a), r * math.sin(a)), arm.home, approach_height=height)
        if plan.ok:
            top, bottom = tip_position(arm, plan.q_approach), tip_position(arm, plan.q_touch)
            steps = 1 + len(cases) % 4
            tag = f"a descent of {height * 100:.0f} cm in {steps} steps"
            cases.append((tag, (arm, top, bottom, plan.pitch, steps, plan.q_approach)))
    return cases


def poses_from(arm, top, bottom, pitch, seed, fractions):
    return np.array(line_poses(arm, top, top + (bottom - top) * fractions[-1], pitch, len(fractions), seed))


DESCENT_MISTAKES = [
    (
        lambda arm, a, b, pitch, n, seed: np.array([seed, *line_poses(arm, a, b, pitch, n, seed)[:-1]]),
        "the first pose is the top, where the arm already is, and the bottom is missing: give the poses "
        "after the top, at k / n of the way for k = 1..n, the last one at the bottom",
    ),
    (
        lambda arm, a, b, pitch, n, seed: np.array(line_poses(arm, a, b, pitch, n, seed))[::-1],
        "the poses run from the bottom up: the descent starts at the top",
    ),
    (
        lambda arm, a, b, pitch, n, seed: poses_from(arm, a, b, pitch, seed, np.arange(1, n + 1) / (n + 1)),
        "the steps are k / (n + 1) of the way: n steps of 1 / n each end at the bottom",
    ),
]


@exercise("11", "descent_poses", answer="descent_poses")
def descent_poses(student):
    """student(arm, top_xyz, bottom_xyz, pitch, n, q_seed) -> (n, 5) joint poses (rad) along the line."""
    cases = descent_cases(rng_for("11", "descent_poses"))
    got = [
        call_at(tag, student, args[0], *(np.copy(a) for a in args[1:3]), *args[3:5], np.copy(args[5]))
        for tag, args in cases
    ]
    for g, (_, args) in zip(got, cases):
        if g is None or np.shape(g) != (args[4], N_JOINTS):
            raise Wrong(
                f"return n poses of {N_JOINTS} joint angles, shape (n, {N_JOINTS}), got {np.shape(g)}"
            )
    got = [np.asarray(g, dtype=float) for g in got]
    want = [np.array(line_poses(*args)) for _, args in cases]
    good = [bool(np.allclose(g, w, rtol=0, atol=1e-6)) for g, w in zip(got, want)]
    if all(good):
        return
    first_mistake(got, cases, DESCENT_MISTAKES, lambda g, m: np.allclose(g, m, rtol=0, atol=1e-6))
    tips = [tip_position(args[0], g) for g, (_, args) in zip(got, cases)]
    points = [tip_position(args[0], w) for w, (_, args) in zip(want, cases)]
    if all(np.allclose(t, p, rtol=0, atol=1e-6) for t, p in zip(tips, points)):
        raise Wrong(
            "the tips are at the right points, but the poses are not the ones asked for: is every pose "
            "found at the given pointer pitch (solve(..., pitch=pitch)), seeded with the pose before it?"
        )
    if all(np.allclose(t[:, :2], args[2][:2], atol=1e-4) for t, (_, args) in zip(tips, cases)):
        raise Wrong(
            "the tips are on the vertical line but not at the n equal steps: k / n of the way, k = 1..n"
        )
    raise where_wrong(good, cases, "the poses")
