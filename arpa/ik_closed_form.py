"""Closed-form inverse kinematics of a base yaw + four parallel pitch joints (the ARPA pointer arm).

Geometry (derived step by step in lesson 04). With every pitch axis parallel, the arm is a base yaw
followed by a planar 4-link chain living in one vertical plane, the *arm plane*. The plane turns with the
base; a lateral offset ``e`` (the report2018 set's d2 = 3 cm along the shoulder axis) shifts it sideways
off the base axis.

1. Base yaw: the target (x, y) must lie in the arm plane, ``-x sin(psi) + y cos(psi) = e``, so
   ``psi = atan2(y, x) - asin(e / rho)`` ("facing", in-plane radius ``r = +sqrt(rho^2 - e^2)``) or
   ``psi = atan2(y, x) - pi + asin(e / rho)`` ("away", ``r = -sqrt(rho^2 - e^2)``, leaning backwards).
2. Pointer: with the pointer pitch chosen, the pointer joint sits at ``P5 = P - L4 u(phi4)``.
3. Hand: the task leaves one angle free, the pitch of the hand link (wrist joint -> pointer joint);
   with it chosen, the wrist sits at ``W = P5 - L3 u(phi3)``.
4. Shoulder and elbow: the two-link law of cosines, ``cos(elbow) = (|W|^2 - L1^2 - L2^2) / (2 L1 L2)``,
   two branches (elbow angle positive or negative).

In the arm plane, angles ``phi`` are measured from the vertical towards the arm's forward direction and
``u(phi) = (sin phi, cos phi)`` is (horizontal, vertical). Pitches given to users (pointer and hand) are
angles to the horizontal in the arm plane, measured from the horizontal direction pointing away from the
base axis towards the target side: 0 = horizontal outwards, +pi/2 = straight up, -pi/2 = straight down,
+-pi = horizontal back towards the base axis.

Choosing the free angles (the rules ``arpa.ik.solve`` uses at a given pitch, and for ``pitch=STEEPEST``; its
default with the pitch free is the relaxed posture of ``arpa.ik_relaxed``, which falls back on this search):

* Hand pitch: every joint limit turns into a few boundary values of the hand angle (each one a
  ``cos(angle - c) = k`` equation, solved exactly), so the hand angles that keep every joint inside its
  limits form a union of intervals, found exactly. The default takes the middle of the widest interval
  (the posture that stays farthest from the limits); with a seed, the interval middle closest to the seed.
* Pointer pitch (the steepest rule): straight down (-pi/2) if its widest hand interval is at least
  ``COMFORT_HAND_RANGE`` wide, otherwise the steepest pitch whose hand interval is that wide, otherwise
  the pitch with the widest hand interval (found on a 6 deg grid refined to 0.5 deg; 0.25 deg near the
  edge of the workspace). Straight down is preferred because the table controller touches markers on
  the table from above: a vertical pointer meets the marker at the same spot whatever the small height
  error, and keeps the links clear of the table.

Speed: ``choose`` is the general path (every interval of every pitch checked, numpy). At one pitch the
rule only needs the widest interval within the limits, so the fast paths sort the intervals by width and
stop at the first feasible one: ``choose_one`` (one target, Python floats: numpy's call overhead
dominates at that size) and ``choose_fast`` (a batch, numpy). Both return exactly what ``choose``
returns and leave to it what they cannot decide (failures, the pitch scan, near-ties of two intervals).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from arpa.model import ArmModel

TWO_PI = 2.0 * math.pi
DOWN = -math.pi / 2
COMFORT_HAND_RANGE = math.radians(2.0)  # hand-angle interval this wide leaves ~1 deg to the nearest limit
_COARSE = np.radians(np.arange(-180.0, 180.0, 6.0))
_DIST = np.abs(np.degrees((_COARSE - math.pi / 2 * -1 + math.pi) % (2 * math.pi) - math.pi))
COARSE_RINGS = [_COARSE[(_DIST > lo) & (_DIST <= hi)] for lo, hi in ((-1, 30), (30, 72), (72, 180))]
STEEPER_OFFSETS = np.radians(np.arange(0.0, 6.0, 0.5))  # 0 = the grid pitch itself
REFINE_OFFSETS = np.radians(np.arange(-6.0, 6.01, 0.5))
EDGE_OFFSETS = np.radians(np.arange(-6.0, 6.01, 0.25))  # only when the coarse grid finds nothing
NEAR_MISS = math.radians(15.0)
TIE = 1e-12  # rad: hand ranges this close count as a tie, decided by the general (numpy) path
_ANGLE_TOL = 1e-9  # rad: a joint this close to its limit counts as inside (the limits are checked to 1e-12 after)


@dataclass(frozen=True)
class PlanarArm:
    """An arm whose closed form applies, as base yaw + planar 4-link chain (metres, radians).

    height, radial: the shoulder axis in the arm plane (above the base frame origin, out from the base
    axis); lateral: offset of the arm plane from the base axis along the pitch axes; lengths: shoulder ->
    elbow -> wrist -> pointer joint -> tip; sign: +1 if a positive pitch angle turns phi forwards.
    """

    height: float
    radial: float
    lateral: float
    lengths: np.ndarray  # (4,)
    sign: float
    offsets: np.ndarray  # (5,) constant D-H theta part of joints 1..5
    tool_offset: float
    limits: np.ndarray  # (5, 2)
    centers: np.ndarray  # (5,)
    boundary: dict  # constants of hand_boundaries, from the lengths and limits
    scalar: tuple = ()  # the same constants as Python floats, for the scalar fast path (_scalar_constants)

    @property
    def reach(self) -> float:
        """Longest distance from the shoulder axis to the tip (all links in a line), metres."""
        return float(np.sum(self.lengths))


def why_not_closed_form(arm: ArmModel) -> str:
    """Empty string if the closed form covers this arm, else the reason it does not."""
    tol = 1e-9
    if abs(arm.alpha[0]) > tol or abs(arm.a[0]) > tol:
        return "joint 1 is not a yaw about the base z axis (alpha_0 and a_0 must be 0)"
    if abs(abs(arm.alpha[1]) - math.pi / 2) > tol:
        return "joint 2 is not a pitch joint (alpha_1 must be +-90 deg)"
    if np.any(np.abs(arm.alpha[2:]) > tol):
        return "joints 2-5 (and the tool) are not all parallel (alpha_2..alpha_5 must be 0)"
    return ""


_CACHE: dict[int, tuple[ArmModel, PlanarArm | None]] = {}


def planar_arm(arm: ArmModel) -> PlanarArm | None:
    """The arm as yaw + planar chain, or None if its geometry is outside the closed form (see why_not_closed_form).

    Cached per ArmModel object (they are frozen: make a new one with dataclasses.replace to change it).
    """
    hit = _CACHE.get(id(arm))
    if hit is not None and hit[0] is arm:
        return hit[1]
    pa = _planar_arm(arm)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[id(arm)] = (arm, pa)
    return pa


def _planar_arm(arm: ArmModel) -> PlanarArm | None:
    if why_not_closed_form(arm):
        return None
    limits = np.asarray(arm.joint_limits, dtype=float)
    L1, L2, L3, _ = (float(v) for v in arm.a[2:6])
    s = float(-np.sign(math.sin(arm.alpha[1])))
    off = np.array(arm.theta_offset[:5], dtype=float)
    shoulder = math.pi / 2 + s * (limits[1] + off[1])
    delta = s * (limits[3] + off[3])
    boundary = {
        "K": np.array([(L1 + L2) ** 2, (L1 - L2) ** 2, *(L1 * L1 + L2 * L2 + 2 * L1 * L2 * np.cos(limits[2] + off[2]))]),
        "sin_shoulder": np.sin(shoulder),
        "cos_shoulder": np.cos(shoulder),
        "m2": L2 * L2 + L3 * L3 + 2 * L2 * L3 * np.cos(delta),
        "bend2": np.tile(np.arctan2(L3 * np.sin(delta), L2 + L3 * np.cos(delta)), 2),
        "delta2": np.tile(delta, 2),
        "pointer": s * (limits[4] + off[4]),
    }
    pa = PlanarArm(
        height=float(arm.d[0]),
        radial=float(arm.a[1]),
        lateral=float(-math.sin(arm.alpha[1]) * np.sum(arm.d[1:])),
        lengths=np.array(arm.a[2:6], dtype=float),
        sign=float(-np.sign(math.sin(arm.alpha[1]))),
        offsets=np.array(arm.theta_offset[:5], dtype=float),
        tool_offset=float(arm.theta_offset[5]),
        limits=limits,
        centers=limits.mean(axis=1),
        boundary=boundary,
    )
    return replace(pa, scalar=_scalar_constants(pa))


def _scalar_constants(pa: PlanarArm) -> tuple:
    """The constants the scalar fast path needs, as Python floats (no numpy scalars: they are slower)."""
    k = pa.boundary
    fl = lambda a: tuple(float(v) for v in np.ravel(a))  # noqa: E731
    return (pa.height, pa.radial, pa.lateral, fl(pa.lengths), pa.sign, fl(pa.offsets), pa.tool_offset,
            fl(pa.limits[:, 0]), fl(pa.limits[:, 1]), fl(pa.centers),
            fl(k["K"]), fl(k["sin_shoulder"]), fl(k["cos_shoulder"]), fl(k["m2"]), fl(k["bend2"]),
            fl(k["delta2"]), fl(k["pointer"]))


def _wrap(angle, center=0.0):
    """Angle(s) wrapped into [center - pi, center + pi)."""
    return angle - TWO_PI * np.floor((angle - center + math.pi) / TWO_PI)


def _direction_angle(sigma, pitch):
    """In-plane angle phi (from vertical) of a link with this pitch on the sigma side (+1 facing, -1 away)."""
    return np.arctan2(sigma * np.cos(pitch), np.sin(pitch))


def _pitch_of(sigma, phi):
    """Inverse of _direction_angle: pitch to the horizontal, outward positive."""
    return np.arctan2(np.cos(phi), sigma * np.sin(phi))


def yaw_branches(pa: PlanarArm, x, y, yaw_default=0.0):
    """Base joint angle q1 and signed in-plane radius r for the two base branches.

    x, y: (...) target in the base frame (m). Returns q1 (..., 2), r (..., 2), sigma (2,) and a mask
    (...) that is False where the target lies closer to the base axis than the lateral offset allows.
    A target on the base axis (with no offset) gets the yaw ``yaw_default`` (e.g. the seed's).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    e = pa.lateral
    rho2 = x * x + y * y
    inside = rho2 >= e * e
    rho = np.sqrt(rho2)
    on_axis = rho < 1e-12
    az = np.where(on_axis, np.asarray(yaw_default, dtype=float) + pa.offsets[0], np.arctan2(y, x))
    if e == 0.0:
        shift = np.zeros_like(rho)
    else:
        shift = np.arcsin(np.clip(e / np.where(on_axis, 1.0, rho), -1.0, 1.0))
    radius = np.sqrt(np.maximum(rho2 - e * e, 0.0))
    psi = np.stack([az - shift, az - math.pi + shift], axis=-1)
    q1 = _wrap(psi - pa.offsets[0], pa.centers[0])
    r = np.stack([radius, -radius], axis=-1)
    return q1, r, np.array([1.0, -1.0]), inside


def planar_joints(pa: PlanarArm, R, H, phi4, phi3, elbow):
    """Joints 2..5 reaching the in-plane target (R, H) relative to the shoulder, all arrays broadcast.

    phi4, phi3: in-plane angles of the pointer and hand links; elbow: +1 or -1 (branch).
    Returns q (..., 4) radians wrapped around the limit centres, and a mask of geometric validity
    (the wrist within the shoulder-elbow annulus).
    """
    L1, L2, L3, L4 = pa.lengths
    wr = R - L4 * np.sin(phi4) - L3 * np.sin(phi3)
    wh = H - L4 * np.cos(phi4) - L3 * np.cos(phi3)
    c = (wr * wr + wh * wh - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    valid = np.abs(c) <= 1.0 + 1e-12
    c = np.clip(c, -1.0, 1.0)
    bend = np.arccos(c)  # elbow bend for the +1 branch; the -1 branch mirrors it
    inner = np.arctan2(L2 * np.sqrt(1.0 - c * c), L1 + L2 * c)
    eps = elbow * bend
    phi1 = np.arctan2(wr, wh) - elbow * inner
    phi2 = phi1 + eps
    s, off, ctr = pa.sign, pa.offsets, pa.centers
    parts = np.broadcast_arrays(
        _wrap(s * (phi1 - math.pi / 2) - off[1], ctr[1]),
        _wrap(s * eps - off[2], ctr[2]),
        _wrap(s * (phi3 - phi2) - off[3], ctr[3]),
        _wrap(s * (phi4 - phi3) - off[4], ctr[4]),
    )
    return np.stack(parts, axis=-1), np.broadcast_to(valid, parts[0].shape)


def _limit_excess(pa: PlanarArm, q):
    """How far each joint of q (..., 5) lies outside its limits (0 inside), radians."""
    return np.maximum(pa.limits[:, 0] - q, 0.0) + np.maximum(q - pa.limits[:, 1], 0.0)


def hand_boundaries(pa: PlanarArm, p5r, p5h, phi4):
    """All hand angles phi3 at which some joint meets a limit or the reach changes: (..., 18), NaN if absent.

    Each family is a ``cos(phi - c) = k`` equation: (a) the wrist distance |W| at full stretch, full fold
    or the elbow at a limit; (b) the shoulder at a limit (the elbow point E fixed, |P5 - E - L3 u| = L2);
    (c) the wrist joint at a limit (forearm + hand a rigid link of length m from E); (d) the pointer
    joint at a limit (phi3 = phi4 - its angle).
    """
    L1, L2, L3, _ = pa.lengths
    k = pa.boundary
    rho2 = (p5r * p5r + p5h * p5h)[..., None]
    rho = np.maximum(np.sqrt(rho2), 1e-300)
    g5 = np.arctan2(p5r, p5h)[..., None]
    a = _acos_or_nan((rho2 + L3 * L3 - k["K"]) / (2 * L3 * rho))  # (..., 4)
    vr = p5r[..., None] - L1 * k["sin_shoulder"]
    vh = p5h[..., None] - L1 * k["cos_shoulder"]
    rv2 = vr * vr + vh * vh
    rv = np.maximum(np.sqrt(rv2), 1e-300)
    gv = np.arctan2(vr, vh)
    b = _acos_or_nan((rv2 + L3 * L3 - L2 * L2) / (2 * L3 * rv))  # (..., 2)
    c = _acos_or_nan((rho2 + L1 * L1 - k["m2"]) / (2 * L1 * rho))  # (..., 2)
    phi1 = np.concatenate([g5 + c, g5 - c], axis=-1)  # (..., 4)
    phi2 = np.arctan2(p5r[..., None] - L1 * np.sin(phi1), p5h[..., None] - L1 * np.cos(phi1)) - k["bend2"]
    return np.concatenate(
        [g5 + a, g5 - a, gv + b, gv - b, phi2 + k["delta2"], phi4[..., None] - k["pointer"]], axis=-1)


def _acos_or_nan(k):
    return np.arccos(np.where(np.abs(k) <= 1.0, k, np.nan))


def hand_intervals(pa: PlanarArm, q1, R, H, phi4):
    """Exact feasible hand-angle intervals for given base branches and pointer angle, all broadcast.

    Returns (mid, width, qp, worst) with a trailing (18, 2) = (interval, elbow branch): mid the interval
    middle (in-plane phi3), width its length (0 where the interval is infeasible), qp (..., 18, 2, 4) joints
    2..5 at the middle (joint 1 is q1), worst the largest limit violation there (rad; inf if no geometric
    solution), which the reason messages use.
    """
    L4 = pa.lengths[3]
    p5r = R - L4 * np.sin(phi4)
    p5h = H - L4 * np.cos(phi4)
    b = hand_boundaries(pa, p5r, p5h, phi4)
    b = _wrap(b, phi4[..., None])
    b = np.sort(b, axis=-1)  # NaN last
    n = np.sum(~np.isnan(b), axis=-1, keepdims=True)
    j = np.arange(b.shape[-1])
    nxt_idx = np.where(j + 1 < n, j + 1, 0)
    nxt = np.take_along_axis(b, nxt_idx, axis=-1) + np.where(j + 1 < n, 0.0, TWO_PI)
    present = j < n
    width = np.where(present, nxt - b, 0.0)
    mid = np.where(present, 0.5 * (b + nxt), phi4[..., None])
    elbow = np.array([1.0, -1.0])
    qp, valid = planar_joints(pa, R[..., None, None], H[..., None, None], phi4[..., None, None],
                              mid[..., None], elbow)
    lim = pa.limits
    over = np.max(np.maximum(lim[1:, 0] - qp, qp - lim[1:, 1]), axis=-1)
    over1 = np.maximum(lim[0, 0] - q1, q1 - lim[0, 1])[..., None, None]
    worst = np.where(valid, np.maximum(np.maximum(over, over1), 0.0), np.inf)
    feasible = present[..., None] & (worst <= _ANGLE_TOL)
    width = np.where(feasible, width[..., None], 0.0)
    return mid, width, qp, worst


def planar_target(pa: PlanarArm, targets, yaw_default=0.0):
    """Base branches and in-plane targets for targets (..., 3): q1, R, H (..., 2) and sigma (2,), inside (...)."""
    q1, r, sigma, inside = yaw_branches(pa, targets[..., 0], targets[..., 1], yaw_default)
    R = r - pa.radial
    H = np.broadcast_to((targets[..., 2] - pa.height)[..., None], R.shape)
    return q1, R, H, sigma, inside


def tip_positions(pa: PlanarArm, q):
    """Forward kinematics of the planar model: q (..., 5) -> tip (..., 3), metres (same as kinematics.tip_position)."""
    q = np.asarray(q, dtype=float)
    s, off = pa.sign, pa.offsets
    r = np.full(q.shape[:-1], pa.radial)
    h = np.full(q.shape[:-1], pa.height)
    phi = math.pi / 2
    for j in range(1, 5):  # column by column: reductions over a short last axis are slow in numpy
        phi = phi + s * (q[..., j] + off[j])
        r = r + pa.lengths[j - 1] * np.sin(phi)
        h = h + pa.lengths[j - 1] * np.cos(phi)
    psi = q[..., 0] + off[0]
    c, sn = np.cos(psi), np.sin(psi)
    e = pa.lateral
    return np.stack([r * c - e * sn, r * sn + e * c, h], axis=-1)


def _pointer_phi(pa: PlanarArm, sigma, pitch):
    """In-plane angle of the tip link for a pointer (tool x axis) pitch."""
    return _direction_angle(sigma, pitch) - pa.sign * pa.tool_offset


@dataclass
class Choice:
    """What the closed form picked for a batch of N targets (arrays of length N)."""

    q: np.ndarray  # (N, 5) rad, NaN where nothing is feasible
    ok: np.ndarray  # (N,) bool
    pitch: np.ndarray  # (N,) rad, the pointer pitch used
    hand_pitch: np.ndarray  # (N,) rad
    hand_range: np.ndarray  # (N,) rad, width of the chosen hand interval
    worst: np.ndarray  # (N,) least limit violation seen, rad (inf if no geometric solution)
    worst_q: np.ndarray  # (N, 5) the configuration with that violation (unclipped)


def _pick(pa, q1, R, H, sigma, pitches, seeds):
    """Hand intervals at pointer pitches (N, G) for base branches (N, S); the best interval per (N, G).

    Returns per (N, G): width of the chosen hand interval (0 if none), its joints (N, G, 5), hand pitch,
    and the least limit violation seen with its (unclipped) joints.
    """
    phi4 = _pointer_phi(pa, sigma[:, None, :], pitches[..., None])
    mid, width, qp, worst = hand_intervals(pa, q1[:, None, :], R[:, None, :], H[:, None, :], phi4)
    n, g = width.shape[:2]
    n_int = mid.shape[-1]
    flat_w = width.reshape(n, g, -1)
    flat_qp = qp.reshape(n, g, -1, 4)
    if seeds is None:
        score = flat_w
    else:
        d = _wrap(qp - seeds[:, None, None, None, None, 1:])
        d1 = _wrap(q1 - seeds[:, :1])[:, None, :, None, None]
        dist = (np.sum(d * d, axis=-1) + d1 * d1).reshape(n, g, -1)
        score = np.where(flat_w > 0, -dist, -np.inf)

    def joints(index):
        planar = np.take_along_axis(flat_qp, index[..., None, None], axis=-2)[..., 0, :]
        base = q1[np.arange(n)[:, None], index // (2 * n_int)]
        return np.concatenate([base[..., None], planar], axis=-1)

    best = np.argmax(score, axis=-1)
    chosen_w = np.take_along_axis(flat_w, best[..., None], axis=-1)[..., 0]
    k = best // 2  # index over (branch, interval); the elbow branch is the last axis
    chosen_mid = np.take_along_axis(mid.reshape(n, g, -1), k[..., None], axis=-1)[..., 0]
    chosen_hand = _pitch_of(sigma[np.arange(n)[:, None], k // n_int], chosen_mid)
    flat_worst = worst.reshape(n, g, -1)
    wi = np.argmin(flat_worst, axis=-1)
    worst_val = np.take_along_axis(flat_worst, wi[..., None], axis=-1)[..., 0]
    return chosen_w, joints(best), chosen_hand, worst_val, joints(wi)


def _usable_branches(pa, q1, R, H, sigma):
    """Drop the base branch whose yaw is outside the limits when at most one branch is usable per target."""
    lo, hi = pa.limits[0]
    excess = np.maximum(lo - q1, 0.0) + np.maximum(q1 - hi, 0.0)
    if np.any(np.all(excess <= _ANGLE_TOL, axis=1)):
        return q1, R, H, np.broadcast_to(sigma, q1.shape)
    k = np.argmin(excess, axis=1)[:, None]
    take = lambda a: np.take_along_axis(a, k, axis=1)  # noqa: E731
    return take(q1), take(R), take(H), sigma[k]


BATCH = 1024  # targets per vectorized pass: larger arrays fall out of the CPU cache and run slower


def choose(pa: PlanarArm, targets, pitch=None, seeds=None) -> Choice:
    """The default closed-form choice for targets (N, 3); pitch None (free) or (N,) radians; seeds (N, 5) or None."""
    targets = np.asarray(targets, dtype=float)
    n = targets.shape[0]
    if n <= BATCH:
        return _choose(pa, targets, pitch, seeds)
    parts = [_choose(pa, targets[i:i + BATCH], None if pitch is None else pitch[i:i + BATCH],
                     None if seeds is None else seeds[i:i + BATCH]) for i in range(0, n, BATCH)]
    return Choice(*(np.concatenate([getattr(c, f) for c in parts]) for f in Choice.__dataclass_fields__))


def _choose(pa: PlanarArm, targets, pitch, seeds, chunk=32) -> Choice:
    n = targets.shape[0]
    yaw_default = 0.0 if seeds is None else seeds[:, 0]
    q1, R, H, sigma, inside = planar_target(pa, targets, yaw_default)
    q1, R, H, sigma = _usable_branches(pa, q1, R, H, sigma)
    fixed = pitch is not None
    first = np.full(n, DOWN) if not fixed else np.asarray(pitch, dtype=float)
    w, q, hand, worst, worst_q = _pick(pa, q1, R, H, sigma, first[:, None], seeds)
    out = Choice(q=q[:, 0], ok=w[:, 0] > 0, pitch=first.copy(), hand_pitch=hand[:, 0], hand_range=w[:, 0],
                 worst=worst[:, 0], worst_q=worst_q[:, 0])
    if not fixed:
        in_reach = np.min(np.hypot(R, H), axis=1) <= pa.reach * (1 + 1e-12)
        todo = np.flatnonzero((w[:, 0] < COMFORT_HAND_RANGE) & in_reach & inside)
        for start in range(0, todo.size, chunk):
            idx = todo[start:start + chunk]
            _scan_pitch(pa, out, idx, q1[idx], R[idx], H[idx], sigma[idx], None if seeds is None else seeds[idx])
    out.ok &= inside
    out.q[~out.ok] = np.nan
    return out


def scan_one(pa: PlanarArm, target, first, seed=None) -> Choice | None:
    """``choose`` for one target (3,), pitch free, given ``first`` = choose_one's answer straight down when
    that is not comfortable (narrower than COMFORT_HAND_RANGE, or nothing feasible): only the pitch scan.

    None when the scan finds nothing (``choose`` then works out the reason) or the target is out of reach.
    """
    seeds = None if seed is None else np.asarray(seed, dtype=float)[None]
    q1, R, H, sigma, inside = planar_target(pa, target[None], 0.0 if seeds is None else seeds[:, 0])
    q1, R, H, sigma = _usable_branches(pa, q1, R, H, sigma)
    if not (inside[0] and np.min(np.hypot(R, H)) <= pa.reach * (1 + 1e-12)):
        return None
    q, hand, width = first
    q = np.full((1, 5), np.nan) if q is None else np.array([q])
    out = Choice(q=q, ok=np.array([width > 0]), pitch=np.array([DOWN]), hand_pitch=np.array([hand]),
                 hand_range=np.array([width]), worst=np.full(1, np.inf), worst_q=q.copy())
    _scan_pitch(pa, out, np.arange(1), q1, R, H, sigma, seeds)
    return out if out.ok[0] else None


def choose_fast(pa: PlanarArm, targets, pitch):
    """Vectorized fast path of ``choose`` for targets (N, 3) at one pointer pitch each (N,) radians, no seeds.

    Instead of checking every hand interval, the intervals of each target are visited widest first and
    only the first within the limits is kept (what ``choose`` picks). Returns q (N, 5), hand_pitch (N,),
    hand_range (N,) and answered (N,): False where ``choose`` must decide (no feasible interval, off the
    offset cylinder, or a second interval as wide to within TIE); those rows hold NaN.
    """
    n = targets.shape[0]
    q1, R, H, sigma, inside = planar_target(pa, targets)
    lo, hi = pa.limits[:, 0], pa.limits[:, 1]
    usable = (lo[0] - q1 <= _ANGLE_TOL) & (q1 - hi[0] <= _ANGLE_TOL) & inside[:, None]  # (N, 2)
    # Slots: the usable base branches of each row in branch order (one slot unless some row has two).
    both = usable[:, 0] & usable[:, 1]
    n_slots = 2 if both.any() else 1
    first, second = np.flatnonzero(usable[:, 0]), np.flatnonzero(~usable[:, 0] & usable[:, 1])
    rows = np.concatenate([first, second, np.flatnonzero(both)])
    br = np.concatenate([np.zeros(first.size, int), np.ones(rows.size - first.size, int)])
    slot = np.concatenate([np.zeros(first.size + second.size, int), np.ones(rows.size - first.size - second.size, int)])
    phi4 = _pointer_phi(pa, sigma, pitch[:, None])  # (N, 2)
    n_int = 18
    width = np.zeros((n, n_slots, n_int))
    mid = np.zeros((n, n_slots, n_int))
    pair = np.zeros((n, n_slots), int)  # base branch of each slot
    pair[rows, slot] = br
    if rows.size:
        f4, r, h = phi4[rows, br], R[rows, br], H[rows, br]
        L1, L2, L3, L4 = pa.lengths
        b = _wrap(hand_boundaries(pa, r - L4 * np.sin(f4), h - L4 * np.cos(f4), f4), f4[:, None])
        b = np.sort(b, axis=-1)  # NaN last
        # Absent boundaries (NaN) become the first one + 2 pi: the wrap-around interval, then empty ones.
        b = np.fmin(b, b[:, :1] + TWO_PI)
        nxt = np.concatenate([b[:, 1:], b[:, :1] + TWO_PI], axis=1)
        w = nxt - b
        m = 0.5 * (b + nxt)
        # A cheap necessary condition first (the arithmetic of planar_joints): the pointer joint within its limits.
        q5 = _wrap(pa.sign * (f4[:, None] - m) - pa.offsets[4], pa.centers[4])
        w[(lo[4] - q5 > _ANGLE_TOL) | (q5 - hi[4] > _ANGLE_TOL)] = 0.0
        width[rows, slot] = w
        mid[rows, slot] = m
    width = width.reshape(n, -1)
    mid = mid.reshape(n, -1)
    q = np.full((n, 5), np.nan)
    hand = np.full(n, np.nan)
    chosen_w = np.zeros(n)
    answered = np.zeros(n, bool)
    pending = np.arange(n)
    elbow = np.array([1.0, -1.0])
    for _ in range(width.shape[1]):
        wp = width[pending]
        cand = np.argmax(wp, axis=1)  # the widest left, the first in branch/interval order on a tie
        wk = wp[np.arange(pending.size), cand]
        alive = wk > 0
        pending, cand, wk, wp = pending[alive], cand[alive], wk[alive], wp[alive]
        if pending.size == 0:
            break
        sb = pair[pending, cand // n_int]
        mk = mid[pending, cand]
        qp, valid = planar_joints(pa, R[pending, sb][:, None], H[pending, sb][:, None], phi4[pending, sb][:, None],
                                  mk[:, None], elbow)  # (m, 2, 4)
        good = valid & np.all((lo[1:] - qp <= _ANGLE_TOL) & (qp - hi[1:] <= _ANGLE_TOL), axis=-1)
        found = good.any(axis=1)
        width[pending, cand] = 0.0  # visited
        sel = np.flatnonzero(found)
        sel = sel[~_feasible_tie(pa, width, mid, pair, R, H, phi4, pending[sel], wk[sel])]
        g = pending[sel]
        e = np.argmax(good[sel], axis=1)  # elbow +1 first
        q[g, 0] = q1[g, sb[sel]]
        q[g, 1:] = qp[sel, e]
        hand[g] = _pitch_of(sigma[sb[sel]], mk[sel])
        chosen_w[g] = wk[sel]
        answered[g] = True
        pending = pending[~found]
    return q, hand, chosen_w, answered


def _feasible_tie(pa, width, mid, pair, R, H, phi4, rows, w):
    """For rows whose chosen interval has width w: is another feasible interval as wide to within TIE?

    Only unvisited intervals at least w - TIE wide are checked (mirror images of the chosen one often are,
    and are usually beyond a limit). Marks the checked ones visited.
    """
    lo, hi = pa.limits[:, 0], pa.limits[:, 1]
    tie = np.zeros(rows.size, bool)
    todo = np.arange(rows.size)
    elbow = np.array([1.0, -1.0])
    while todo.size:
        wr = width[rows[todo]]
        j = np.argmax(wr, axis=1)
        close = wr[np.arange(todo.size), j] >= w[todo] - TIE
        todo, j = todo[close], j[close]
        if todo.size == 0:
            break
        r = rows[todo]
        sb = pair[r, j // 18]
        qp, valid = planar_joints(pa, R[r, sb][:, None], H[r, sb][:, None], phi4[r, sb][:, None],
                                  mid[r, j][:, None], elbow)
        good = (valid & np.all((lo[1:] - qp <= _ANGLE_TOL) & (qp - hi[1:] <= _ANGLE_TOL), axis=-1)).any(axis=1)
        tie[todo[good]] = True
        width[r, j] = 0.0
        todo = todo[~good]
    return tie


def _key(pitches, w):
    """The pitch rule as a score (larger is better): comfortable pitches by steepness, then by hand range."""
    steepness = np.abs(_wrap(pitches - DOWN))
    return np.where(w >= COMFORT_HAND_RANGE, -steepness, np.where(w > 0, w - 10.0, -np.inf))


def _scan_pitch(pa, out: Choice, idx, q1, R, H, sigma, seeds):
    """Pointer pitch for targets idx (straight down was not comfortable).

    A 6 deg grid, visited in rings of growing distance from straight down so that a target stops at the
    first ring with a comfortable pitch; then 0.5 deg steps between that pitch and its steeper neighbour.
    Targets with no comfortable pitch on the grid take its widest hand range, refined +-6 deg. When the
    grid finds nothing but comes within NEAR_MISS of the limits, 0.25 deg steps around its nearest miss
    (at the edge of the workspace a target can be reachable over a pitch range narrower than the grid).
    """
    n = idx.size
    rows = np.arange(n)
    best_key = np.full(n, -np.inf)
    best_pitch = np.zeros(n)
    best_w = np.zeros(n)
    miss = np.full(n, np.inf)
    miss_pitch = np.zeros(n)
    todo = rows
    # Rings save work in a batch (most targets stop at the first); for a few targets one call is faster.
    for ring in (COARSE_RINGS if n > 4 else [np.concatenate(COARSE_RINGS)]):
        if todo.size == 0:
            break
        grid = np.broadcast_to(ring, (todo.size, ring.size))
        w, _, _, worst, worst_q = _pick(pa, q1[todo], R[todo], H[todo], sigma[todo], grid,
                                        None if seeds is None else seeds[todo])
        _keep_least_violation(out, idx[todo], worst, worst_q)
        key = _key(grid, w)
        b = np.argmax(key, axis=1)
        r = np.arange(todo.size)
        kb = key[r, b]
        up = kb > best_key[todo]
        best_key[todo[up]], best_pitch[todo[up]], best_w[todo[up]] = kb[up], ring[b][up], w[r, b][up]
        m = np.argmin(worst, axis=1)
        closer = worst[r, m] < miss[todo]
        miss[todo[closer]], miss_pitch[todo[closer]] = worst[r, m][closer], ring[m][closer]
        todo = todo[best_w[todo] < COMFORT_HAND_RANGE]
    comfy = best_w >= COMFORT_HAND_RANGE
    toward = -np.sign(_wrap(best_pitch - DOWN))
    passes = [
        (comfy, best_pitch[:, None] + toward[:, None] * STEEPER_OFFSETS),
        (~comfy & (best_w > 0), best_pitch[:, None] + REFINE_OFFSETS),
        ((best_w <= 0) & (miss < NEAR_MISS), miss_pitch[:, None] + EDGE_OFFSETS),
    ]
    for sel, grids in passes:
        sub = np.flatnonzero(sel)
        if sub.size == 0:
            continue
        pitches = grids[sub]
        w, q, hand, worst, worst_q = _pick(pa, q1[sub], R[sub], H[sub], sigma[sub], pitches,
                                           None if seeds is None else seeds[sub])
        r = np.arange(sub.size)
        b = np.argmax(_key(pitches, w), axis=1)
        bw = w[r, b]
        tgt = idx[sub]
        better = bw > out.hand_range[tgt]
        chosen = tgt[better]
        out.q[chosen] = q[r, b][better]
        out.pitch[chosen] = _wrap(pitches[r, b][better])
        out.hand_pitch[chosen] = hand[r, b][better]
        out.hand_range[chosen] = bw[better]
        out.ok[chosen] = True
        _keep_least_violation(out, tgt, worst, worst_q)


def _keep_least_violation(out: Choice, tgt, worst, worst_q):
    """Remember, per target, the candidate closest to the limits (for the 'needs ... limit ...' message)."""
    r = np.arange(tgt.size)
    wi = np.argmin(worst, axis=1)
    wv = worst[r, wi]
    lower = wv < out.worst[tgt]
    out.worst[tgt[lower]] = wv[lower]
    out.worst_q[tgt[lower]] = worst_q[r, wi][lower]


def branches(pa: PlanarArm, target, pitch, hand_pitch=None, yaw_default=0.0):
    """Every closed-form branch for one target (3,) at pointer pitch (rad).

    With hand_pitch given: the 4 branches (base facing/away x elbow +/-) at that hand pitch, whether or
    not they are within the limits. Without: the middle of every feasible hand interval of every branch
    (all within limits). Returns q (K, 5), within-limits mask (K,), base facing (K,), elbow sign (K,),
    hand pitch (K,).
    """
    t = np.asarray(target, dtype=float)[None, :]
    q1, R, H, sigma, inside = planar_target(pa, t, yaw_default)
    q1, R, H = q1[0], R[0], H[0]
    phi4 = _pointer_phi(pa, sigma, pitch)
    if hand_pitch is not None:
        phi3 = _direction_angle(sigma, hand_pitch)
        elbow = np.array([1.0, -1.0])
        qp, valid = planar_joints(pa, R[:, None], H[:, None], phi4[:, None], phi3[:, None], elbow)
        q = np.concatenate([np.broadcast_to(q1[:, None, None], (2, 2, 1)), qp], axis=-1).reshape(-1, 5)
        solvable = valid.reshape(-1) & inside[0]
        q[~solvable] = np.nan
        okl = solvable & np.all(_limit_excess(pa, np.nan_to_num(q, nan=1e9)) <= _ANGLE_TOL, axis=-1)
        facing = np.repeat([True, False], 2)
        el = np.tile(elbow, 2)
        return q, okl, facing, el, np.full(4, float(hand_pitch))
    mid, width, qp, _ = hand_intervals(pa, q1, R, H, phi4)
    keep = (width > 0) & inside[0]
    s_idx, i_idx, e_idx = np.nonzero(keep)
    qs = np.column_stack([q1[s_idx], qp[s_idx, i_idx, e_idx]])
    return (qs, np.ones(len(qs), bool), s_idx == 0, np.array([1.0, -1.0])[e_idx],
            _pitch_of(sigma[s_idx], mid[s_idx, i_idx]))


# --- Scalar fast path: the same formulas for one target in Python floats (numpy's call overhead dominates
# at this size). ``choose_one`` returns exactly what ``choose`` returns for a target it can answer
# (tests compare them to 1e-12) and None otherwise, so the caller falls back to ``choose``.


def _wrap1(angle, center):
    return angle - TWO_PI * math.floor((angle - center + math.pi) / TWO_PI)


def _intervals1(c, R, H, phi4):
    """Hand-angle intervals of one base branch (scalar hand_intervals before the limit check): [(width, mid)]."""
    L1, L2, L3, L4 = c[3]
    K, s_sh, c_sh, m2, bend2, delta2, pointer = c[10:]
    acos, atan2, sin, cos = math.acos, math.atan2, math.sin, math.cos
    p5r = R - L4 * sin(phi4)
    p5h = H - L4 * cos(phi4)
    rho2 = p5r * p5r + p5h * p5h
    rho = max(math.sqrt(rho2), 1e-300)
    g5 = atan2(p5r, p5h)
    b = [phi4 - pointer[0], phi4 - pointer[1]]
    base, den = rho2 + L3 * L3, 2 * L3 * rho
    for k in K:
        v = (base - k) / den
        if -1.0 <= v <= 1.0:
            a = acos(v)
            b += (g5 + a, g5 - a)
    for sn, cs in zip(s_sh, c_sh):
        vr = p5r - L1 * sn
        vh = p5h - L1 * cs
        rv2 = vr * vr + vh * vh
        v = (rv2 + L3 * L3 - L2 * L2) / (2 * L3 * max(math.sqrt(rv2), 1e-300))
        if -1.0 <= v <= 1.0:
            gv, a = atan2(vr, vh), acos(v)
            b += (gv + a, gv - a)
    base, den = rho2 + L1 * L1, 2 * L1 * rho
    for i in (0, 1):
        v = (base - m2[i]) / den
        if -1.0 <= v <= 1.0:
            a = acos(v)
            phi1 = g5 + a
            b.append(atan2(p5r - L1 * sin(phi1), p5h - L1 * cos(phi1)) - bend2[i] + delta2[i])
            phi1 = g5 - a
            b.append(atan2(p5r - L1 * sin(phi1), p5h - L1 * cos(phi1)) - bend2[i + 2] + delta2[i + 2])
    shift = math.pi - phi4
    b = sorted([v - TWO_PI * math.floor((v + shift) / TWO_PI) for v in b])  # _wrap(b, phi4)
    b.append(b[0] + TWO_PI)
    return [(e - a, 0.5 * (a + e)) for a, e in zip(b, b[1:])]


def _joints1(c, q1, R, H, phi4, phi3, elbows=(1.0, -1.0)):
    """Scalar planar_joints plus the limit check, for each elbow branch in turn: the first (q1..q5) within
    the limits (to _ANGLE_TOL), else None. q1 must be within its limit already."""
    L1, L2, L3, L4 = c[3]
    s, off, lo, hi, ctr = c[4], c[5], c[7], c[8], c[9]
    q5 = s * (phi4 - phi3) - off[4]
    q5 -= TWO_PI * math.floor((q5 - ctr[4] + math.pi) / TWO_PI)
    if lo[4] - q5 > _ANGLE_TOL or q5 - hi[4] > _ANGLE_TOL:
        return None
    wr = R - L4 * math.sin(phi4) - L3 * math.sin(phi3)
    wh = H - L4 * math.cos(phi4) - L3 * math.cos(phi3)
    cb = (wr * wr + wh * wh - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    if not abs(cb) <= 1.0 + 1e-12:
        return None
    cb = min(max(cb, -1.0), 1.0)
    bend = math.acos(cb)
    inner = math.atan2(L2 * math.sqrt(1.0 - cb * cb), L1 + L2 * cb)
    toward = math.atan2(wr, wh)
    for elbow in elbows:
        eps = elbow * bend
        phi1 = toward - elbow * inner
        q2 = s * (phi1 - math.pi / 2) - off[1]
        q2 -= TWO_PI * math.floor((q2 - ctr[1] + math.pi) / TWO_PI)
        if lo[1] - q2 > _ANGLE_TOL or q2 - hi[1] > _ANGLE_TOL:
            continue
        q3 = s * eps - off[2]
        q3 -= TWO_PI * math.floor((q3 - ctr[2] + math.pi) / TWO_PI)
        if lo[2] - q3 > _ANGLE_TOL or q3 - hi[2] > _ANGLE_TOL:
            continue
        q4 = s * (phi3 - (phi1 + eps)) - off[3]
        q4 -= TWO_PI * math.floor((q4 - ctr[3] + math.pi) / TWO_PI)
        if lo[3] - q4 > _ANGLE_TOL or q4 - hi[3] > _ANGLE_TOL:
            continue
        return q1, q2, q3, q4, q5
    return None


def _branches1(c, x, y, z, yaw_default):
    """Scalar yaw_branches + planar_target + _usable_branches: [(q1, R, H, sigma)] of the branches with the yaw
    within its limit (the others have no solution), or None off the offset cylinder."""
    height, radial, e = c[0], c[1], c[2]
    off0, lo, hi, ctr = c[5][0], c[7][0], c[8][0], c[9][0]
    rho2 = x * x + y * y
    if not rho2 >= e * e:
        return None
    if rho2 < 1e-24:  # on the base axis: rho < 1e-12
        az = yaw_default + off0
        shift = 0.0 if e == 0.0 else math.asin(min(max(e, -1.0), 1.0))
    else:
        az = math.atan2(y, x)
        shift = 0.0 if e == 0.0 else math.asin(min(max(e / math.sqrt(rho2), -1.0), 1.0))
    radius = math.sqrt(max(rho2 - e * e, 0.0))
    H = z - height
    out = []
    for psi, r, sigma in ((az - shift, radius, 1.0), (az - math.pi + shift, -radius, -1.0)):
        q1 = _wrap1(psi - off0, ctr)
        # A branch with the yaw beyond its limit has no solution. (_usable_branches keeps the one closer to its
        # limit when neither is usable, for the reason message; it has no feasible interval either.)
        if lo - q1 <= _ANGLE_TOL and q1 - hi <= _ANGLE_TOL:
            out.append((q1, r - radial, H, sigma))
    return out


NO_SOLUTION = (None, math.nan, 0.0)  # choose_one's answer when nothing is within the limits at that pitch


def choose_one(pa: PlanarArm, x, y, z, pitch, seed=None):
    """The closed-form choice for one target (m) at one pointer pitch (rad), seed (5,) floats or None.

    Returns (q tuple (5,), hand_pitch, hand_range) -- the same as ``choose`` --, (None, nan, 0.0) when no
    hand interval is within the limits at this pitch, or None when ``choose`` must decide: the target is
    off the offset cylinder, or two feasible intervals tie to within TIE.
    """
    c = pa.scalar
    branches = _branches1(c, x, y, z, 0.0 if seed is None else seed[0])
    if branches is None:
        return None
    cands = []  # (-width, branch index, interval index, middle, branch) of the intervals with room
    sg, off4, ctr4, lo4, hi4 = c[4], c[5][4], c[9][4], c[7][4], c[8][4]
    for s, (q1, R, H, sigma) in enumerate(branches):
        phi4 = math.atan2(sigma * math.cos(pitch), math.sin(pitch)) - sg * c[6]
        for i, (w, mid) in enumerate(_intervals1(c, R, H, phi4)):
            if w > 0:
                q5 = sg * (phi4 - mid) - off4  # the pointer joint first: a cheap necessary condition
                q5 -= TWO_PI * math.floor((q5 - ctr4 + math.pi) / TWO_PI)
                if lo4 - q5 <= _ANGLE_TOL and q5 - hi4 <= _ANGLE_TOL:
                    cands.append((-w, s, i, mid, q1, R, H, phi4, sigma))
    if seed is None:
        cands.sort()  # widest first; the first in branch/interval order on a tie (like np.argmax)
        for k, cand in enumerate(cands):
            q = _joints1(c, cand[4], cand[5], cand[6], cand[7], cand[3])
            if q is not None:
                w = -cand[0]
                # Another feasible interval as wide to rounding: which one ``choose`` takes depends on
                # the last bit of numpy's arithmetic, so leave the decision to it.
                for other in cands[k + 1:]:
                    if -other[0] < w - TIE:
                        break
                    if _joints1(c, *other[4:8], other[3]) is not None:
                        return None
                return q, math.atan2(math.cos(cand[3]), cand[8] * math.sin(cand[3])), w
        return NO_SOLUTION
    best, best_d = NO_SOLUTION, math.inf
    for cand in cands:  # in branch / interval order: the first on a tie, like np.argmax
        for elbow in (1.0, -1.0):
            q = _joints1(c, *cand[4:8], cand[3], (elbow,))
            if q is None:
                continue
            d = sum(_wrap1(a - b, 0.0) ** 2 for a, b in zip(q[1:], seed[1:])) + _wrap1(q[0] - seed[0], 0.0) ** 2
            if d < best_d:
                best_d, best = d, (q, math.atan2(math.cos(cand[3]), cand[8] * math.sin(cand[3])), -cand[0])
    return best


def tip_position1(pa: PlanarArm, q):
    """Scalar tip_positions: q (5,) floats -> (x, y, z) metres."""
    c = pa.scalar
    s, off, (L1, L2, L3, L4) = c[4], c[5], c[3]
    sin, cos = math.sin, math.cos
    a1 = math.pi / 2 + s * (q[1] + off[1])
    a2 = a1 + s * (q[2] + off[2])
    a3 = a2 + s * (q[3] + off[3])
    a4 = a3 + s * (q[4] + off[4])
    r = c[1] + L1 * sin(a1) + L2 * sin(a2) + L3 * sin(a3) + L4 * sin(a4)
    h = c[0] + L1 * cos(a1) + L2 * cos(a2) + L3 * cos(a3) + L4 * cos(a4)
    psi = q[0] + off[0]
    cs, sn = cos(psi), sin(psi)
    return r * cs - c[2] * sn, r * sn + c[2] * cs, h


def main():
    """Solve a few table points of the default arm and print the joints and the pitch chosen."""
    from arpa.kinematics import tip_position
    from arpa.model import load_arm

    arm = load_arm()
    pa = planar_arm(arm)
    pts = np.array([[0.12, 0.0, 0.0], [0.10, 0.10, 0.0], [0.06, 0.0, 0.0], [0.19, 0.0, 0.0]])
    c = choose(pa, pts)
    for p, ok, q, pitch in zip(pts, c.ok, c.q, c.pitch):
        err = np.linalg.norm(tip_position(arm, q) - p) if ok else float("nan")
        print(f"{p} ok={ok} pitch={math.degrees(pitch):7.2f} deg q={np.degrees(q).round(2)} deg err={err:.1e} m")


if __name__ == "__main__":
    main()
