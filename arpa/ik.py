"""Inverse kinematics of the ARPA pointer arm: the public front door.

The task is the *pointer task*: a tip position (metres, base frame) plus, optionally, the pointer's pitch.
Pitch (radians) is the angle of the pointer (the tool x axis) to the horizontal, in the arm's vertical
plane, measured from the horizontal direction pointing away from the base axis: 0 = level and pointing
outwards, +pi/2 = straight up, -pi/2 = straight down, +-pi = level and pointing back at the base. A full
6-D pose is not a task for this arm: with a yaw and four parallel pitch joints the tool z axis is always
horizontal (lesson 04 shows why the 2018 MATLAB solver could never do better than 90 deg).

Position + pitch fix four numbers and the arm has five joints, so one angle stays free: the pitch of the
hand link (wrist joint -> pointer joint), ``hand_pitch``. With the pitch free as well, two angles are free.
The rules that choose them:

* ``pitch=None`` (the default): the **relaxed** posture (``arpa.ik_relaxed``): elbow, wrist and pointer bend
  by the same angle, the shoulder aims the curl, every joint at least 1 deg inside its limits (if the
  shoulder cannot, it is pinned 1 deg inside its limit and the rest relax; then the elbow too; then the
  same with 0.25 deg of room). It is one closed-form evaluation, a few microseconds, and a posture a
  person would call natural. Where no such posture exists (rare: the edge of the workspace), the
  steepest rule below decides.
* ``pitch=STEEPEST`` ("steepest"): straight down (-pi/2) when that leaves the joints at least ~1 deg inside
  their limits, else the steepest such pitch (0.5 deg resolution), else the feasible pitch with the most
  room (``arpa.ik_closed_form``). The table controller uses it: a vertical pointer hits the same spot
  whatever the small height error, and keeps the links high above the table. It searches over pitches, so
  it costs 0.05-1 ms.
* ``hand_pitch=None`` at a given pitch: the middle of the widest range of hand pitches that keeps every
  joint within its limits (farthest from the limits); with ``q_seed``, the middle of the range whose
  posture is closest to the seed.

A seed only chooses among the candidates of one family or pitch (the nearest); it never changes the family
or the pitch a rule settles on.

``solve`` returns an ``IKResult``; ``solve_many`` is the vectorized batch form. Both use the closed form
when the arm has a base yaw followed by four parallel pitch joints, and the damped least-squares solver
(``arpa.ik_numerical``) otherwise or on request (which reads ``STEEPEST`` as: straight down if it converges
there, else any pitch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arpa import ik_closed_form as cf
from arpa import ik_numerical as nm
from arpa import ik_relaxed as rx
from arpa.kinematics import joint_frames, tip_position
from arpa.model import ArmModel, check_joint_vector

METHODS = ("auto", "closed_form", "numerical")
STEEPEST = "steepest"  # pitch rule: straight down when comfortable, else the steepest comfortable pitch
TOL = 1e-6  # metres: a solution counts as reaching the target when its tip is this close (closed form: ~1e-15)


@dataclass(frozen=True)
class IKResult:
    """Answer of ``solve``.

    ok: True when q is within the joint limits and its tip is within ``TOL`` (1 um) of the target (and at
    the requested pitch). q: (5,) radians, always within the limits; when not ok it is the best in-limit
    attempt (the configuration whose tip came closest, found by the numerical solver), never None.
    error: metres, |FK(q) - target|. reason: '' when ok, else why not (e.g. "out of reach by 23 mm",
    "needs shoulder at 52 deg, limit 45 deg"). pitch: radians, the pointer pitch of q. hand_pitch:
    radians, the hand link's pitch. method: "closed_form" or "numerical" (which one produced q).
    """

    ok: bool
    q: np.ndarray
    error: float
    reason: str
    pitch: float
    hand_pitch: float
    method: str

    def __repr__(self) -> str:
        q = np.degrees(self.q).round(2).tolist()
        state = "ok" if self.ok else f"not ok: {self.reason}"
        return (f"IKResult({state}, q={q} deg, error={self.error:.2e} m, "
                f"pitch={math.degrees(self.pitch):.2f} deg, method={self.method})")


@dataclass(frozen=True)
class Candidates:
    """Closed-form branches of one target (K rows): q (K, 5) rad (NaN where the geometry has no solution),
    within_limits (K,), base_facing (K,) (False = base turned away, arm leaning backwards), elbow (K,)
    (+1 or -1: sign of the elbow bend), hand_pitch (K,) rad."""

    q: np.ndarray
    within_limits: np.ndarray
    base_facing: np.ndarray
    elbow: np.ndarray
    hand_pitch: np.ndarray


def _check_arm(arm):
    if not isinstance(arm, ArmModel):
        raise ValueError(f"arm must be an ArmModel (arpa.model.load_arm(...)), got {type(arm).__name__}")


def _check_angle(value, name):
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be one number in radians or None, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite (radians), got {v}")
    return v


def _check_pitch(value):
    """None (the relaxed rule), STEEPEST, or one finite angle in radians."""
    if isinstance(value, str):
        if value != STEEPEST:
            raise ValueError(f"unknown pitch rule {value!r}: give an angle in radians, None or {STEEPEST!r}")
        return value
    return _check_angle(value, "pitch")


def _check_targets(targets, name, single):
    try:
        arr = np.asarray(targets, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numbers (metres), got {targets!r}") from exc
    if single and arr.shape != (3,):
        raise ValueError(f"{name} must be one point [x, y, z] in metres, shape (3,), got shape {arr.shape}")
    if not single and (arr.ndim != 2 or arr.shape[1] != 3):
        raise ValueError(f"{name} must be an (N, 3) array of points in metres, got shape {arr.shape}")
    if not (all(map(math.isfinite, arr.tolist())) if single else np.all(np.isfinite(arr))):
        raise ValueError(f"{name} contains NaN or infinite values: {arr}")
    return arr


def _check_method(arm, method):
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    pa = cf.planar_arm(arm)
    if method == "closed_form" and pa is None:
        raise ValueError(f"the closed form does not cover arm {arm.name!r}: {cf.why_not_closed_form(arm)}; "
                         "use method='numerical' or 'auto'")
    return pa if method in ("auto", "closed_form") else None


def pointer_pitch(arm: ArmModel, q):
    """Pointer pitch(es) of configuration(s) q (..., 5), radians (see the module docstring)."""
    return nm.pointer_pitch_from_frames(joint_frames(arm, q))


def lowest_link_height(arm: ArmModel, q):
    """Lowest height (m) of the links of q (..., 5): the minimum z over the joint origins 2..5 and the tip.

    The links are straight segments between those points, so this is the lowest point of the arm's
    centre line; the table controller keeps it above the table (z = 0) plus a clearance.
    """
    return np.min(joint_frames(arm, q)[..., 1:, 2, 3], axis=-1)


def closed_form_candidates(arm: ArmModel, target_xyz, pitch, hand_pitch=None, q_seed=None) -> Candidates:
    """All closed-form branches for one target at the given pointer pitch (radians).

    With hand_pitch (radians): the four branches (base facing / away x elbow +/-), inside the limits or
    not, so a lesson can draw them. Without: one candidate per feasible hand-pitch range of each branch
    (its middle), all within the limits. q_seed only sets the base angle for a target on the base axis.
    """
    _check_arm(arm)
    pa = _check_method(arm, "closed_form")
    target = _check_targets(target_xyz, "target_xyz", single=True)
    pitch = _check_angle(pitch, "pitch")
    if pitch is None:
        raise ValueError("closed_form_candidates needs a pitch (radians); solve() chooses one for you")
    hand_pitch = _check_angle(hand_pitch, "hand_pitch")
    yaw = 0.0 if q_seed is None else float(check_joint_vector(q_seed, "q_seed")[0])
    q, inl, facing, elbow, hand = cf.branches(pa, target, pitch, hand_pitch, yaw)
    return Candidates(q=q, within_limits=inl, base_facing=facing, elbow=elbow, hand_pitch=hand)


def solve(arm: ArmModel, target_xyz, pitch=None, q_seed=None, method="auto", *, hand_pitch=None) -> IKResult:
    """Joint angles putting the pointer tip at target_xyz (m, base frame).

    pitch: None (any pitch: the relaxed rule, see the module docstring), ``STEEPEST`` ("steepest": straight
    down when comfortable, else the steepest comfortable pitch; the rule for touching the table from above),
    or the pointer pitch in radians. q_seed (5,) radians, e.g. the arm's current pose: picks among the
    solutions the one closest to it (the numerical solver also starts from it). method: "auto" (closed form
    when the arm has four parallel pitch joints, else numerical), "closed_form" or "numerical". hand_pitch
    (closed form only, needs a pitch angle): fix the free angle instead of letting the rule choose it.
    Raises ValueError for NaN/inf, wrong shapes or unknown options; never returns an out-of-limit q.
    """
    _check_arm(arm)
    pa = _check_method(arm, method)
    target = _check_targets(target_xyz, "target_xyz", single=True)
    pitch = _check_pitch(pitch)
    hand_pitch = _check_angle(hand_pitch, "hand_pitch")
    seed = None if q_seed is None else check_joint_vector(q_seed, "q_seed")
    if seed is not None and seed.shape != (5,):
        raise ValueError(f"q_seed must be one configuration of 5 angles (radians), got shape {seed.shape}")
    if hand_pitch is not None and (pa is None or not isinstance(pitch, float)):
        raise ValueError("hand_pitch needs the closed form and a pitch angle (the free angle is only defined then)")
    if pa is not None:
        if pitch is None:
            x, y, z = target.tolist()
            hit = rx.relaxed_one(pa, x, y, z, None if seed is None else seed.tolist())
            if hit is not None:
                return _relaxed_result(pa, hit, (x, y, z))
        # No relaxed posture: the exact search of the steepest rule (which also knows why a target fails).
        angle = pitch if isinstance(pitch, float) else None  # None here: the steepest rule
        return _solve_closed_form(arm, pa, target, angle, seed, hand_pitch)
    return _solve_numerical(arm, target, pitch, seed)


def _within_limits1(pa, q) -> bool:
    """ArmModel.within_limits for one q (5 floats), without numpy (the scalar paths' final check)."""
    lo, hi = pa.scalar[7], pa.scalar[8]
    return (lo[0] - 1e-12 <= q[0] <= hi[0] + 1e-12 and lo[1] - 1e-12 <= q[1] <= hi[1] + 1e-12
            and lo[2] - 1e-12 <= q[2] <= hi[2] + 1e-12 and lo[3] - 1e-12 <= q[3] <= hi[3] + 1e-12
            and lo[4] - 1e-12 <= q[4] <= hi[4] + 1e-12)


def _relaxed_result(pa, hit, target):
    """IKResult of a relaxed posture (rx.relaxed_one's answer), checked like every closed-form answer."""
    q, sigma = hit[:2]
    error = math.dist(cf.tip_position1(pa, q), target)
    ok = error <= TOL and _within_limits1(pa, q)
    pitch, hand = rx.pitches1(pa, q, sigma)
    return IKResult(ok=ok, q=np.array(q), error=error, reason="" if ok else f"numerical failure: error {error:.1e} m",
                    pitch=pitch, hand_pitch=hand, method="closed_form")


def _result(arm, q, target, pitch_wanted, method, reason="", hand=math.nan):
    frames = joint_frames(arm, q)
    error = float(np.linalg.norm(frames[-1, :3, 3] - target))
    pitch = float(nm.pointer_pitch_from_frames(frames))
    pitch_ok = pitch_wanted is None or abs((pitch - pitch_wanted + math.pi) % (2 * math.pi) - math.pi) < 1e-6
    ok = (not reason) and error <= TOL and pitch_ok and bool(arm.within_limits(q))
    if not ok and not reason:
        reason = f"numerical failure: error {error:.1e} m" if pitch_ok else "pitch not reached"
    return IKResult(ok=ok, q=q, error=error, reason=reason, pitch=pitch, hand_pitch=hand, method=method)


def _solve_closed_form(arm, pa, target, pitch, seed, hand_pitch):
    if hand_pitch is not None:
        yaw = 0.0 if seed is None else float(seed[0])
        q, inl, _, _, _ = cf.branches(pa, target, pitch, hand_pitch, yaw)
        if inl.any():
            qs = q[inl]
            k = 0 if seed is None else int(np.argmin(np.sum(cf._wrap(qs - seed) ** 2, axis=1)))
            return _result(arm, qs[k], target, pitch, "closed_form", hand=hand_pitch)
        return _best_effort(arm, target, pitch, seed, _hand_reason(arm, pa, q, hand_pitch), may_succeed=False)
    # Fast path: one pitch in Python floats (straight down when the pitch is free; the rule's first clause).
    x, y, z = target.tolist()
    one = cf.choose_one(pa, x, y, z, cf.DOWN if pitch is None else pitch, None if seed is None else seed.tolist())
    if one is not None and one[0] is not None and (pitch is not None or one[2] >= cf.COMFORT_HAND_RANGE + cf.TIE):
        q, hand, _ = one
        error = math.dist(cf.tip_position1(pa, q), (x, y, z))
        ok = error <= TOL and _within_limits1(pa, q)
        reason = "" if ok else f"numerical failure: error {error:.1e} m"
        return IKResult(ok=ok, q=np.array(q), error=error, reason=reason, pitch=cf.DOWN if pitch is None else pitch,
                        hand_pitch=hand, method="closed_form")
    c = None
    if pitch is None and one is not None and one[2] < cf.COMFORT_HAND_RANGE - cf.TIE:
        c = cf.scan_one(pa, target, one, seed)  # straight down is known: only the pitch scan
    if c is None:
        c = cf.choose(pa, target[None], None if pitch is None else np.array([pitch]),
                      None if seed is None else seed[None])
    if c.ok[0]:
        # The planar model's FK is the D-H chain's (tests check it to 1e-14 m); it is cheaper to evaluate.
        q = c.q[0]
        error = float(np.linalg.norm(cf.tip_positions(pa, q) - target))
        ok = error <= TOL and bool(arm.within_limits(q))
        return IKResult(ok=ok, q=q, error=error, reason="" if ok else f"numerical failure: error {error:.1e} m",
                        pitch=float(c.pitch[0]), hand_pitch=float(c.hand_pitch[0]), method="closed_form")
    return _best_effort(arm, target, pitch, seed, closed_form_reason(arm, pa, target, pitch, c))


def _hand_reason(arm, pa, q, hand_pitch):
    if np.all(np.isnan(q)):
        return f"no branch reaches the target with hand pitch {math.degrees(hand_pitch):.1f} deg"
    excess = cf._limit_excess(pa, np.nan_to_num(q, nan=1e9))
    k = int(np.argmin(np.max(excess, axis=1)))
    return _limit_phrase(arm, q[k])


def _limit_phrase(arm, q):
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    excess = np.maximum(lo - q, 0) + np.maximum(q - hi, 0)
    j = int(np.argmax(excess))
    limit = lo[j] if q[j] < lo[j] else hi[j]
    return f"needs {arm.joint_names[j]} at {math.degrees(q[j]):.0f} deg, limit {math.degrees(limit):.0f} deg"


def closed_form_reason(arm, pa, target, pitch, c) -> str:
    """Why the closed form found nothing for one target (c: its cf.Choice of length 1)."""
    x, y, z = target
    rho = math.hypot(x, y)
    if rho < abs(pa.lateral):
        return (f"too close to the base axis: the {abs(pa.lateral) * 1000:.0f} mm shoulder offset needs the "
                f"target at least that far out, it is {rho * 1000:.0f} mm")
    if math.isfinite(c.worst[0]):
        return _limit_phrase(arm, c.worst_q[0])
    r = math.sqrt(max(rho * rho - pa.lateral ** 2, 0.0))
    dist = min(math.hypot(s * r - pa.radial, z - pa.height) for s in (1.0, -1.0))
    if dist > pa.reach:
        return f"out of reach by {(dist - pa.reach) * 1000:.0f} mm"
    if pitch is not None:
        inner = pa.reach - pa.lengths[3]
        return f"out of reach at pitch {math.degrees(pitch):.0f} deg (the pointer joint would be beyond {inner * 1000:.0f} mm)"
    return "too close to the shoulder for the link lengths"


def _best_effort(arm, target, pitch, seed, reason, may_succeed=True):
    """The in-limit configuration whose tip comes closest (numerical), for a target the closed form cannot reach.

    If the numerical solver does reach it (it should not: tests check the two agree), that answer is
    returned as ok, marked method="numerical", unless the caller fixed the hand pitch (may_succeed=False).
    """
    q, res, ok = nm.solve_batch(arm, target[None], None if pitch is None else np.array([pitch]),
                                None if seed is None else seed[None], restarts=8)
    if ok[0] and may_succeed:
        return _result(arm, q[0], target, pitch, "numerical")
    return _result(arm, q[0], target, pitch, "numerical", reason=reason)


def _solve_numerical(arm, target, pitch, seed):
    """Numerical IK; the steepest rule becomes: straight down if the solver gets there, else any pitch."""
    if pitch == STEEPEST:
        down = _solve_numerical(arm, target, cf.DOWN, seed)
        return down if down.ok else _solve_numerical(arm, target, None, seed)
    q, res, ok = nm.solve_batch(arm, target[None], None if pitch is None else np.array([pitch]),
                                None if seed is None else seed[None])
    q = q[0]
    if ok[0]:
        return _result(arm, q, target, pitch, "numerical")
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    pinned = [arm.joint_names[i] for i in range(5) if q[i] <= lo[i] + 1e-9 or q[i] >= hi[i] - 1e-9]
    miss = float(np.linalg.norm(tip_position(arm, q) - target))
    why = f"not reached: the closest in-limit tip found is {miss * 1000:.0f} mm away"
    if pinned:
        why += f" with {', '.join(pinned)} at {'its' if len(pinned) == 1 else 'their'} limit"
    return _result(arm, q, target, pitch, "numerical", reason=why)


def solve_many(arm: ArmModel, targets, pitch=None, method="auto"):
    """Vectorized IK for targets (N, 3) metres; pitch None (the relaxed rule), ``STEEPEST``, one value or (N,)
    radians.

    Returns q (N, 5) radians (NaN rows where not ok) and ok (N,). Same rules as ``solve`` without a seed;
    no best-effort search for unreachable targets.
    """
    _check_arm(arm)
    pa = _check_method(arm, method)
    pts = _check_targets(targets, "targets", single=False)
    n = pts.shape[0]
    if pitch is not None and not isinstance(pitch, str):
        try:
            p = np.broadcast_to(np.asarray(pitch, dtype=float), (n,)).copy()
        except ValueError as exc:
            raise ValueError(f"pitch must be None, {STEEPEST!r}, one angle or (N,) = ({n},) angles, got shape "
                             f"{np.shape(pitch)}") from exc
        if not np.all(np.isfinite(p)):
            raise ValueError("pitch contains NaN or infinite values")
        pitch = p
    else:
        pitch = _check_pitch(pitch)
    if n == 0:
        return np.zeros((0, 5)), np.zeros(0, bool)
    if pa is None:
        return _numerical_many(arm, pts, pitch)
    if pitch is None:
        q, _, family, _ = rx.relaxed_many(pa, pts)
        ok = family >= 0
        rest = np.flatnonzero(~ok)
        if rest.size:  # no relaxed posture: the exact search of the steepest rule
            q[rest], ok[rest] = _closed_form_many(pa, pts[rest], None)
    else:
        q, ok = _closed_form_many(pa, pts, None if isinstance(pitch, str) else pitch)
    # The planar model's FK is the D-H chain's (tests check it to 1e-14 m); it is cheaper to evaluate.
    return _verified(arm, q, ok, pts, lambda qs: cf.tip_positions(pa, qs))


def _verified(arm, q, ok, pts, tips):
    """q with NaN rows and ok False wherever a row is outside the limits or its tip (tips(q)) misses by > TOL."""
    good = ok & arm.within_limits(q)  # NaN rows compare False
    d = tips(q[good]) - pts[good]
    good[good] &= d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2 <= TOL * TOL
    q[~good] = np.nan
    return q, good


def _closed_form_many(pa, pts, pitch):
    """The closed form at given pitches (N,), or with pitch None the steepest rule: q (N, 5), ok (N,)."""
    n = len(pts)
    # Fast path at one pitch per target (straight down first for the steepest rule: its first clause); the
    # general path for the rest (pitch scan, failures, near-ties).
    q, _, width, done = cf.choose_fast(pa, pts, np.full(n, cf.DOWN) if pitch is None else pitch)
    if pitch is None:
        done &= width >= cf.COMFORT_HAND_RANGE + cf.TIE
    ok = done.copy()
    rest = np.flatnonzero(~done)
    if rest.size:
        c = cf.choose(pa, pts[rest], None if pitch is None else pitch[rest])
        q[rest], ok[rest] = c.q, c.ok
    return q, ok


def _numerical_many(arm, pts, pitch):
    if isinstance(pitch, str):  # the steepest rule: straight down where the solver gets there, else any pitch
        q, ok = _numerical_many(arm, pts, np.full(len(pts), cf.DOWN))
        rest = np.flatnonzero(~ok)
        if rest.size:
            q[rest], ok[rest] = _numerical_many(arm, pts[rest], None)
        return q, ok
    q, _, ok = nm.solve_batch(arm, pts, pitch)
    q = q.copy()
    return _verified(arm, q, ok, pts, lambda qs: tip_position(arm, qs))


def main():
    """Solve a few targets of the default arm, reachable and not, and print the results."""
    from arpa.model import load_arm

    arm = load_arm()
    for target in ([0.12, 0.0, 0.0], [0.10, 0.10, 0.0], [0.19, 0.26, 0.0], [0.0, 0.0, 0.0]):
        print(target, solve(arm, target))


if __name__ == "__main__":
    main()
