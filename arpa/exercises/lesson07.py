"""Checks of lesson 07 (synchronization): the motion law the firmware and the twin share, and the tracking
error between two arms with frames matched by their number after each command.

Each check runs the student's function on seeded random cases plus edge cases and compares it with the
package's tested version (``arpa.motion.move_duration_ms``, ``arpa.motion.pulses_at``,
``arpa.mirror.tracking_error``). When answers are wrong, the first known mistake that reproduces all of
them is named; otherwise the feedback says what kind of case goes wrong first. No expected value is shown.
"""

from __future__ import annotations

import numpy as np

from arpa.exercises.core import Wrong, call, close, exercise, rng_for, wrong_at
from arpa.mirror import frames_after, tracking_error
from arpa.motion import FRAME_MS, FRAME_S, Trajectory, move_duration_ms, pulses_at

N_JOINTS = 5
CENTER_US = 1472


def name_the_mistake(got, cases, mistakes, same) -> None:
    """Raise Wrong with the message of the first mistake whose answers equal `got` on every case.
    cases: [(tag, args)]; mistakes: [(fn(*args), message)]; same(got_i, answer) -> bool."""
    for mistake, message in mistakes:
        if all(same(g, mistake(*args)) for g, (_, args) in zip(got, cases)):
            raise Wrong(message)


def where_wrong(good, cases, what: str) -> Wrong:
    """A Wrong saying how many cases are right and the kind (tag) of the first wrong one; good: [bool]."""
    first = cases[good.index(False)][0]
    return Wrong(f"{wrong_at(cases, good, what)}; the first wrong one is {first}")


def numbers(value, what: str, tag: str) -> np.ndarray:
    """One result of the student's as a float array; Wrong if it is not finite numbers."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise Wrong(f"{what} should be numbers, got {type(value).__name__}") from exc
    if not np.all(np.isfinite(arr)):
        raise Wrong(f"{what} contains NaN or infinite values at {tag}")
    return arr


def whole(values, fraction_hint: str) -> None:
    """Wrong(fraction_hint) unless every value is a whole number."""
    if not all(np.all(v == np.round(v)) for v in values):
        raise Wrong(fraction_hint)


# --- exercise 7.1: a coordinated move's duration -----------------------------------------------------


def duration_cases(rng: np.random.Generator, n: int = 12) -> list:
    """Moves (tag, (start_us, target_us, speed_us_s, requested_ms)): n random ones, then the edge cases."""
    cases = []
    for k in range(n):
        start, target = rng.integers(700, 2300, (2, N_JOINTS))
        speed = rng.integers(300, 3000, N_JOINTS)
        requested = int(rng.integers(0, 4000)) if k % 3 == 2 else 0
        tag = "a random move" + (" with a requested duration" if requested else "")
        cases.append((tag, (start, target, speed, requested)))
    home, speed, one = np.full(N_JOINTS, CENTER_US), np.full(N_JOINTS, 1547), np.eye(N_JOINTS, dtype=np.int64)
    return cases + [
        ("a move to where the joints already are", (home, home, speed, 0)),
        ("a pause: no motion, only a requested duration", (home, home, speed, 500)),
        ("a request longer than the speed limits need", (home, home + 60 * one[0], speed, 2000)),
        ("a time of whole milliseconds", (home, home + 500 * one[1], np.full(N_JOINTS, 1000), 0)),
        ("the slowest joint moving to a shorter pulse", (home, home - 800 * one[2] + 90 * one[3], speed, 0)),
    ]


def need_ms(start, target, speed, rounding):
    """Mistake model: each joint's time (ms) at its speed limit, the exact float rounded by `rounding`."""
    return rounding(np.abs(np.asarray(target) - np.asarray(start)) * 1000 / np.asarray(speed))


def per_joint_ms(start, target, speed) -> np.ndarray:
    """Each joint's own duration (ms) at its speed limit, from the package's law."""
    return np.array([move_duration_ms([s], [t], [v]) for s, t, v in zip(start, target, speed)])


DURATION_MISTAKES = [
    (
        lambda s, t, v, r: max(need_ms(s, t, v, np.floor).max(), r),
        (
            "the time is rounded down: the slowest joint then needs a little longer than the move lasts; "
            "round each joint's time up to whole milliseconds (a ceiling)"
        ),
    ),
    (
        lambda s, t, v, r: max(need_ms(s, t, v, np.round).max(), r),
        (
            "the time is rounded to the nearest millisecond: round it up, or the slowest joint needs "
            "longer than the move lasts"
        ),
    ),
    (
        lambda s, t, v, r: max(need_ms(s, t, v, np.floor).max() + 1, r),
        (
            "one millisecond too long when the time is a whole number of milliseconds: floor + 1 is not "
            "a ceiling (and a float division can land just above a whole number: compute in integers)"
        ),
    ),
    (
        lambda s, t, v, r: max(per_joint_ms(s, t, v).min(), r),
        (
            "that is the fastest joint's time: the slowest joint sets the duration, the others slow down to "
            "arrive with it"
        ),
    ),
    (
        lambda s, t, v, r: move_duration_ms(s, t, v) + r,
        "the requested duration is added to the time the speeds need: take whichever of the two is longer",
    ),
    (
        lambda s, t, v, r: move_duration_ms(s, t, v),
        "the requested duration is ignored: a request longer than the speed limits need stretches the move",
    ),
    (
        lambda s, t, v, r: r,
        "that is only the requested duration: the speed limits set the time whenever they need longer",
    ),
    (
        lambda s, t, v, r: max(np.ceil((np.asarray(t) - np.asarray(s)) * 1000 / np.asarray(v)).max(), r),
        "wrong when a joint moves to a shorter pulse: the distance a joint moves is never negative (abs)",
    ),
    (
        lambda s, t, v, r: move_duration_ms(s, t, v, r) / 1000,
        "looks like seconds: the firmware counts whole milliseconds",
    ),
]


@exercise("07", "move_duration", answer="move_duration")
def move_duration(student):
    """student(start_us, target_us, speed_us_s, requested_ms) -> the move's duration in whole ms."""
    cases = duration_cases(rng_for("07", "move_duration"))
    got = [call(student, *(np.copy(a) for a in args[:3]), args[3]) for _, args in cases]
    if any(np.ndim(g) != 0 for g in got):
        raise Wrong(
            "return one duration for the whole move (every joint finishes together), not one per joint"
        )
    got = [numbers(g, "the duration", tag) for g, (tag, _) in zip(got, cases)]
    good = [float(g) == move_duration_ms(*args) for g, (_, args) in zip(got, cases)]
    if all(good):
        return
    name_the_mistake(got, cases, DURATION_MISTAKES, lambda g, m: abs(float(g) - float(m)) < 1e-9)
    whole(
        got,
        "the duration has a fraction of a millisecond: the firmware counts whole milliseconds, so "
        "round each joint's time up",
    )
    raise where_wrong(good, cases, "the duration")


# --- exercise 7.2: the pulses at a given time of a move --------------------------------------------------


def frame_cases(rng: np.random.Generator, n: int = 12) -> tuple[list, list]:
    """(during, ends): cases (tag, (start_us, target_us, duration_ms, elapsed_ms)), n random frames
    inside a move, then the edge cases at its ends."""
    during = []
    for _ in range(n):
        start, target = rng.integers(700, 2300, (2, N_JOINTS))
        duration = int(rng.integers(100, 3000))
        elapsed = FRAME_MS * int(rng.integers(1, (duration - 1) // FRAME_MS + 1))
        during.append(("a frame during a random move", (start, target, duration, elapsed)))
    start, target = np.array([1472, 1000, 2100, 1300, 1700]), np.array([2210, 1545, 900, 1300, 1231])
    ends = [
        ("the moment of the command (no time elapsed)", (start, target, 1234, 0)),
        ("the frame that ends exactly at the move's duration", (start, target, 1240, 1240)),
        ("the first frame after the move's duration", (start, target, 1234, 1240)),
        ("a frame long after the move ended", (start, target, 500, 3000)),
        ("a move of zero duration (already there, or a STOP)", (target, target, 0, FRAME_MS)),
        ("a requested duration with nothing to move", (target, target, 700, 140)),
    ]
    return during, ends


def pulses_rounded(start, target, duration_ms, elapsed_ms, rounding):
    """start + (target - start) * elapsed / duration (us), the fraction dropped by `rounding`, no clamp."""
    start = np.asarray(start, dtype=np.int64)
    return start + rounding((np.asarray(target) - start) * elapsed_ms / duration_ms).astype(np.int64)


def unclamped(start, target, duration_ms, elapsed_ms):
    """The interpolation without holding the target after the move's duration (us)."""
    if duration_ms == 0:
        return pulses_at(start, target, duration_ms, elapsed_ms)
    return pulses_rounded(start, target, duration_ms, elapsed_ms, np.trunc)


DURING_MISTAKES = [
    (
        lambda s, t, d, e: pulses_rounded(s, t, d, e, np.floor),
        (
            "one microsecond off on the joints that move to a shorter pulse: Python's // rounds toward minus "
            "infinity, C's integer division truncates toward zero (np.trunc, or divide the magnitude)"
        ),
    ),
    (
        lambda s, t, d, e: pulses_rounded(s, t, d, e, np.round),
        "rounded to the nearest microsecond: C's integer division truncates toward zero",
    ),
    (
        lambda s, t, d, e: pulses_rounded(s, t, d, e, np.ceil),
        "rounded up: C's integer division truncates toward zero",
    ),
    (
        lambda s, t, d, e: pulses_at(t, s, d, e),
        "start and target are swapped: with no time elapsed the joints are at the start",
    ),
]

END_MISTAKES = [
    (
        unclamped,
        (
            "past the move's duration the pulses overshoot the target: once elapsed_ms >= duration_ms every "
            "joint is at its target"
        ),
    ),
]


def check_pulses(student, cases, mistakes) -> None:
    """Run the student's pulses on one group of cases; Wrong naming the mistake if any is wrong."""
    got = [call(student, np.copy(args[0]), np.copy(args[1]), *args[2:]) for _, args in cases]
    for g in got:
        if np.shape(g) != (N_JOINTS,):
            raise Wrong(f"return one pulse width per joint, shape ({N_JOINTS},), got shape {np.shape(g)}")
    got = [numbers(g, "the pulses", tag) for g, (tag, _) in zip(got, cases)]
    good = [bool(np.array_equal(g, pulses_at(*args))) for g, (_, args) in zip(got, cases)]
    if all(good):
        return
    whole(
        got,
        "the pulses have fractions of a microsecond: the firmware works in whole microseconds, and "
        "its integer division drops the fraction",
    )
    name_the_mistake(got, cases, mistakes, np.array_equal)
    raise where_wrong(good, cases, "your function")


@exercise("07", "frame_pulses", answer="frame_pulses")
def frame_pulses(student):
    """student(start_us, target_us, duration_ms, elapsed_ms) -> (n,) whole-microsecond pulses, as the
    firmware computes them; the frames during a move are checked first, then the ends of a move."""
    during, ends = frame_cases(rng_for("07", "frame_pulses"))
    check_pulses(student, during, DURING_MISTAKES)
    check_pulses(student, ends, END_MISTAKES)


# --- exercise 7.3: tracking error, frames matched by their number after each command -----------------


def recorded(rng: np.random.Generator, lengths, at_sample: int | None = None) -> tuple[Trajectory, list]:
    """A per-frame trajectory (random walk, rad) on a clock of random phase, and its command times (s): a
    few frames before the first command, then lengths[i] frames after command i. Command at_sample is
    given at the very time of a frame (that frame was sent before it)."""
    traj, times = Trajectory(N_JOINTS), []
    t, q = rng.uniform(0, 100), rng.uniform(-1, 1, N_JOINTS)
    for i, k in enumerate([int(rng.integers(1, 4))] + list(lengths)):
        if i > 0:
            times.append(t - FRAME_S if i - 1 == at_sample else t - rng.uniform(0.001, FRAME_S - 0.001))
        for _ in range(k):
            traj.append(t, q)
            t, q = t + FRAME_S, q + rng.normal(0, 0.02, N_JOINTS)
    return traj, times


def error_cases(rng: np.random.Generator, n: int = 10) -> list:
    """Pairs (tag, (a, a_commands, b, b_commands)): n random pairs of recordings, then the edge cases."""
    cases = []
    for _ in range(n):
        m = int(rng.integers(2, 5))
        cases.append(
            (
                "a random pair of recordings",
                (*recorded(rng, rng.integers(2, 15, m)), *recorded(rng, rng.integers(2, 15, m))),
            )
        )
    return cases + [
        ("one command, stretches of the same length", (*recorded(rng, [8]), *recorded(rng, [8]))),
        ("one arm with a single frame after a command", (*recorded(rng, [6, 1]), *recorded(rng, [6, 5]))),
        (
            "a command given at the very time of a frame",
            (*recorded(rng, [5, 7], at_sample=1), *recorded(rng, [6, 4])),
        ),
    ]


def cut_or_padded(a, ta, b, tb, pad: bool) -> np.ndarray:
    """Mistake models of the frame matching: a - b after each command with the longer stretch cut to the
    shorter (pad False) or the shorter padded with zeros (pad True)."""
    out = []
    for sa, sb in zip(frames_after(a, ta), frames_after(b, tb)):
        n = max(len(sa), len(sb)) if pad else min(len(sa), len(sb))
        out.append(
            np.vstack([sa[:n], np.zeros((n - len(sa[:n]), N_JOINTS))])
            - np.vstack([sb[:n], np.zeros((n - len(sb[:n]), N_JOINTS))])
        )
    return np.vstack(out)


ERROR_MISTAKES = [
    (
        lambda a, ta, b, tb: -tracking_error(a, ta, b, tb),
        "the sign is flipped: the error is the first arm minus the second, a - b",
    ),
    (
        lambda a, ta, b, tb: np.abs(tracking_error(a, ta, b, tb)),
        "that is the size of the error: keep its sign, a - b",
    ),
    (
        lambda a, ta, b, tb: np.degrees(tracking_error(a, ta, b, tb)),
        "looks like degrees: return radians, as the trajectories hold them",
    ),
    (
        lambda a, ta, b, tb: cut_or_padded(a, ta, b, tb, pad=False),
        (
            "each stretch stops at the shorter arm's last frame: hold the shorter stretch at its last sample "
            "(the servo keeps its last pulse) up to the longer one"
        ),
    ),
    (
        lambda a, ta, b, tb: cut_or_padded(a, ta, b, tb, pad=True),
        (
            "the shorter stretch is padded with zeros: hold it at its last sample instead "
            "(the servo keeps its last pulse)"
        ),
    ),
    (
        lambda a, ta, b, tb: tracking_error(a, np.subtract(ta, 1e-9), b, np.subtract(tb, 1e-9)),
        (
            "a frame at the very time of a command was sent before the command took effect: count the frames "
            "strictly after each command"
        ),
    ),
]


def same_error(got: np.ndarray, answer) -> bool:
    """True when got has answer's shape and values (to rounding)."""
    return got.shape == np.shape(answer) and close(got, answer, 1e-12)


@exercise("07", "frame_matched_error", answer="frame_matched_error")
def frame_matched_error(student):
    """student(a, a_commands, b, b_commands) -> (N, n) rad, a - b frame by frame after each command."""
    cases = error_cases(rng_for("07", "frame_matched_error"))
    copies = error_cases(rng_for("07", "frame_matched_error"))  # the same again, for the student to use
    got = [numbers(call(student, *args), "the error", tag) for tag, args in copies]
    good = [same_error(g, tracking_error(*args)) for g, (_, args) in zip(got, cases)]
    if all(good):
        return
    name_the_mistake(got, cases, ERROR_MISTAKES, same_error)
    g, want = got[good.index(False)], tracking_error(*cases[good.index(False)][1])
    if g.ndim != 2 or g.shape[1] != N_JOINTS:
        raise Wrong(f"return one row per frame and one column per joint ({N_JOINTS}), got shape {g.shape}")
    if len(g) != len(want):
        raise Wrong(
            f"{'more' if len(g) > len(want) else 'fewer'} rows than there are frames at "
            f"{cases[good.index(False)][0]}: take the frames strictly after each command up to the "
            "next one, as many as the longer of the two arms' stretches"
        )
    raise where_wrong(good, cases, "your function")
