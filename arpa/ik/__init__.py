"""Inverse kinematics of the ARPA pointer arm, the front door: a tip position (m, base frame) and maybe the
pointer's pitch (rad, to the horizontal pointing away from the base axis; a 6-D pose is no task for this arm,
lesson 04). ``pitch`` picks the rule (``arpa.ik.rules``): None, the relaxed posture (``solve`` asks the
steepest rule why where it has none); ``STEEPEST``, straight down when the joints keep 1 deg of room, else the
steepest pitch that does; or an angle, the hand angle leaving the most room. A seed picks the posture of that
family or pitch nearest it. Other arms, and ``method="numerical"``, use damped least squares
(``arpa.ik.numerical``). An unreachable target gets the reason ("out of reach by 23 mm", "needs shoulder at
52.3 deg, limit 45.0 deg", "too close to the base axis ...") and from ``solve`` the closest in-limit attempt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arpa.ik import numerical, planar, rules
from arpa.kinematics import joint_frames, pitch_from_frames, pointer_pitch, tip_position, wrap_angle
from arpa.kinematics import lowest_link_height as lowest_link_height  # lesson 02 imports it from here
from arpa.model import ArmModel, check_joint_vector

METHODS = ("auto", "closed_form", "numerical")
STEEPEST = "steepest"  # pitch rule: straight down when comfortable, else the steepest comfortable pitch
TOL = 1e-6  # metres: an answer counts when its tip is this close to the target (the closed form: ~1e-16 m)


@dataclass(frozen=True)
class IKResult:
    """Answer of ``solve``: ok (q within the limits, its tip within TOL of the target, at the pitch asked),
    q (n,) rad within the limits, error (m), reason ('' when ok), pitch and hand_pitch (rad; NaN from the
    numerical solver), method ("closed_form" or "numerical")."""

    ok: bool
    q: np.ndarray
    error: float
    reason: str
    pitch: float
    hand_pitch: float
    method: str


def solve(arm: ArmModel, target_xyz, pitch=None, q_seed=None, method="auto") -> IKResult:
    """Joint angles (rad) putting the pointer tip at target_xyz (m, base frame). pitch: None, ``STEEPEST`` or
    radians; q_seed (n,) rad; method "auto" (the closed form when the arm has one), "closed_form" or
    "numerical". Raises ValueError for NaN, wrong shapes or unknown options; q is never out of its limits."""
    pa, target = _planar_or_none(arm, method), _points(target_xyz, "target_xyz", single=True)[0]
    pitch, seed = _pitch(pitch), None if q_seed is None else check_joint_vector(q_seed, "q_seed")
    if seed is not None and seed.shape != (arm.n_joints,):
        raise ValueError(f"q_seed must be one configuration of {arm.n_joints} angles (rad), got {seed.shape}")
    if pa is None:
        return _numerical(arm, target, pitch, seed)
    found = planar.branches(pa, target.tolist(), 0.0 if seed is None else float(seed[0]))
    usable, listed = [b for b in found if b.fits], None if seed is None else seed.tolist()
    p = _closed_form(pa, usable, pitch, listed) if usable else None
    if p is not None and p.room >= -planar.ON_LIMIT:
        return _planar_result(pa, p)
    if pitch is None and usable:  # no relaxed posture: the steepest rule says why, or finds one
        p = rules.steepest(pa, usable, listed)
        if p is not None and p.room >= -planar.ON_LIMIT:
            why = "no relaxed posture keeps every joint within its limits here; pitch=ik.STEEPEST reaches it"
            return _planar_result(pa, p, f"{why} (pitch {math.degrees(p.pitches(pa)[0]):.0f} deg)")
    why = _reason(pa, arm.joint_names, target, pitch, found, p)
    return _numerical(arm, target, pitch, seed, why, restarts=8)


def _closed_form(pa, usable, pitch, seed):
    """The posture the rule for `pitch` picks among the usable base branches, or None."""
    if isinstance(pitch, float):
        return rules.at_pitch(pa, usable, pitch, seed)
    return rules.relaxed(pa, usable, seed) if pitch is None else rules.steepest(pa, usable, seed)


def _planar_result(pa, p, reason=""):
    """IKResult of a closed-form posture, its error measured in the arm plane."""
    error = abs(planar.chain_end(pa.lengths, p.thetas) - p.branch.w)
    reason = reason or ("" if error <= TOL else f"numerical failure: error {error:.1e} m")
    return IKResult(not reason, np.array(p.q), error, reason, *p.pitches(pa), "closed_form")


def _reason(pa, names, target, pitch, found, posture) -> str:
    """Why the closed form has no in-limit posture for target (m), given the best one it found (or None)."""
    if not found:
        return (
            f"too close to the base axis: the {abs(pa.lateral) * 1000:.0f} mm shoulder offset needs the "
            f"target at least that far out, it is {math.hypot(target[0], target[1]) * 1000:.0f} mm"
        )
    if posture is not None or not any(b.fits for b in found):

        def beyond(v, j):  # rad past joint j's nearer limit (negative: inside)
            return max(pa.lower[j] - v, v - pa.upper[j])

        q = posture.q if posture else (min((b.q1 for b in found), key=lambda v: beyond(v, 0)),)
        excess = [beyond(v, j) for j, v in enumerate(q)]
        j = excess.index(max(excess))
        limit = pa.lower[j] if q[j] < pa.lower[j] else pa.upper[j]
        return f"needs {names[j]} at {math.degrees(q[j]):.1f} deg, limit {math.degrees(limit):.1f} deg"
    beyond = min(abs(b.w) for b in found) - sum(pa.lengths)  # m, from the shoulder axis
    if beyond > 0:
        return f"out of reach by {beyond * 1000:.0f} mm"
    if isinstance(pitch, float):
        return (
            f"out of reach at pitch {math.degrees(pitch):.0f} deg (the pointer joint would be beyond "
            f"{sum(pa.lengths[:3]) * 1000:.0f} mm)"
        )
    return "too close to the shoulder for the link lengths"


def _numerical(arm, target, pitch, seed, why="", restarts=32):
    """IKResult of the numerical solver for one target; why: the closed form's reason, for a best attempt."""
    seeds = None if seed is None else seed[None]
    q, ok = _numerical_many(arm, target[None], _pitch(pitch, 1), seeds, restarts)
    error = float(np.linalg.norm(tip_position(arm, q[0]) - target))
    why = "" if ok[0] else why or f"not reached: the closest in-limit tip found is {error * 1000:.0f} mm away"
    return IKResult(not why, q[0], error, why, float(pointer_pitch(arm, q[0])), math.nan, "numerical")


def solve_many(arm: ArmModel, targets, pitch=None, method="auto"):
    """IK for targets (N, 3) m by the rules of ``solve`` (no seed or reasons); pitch None, ``STEEPEST`` or
    (N,) rad. Returns q (N, n) rad (NaN rows where not ok) and ok (N,); the closed form is exact by design."""
    pa, pts = _planar_or_none(arm, method), _points(targets, "targets")
    pitches = _pitch(pitch, len(pts))
    if pa is None:
        q, ok = _numerical_many(arm, pts, pitches)
        q[~ok] = np.nan
        return q, ok
    nan, rows = (math.nan,) * arm.n_joints, []
    per_target = pitches.tolist() if isinstance(pitches, np.ndarray) else [pitches] * len(pts)
    for t, p in zip(pts.tolist(), per_target):
        usable = [b for b in planar.branches(pa, t) if b.fits]
        posture = _closed_form(pa, usable, p, None) if usable else None
        rows.append(posture.q if posture is not None and posture.room >= -planar.ON_LIMIT else nan)
    q = np.array(rows, dtype=float).reshape(len(pts), arm.n_joints)
    return q, ~np.isnan(q[:, 0])


def _numerical_many(arm, pts, pitches, seeds=None, restarts=32):
    """Numerical IK: best in-limit q (N, n) rad, ok (N,); pitches (N,), None, or STEEPEST: down, else free."""
    if isinstance(pitches, str):
        q, ok = _numerical_many(arm, pts, np.full(len(pts), rules.DOWN), seeds, restarts)
        rest = np.flatnonzero(~ok)
        if rest.size:
            seeds = None if seeds is None else seeds[rest]
            q[rest], ok[rest] = _numerical_many(arm, pts[rest], None, seeds, restarts)
        return q, ok
    q, _, _ = numerical.solve_batch(arm, pts, pitches, seeds, restarts)
    frames = joint_frames(arm, q)
    ok = arm.within_limits(q) & (np.linalg.norm(frames[:, -1, :3, 3] - pts, axis=1) <= TOL)
    if pitches is not None:
        ok &= np.abs(wrap_angle(pitch_from_frames(frames)[0] - pitches)) < 1e-6
    return q, ok


def _planar_or_none(arm, method):
    """The arm's planar form when the closed form is to be used, else None (after checking arm and method)."""
    if not isinstance(arm, ArmModel):
        raise ValueError(f"arm must be an ArmModel (arpa.model.load_arm(...)), got {type(arm).__name__}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    if method == "closed_form" and arm.planar is None:
        raise ValueError(
            f"the closed form does not cover arm {arm.name!r}: {planar.why_not_planar(arm)}; "
            "use method='numerical' or 'auto'"
        )
    return None if method == "numerical" else arm.planar


def _pitch(value, n=None):
    """None (the relaxed rule) or STEEPEST, else one finite angle (rad), or with n given (n,) angles."""
    if value is None or isinstance(value, str):
        if value not in (None, STEEPEST):
            raise ValueError(f"unknown pitch rule {value!r}: give an angle in radians, None or {STEEPEST!r}")
        return value
    try:
        p = float(value) if n is None else np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError) as exc:
        many = "" if n is None else f" or ({n},) angles"
        raise ValueError(f"pitch must be None, {STEEPEST!r} or one angle{many} (rad), got {value!r}") from exc
    if not np.all(np.isfinite(p)):
        raise ValueError(f"pitch must be finite (radians), got {p}")
    return p


def _points(values, name, single=False):
    """values as a finite float array (N, 3) in metres; single: one point [x, y, z], returned as (1, 3)."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numbers (metres), got {values!r}") from exc
    if (arr.shape != (3,)) if single else (arr.ndim != 2 or arr.shape[1] != 3):
        want = "one point [x, y, z] in metres, shape (3,)" if single else "an (N, 3) array of points (metres)"
        raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
    if not all(map(math.isfinite, arr.ravel().tolist())):
        raise ValueError(f"{name} contains NaN or infinite values: {arr}")
    return arr.reshape(-1, 3)


def main():
    """Solve a few targets of the default arm, reachable and not, and print the results."""
    from arpa.model import load_arm

    for target in ([0.12, 0.0, 0.0], [0.10, 0.10, 0.0], [0.19, 0.26, 0.0], [0.0, 0.0, 0.0]):
        print(target, solve(load_arm(), target), solve(load_arm(), target, pitch=STEEPEST), sep="\n  ")


if __name__ == "__main__":
    main()
