"""Relaxed postures: the closed-form answer to the pitch-free pointer task (the default of ``arpa.ik.solve``).

With the pointer's pitch free, a yaw + four parallel pitch joints has two angles to spare for a tip position.
The relaxed rule spends them the way a finger curls: the elbow, wrist and pointer joints bend by the same angle
beta (link to link), and the shoulder points the curl at the target. In the arm plane (see
``arpa.ik_closed_form``) write a link direction as the complex number e^{i phi} (phi from the vertical); the
chain from the shoulder is then e^{i phi1} z(beta) with

    z(beta) = L1 + L2 e^{i beta} + L3 e^{2 i beta} + L4 e^{3 i beta},
    d^2 = |z(beta)|^2 = C0 + 2 (a1 cos beta + a2 cos 2 beta + a3 cos 3 beta),

so the distance d from the shoulder axis to the target fixes beta through a cubic in cos(beta), and
phi1 = angle(target) - angle(z(beta)). Three families, tried in this order:

0. **relaxed**: elbow = wrist = pointer bend (the cubic above);
1. **shoulder pinned**: when the curl would take the shoulder past its limit, the shoulder stays a margin
   inside it and the wrist and pointer bend equally (a quadratic in cos beta), the elbow free;
2. **shoulder and elbow pinned**: both a margin inside a limit, wrist and pointer by the law of cosines.

A candidate counts only when every joint after the base is at least the margin inside its limits (the base
angle is set by the target's direction): 1 deg, or where no family manages that, 0.25 deg (``MARGINS``).
Within the first family that has one, the answer is the candidate whose free joints stay farthest from
their limits, or with a seed the one nearest the seed (joint space).
Each candidate is one closed-form evaluation, so the whole rule costs a few microseconds per target. When
no family has a candidate (a reachable target only right at the edge of the workspace: none of 10,000
targets over arpa2018's joint space or on its table ring; every unreachable target), ``arpa.ik`` falls
back on the exact search of ``arpa.ik_closed_form`` (steepest comfortable pitch), which also says why a
target cannot be reached.

``relaxed_one`` (one target, Python floats) and ``relaxed_many`` (numpy) return the same answers.
Units: metres and radians.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arpa import ik_closed_form as cf

MARGINS = (math.radians(1.0), math.radians(0.25))  # rad: room to every limit but the base's, preferred first
FAMILIES = ("relaxed", "shoulder pinned", "shoulder and elbow pinned")
TIE = 1e-9  # rad (or rad^2 with a seed): scores this close count as equal; the first candidate wins
_TOL = 1e-12  # rad: a pinned joint sits exactly at the margin; count it as inside despite rounding
_CACHE: dict[tuple, tuple] = {}


class _Constants(NamedTuple):
    """What the families need of one arm at one margin, as Python floats (radians, metres)."""

    L1: float
    L2: float
    L3: float
    L4: float
    s: float  # sign of the pitch axes
    off: tuple  # D-H theta offsets of joints 1..5
    lo: tuple  # joint limits
    hi: tuple
    cubic: tuple  # relaxed family: a c^3 + b c^2 + c' c + d0 - d^2 = 0 in c = cos(beta)
    quad: tuple  # shoulder-pinned family: a c^2 + b c + c0 - |V|^2 = 0
    pins: tuple  # the two pinned shoulder angles
    shoulder: tuple  # their in-plane angles phi1
    corners: tuple  # (q2, q3, phi2, wrist r, wrist h) of the four shoulder-and-elbow pins
    usable: bool  # the cubic and the quadratic need every link
    ctr: tuple  # limit centres (where angles are wrapped around)
    lo_m: tuple  # the limits narrowed by the margin (less _TOL)
    hi_m: tuple


def _constants(pa: cf.PlanarArm, margin: float) -> _Constants:
    """Coefficients of the families for this arm and margin (rad), as Python floats (cached per PlanarArm)."""
    hit = _CACHE.get((id(pa), margin))
    if hit is not None and hit[0] is pa:
        return hit[1]
    L1, L2, L3, L4 = (float(v) for v in pa.lengths)
    s = pa.sign
    off = tuple(float(v) for v in pa.offsets)
    lo = tuple(float(v) for v in pa.limits[:, 0])
    hi = tuple(float(v) for v in pa.limits[:, 1])
    a1, a2, a3 = L1 * L2 + L2 * L3 + L3 * L4, L1 * L3 + L2 * L4, L1 * L4
    cubic = (8 * a3, 4 * a2, 2 * (a1 - 3 * a3), L1 * L1 + L2 * L2 + L3 * L3 + L4 * L4 - 2 * a2)
    quad = (4 * L2 * L4, 2 * (L2 * L3 + L3 * L4), L2 * L2 + L3 * L3 + L4 * L4 - 2 * L2 * L4)
    pins = (lo[1] + margin, hi[1] - margin)
    shoulder = tuple(math.pi / 2 + s * (q2 + off[1]) for q2 in pins)  # in-plane angle phi1 of each pin
    corners = []
    for q2, phi1 in zip(pins, shoulder):
        for q3 in (lo[2] + margin, hi[2] - margin):
            phi2 = phi1 + s * (q3 + off[2])
            corners.append((q2, q3, phi2, L1 * math.sin(phi1) + L2 * math.sin(phi2),
                            L1 * math.cos(phi1) + L2 * math.cos(phi2)))
    usable = all(v > 0 for v in (L1, L2, L3, L4))  # the cubic and quadratic need every link
    ctr = tuple(0.5 * (a + b) for a, b in zip(lo, hi))
    lo_m = tuple(v + margin - _TOL for v in lo)
    hi_m = tuple(v - margin + _TOL for v in hi)
    const = _Constants(L1, L2, L3, L4, s, off, lo, hi, cubic, quad, pins, shoulder, tuple(corners), usable, ctr,
                       lo_m, hi_m)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[(id(pa), margin)] = (pa, const)
    return const


# --- One target, Python floats ---------------------------------------------------------------------------


def _cubic_roots1(a, b, c, d):
    """Real roots of a x^3 + b x^2 + c x + d (a != 0) in [-1, 1], polished by one Newton step."""
    b, c, d = b / a, c / a, d / a
    p = c - b * b / 3.0
    q = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d
    disc = 0.25 * q * q + p * p * p / 27.0
    if disc >= 0.0:
        sq = math.sqrt(disc)
        roots = (math.cbrt(-0.5 * q + sq) + math.cbrt(-0.5 * q - sq) - b / 3.0,)
    else:  # three real roots (p < 0 here)
        r = 2.0 * math.sqrt(-p / 3.0)
        th = math.acos(min(max(3.0 * q / (p * r), -1.0), 1.0)) / 3.0
        roots = tuple(r * math.cos(th - 2.0 * math.pi * k / 3.0) - b / 3.0 for k in range(3))
    out = []
    for x in roots:
        f, df = ((x + b) * x + c) * x + d, (3.0 * x + 2.0 * b) * x + c
        if df != 0.0:
            x -= f / df
        if -1.0 - 1e-12 <= x <= 1.0 + 1e-12:
            out.append(min(max(x, -1.0), 1.0))
    return out


def _quadratic_roots1(a, b, c):
    """Real roots of a x^2 + b x + c (a != 0) in [-1, 1]."""
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    sq = math.sqrt(disc)
    return [min(max(x, -1.0), 1.0) for x in ((-b + sq) / (2 * a), (-b - sq) / (2 * a)) if -1.0 - 1e-12 <= x <= 1.0 + 1e-12]


def _bend1(value, j, s, off, ctr):
    """Joint j (0-based) from a physical angle (rad): q = s * value - offset, wrapped around the limit centre."""
    return cf._wrap1(s * value - off[j], ctr[j])


def _candidates1(k, const, R, H):
    """Family k's candidates for one in-plane target (R, H) from the shoulder that keep joints 2..5 at least
    const's margin inside their limits: [(room, q2, q3, q4, q5)], room being the free joints' least room (rad)."""
    L1, L2, L3, L4, s, off, lo, hi, cubic, quad, pins, shoulder, corners, usable, ctr, lo_m, hi_m = const
    out = []
    if k == 0:
        if not usable:
            return out
        toward = math.atan2(R, H)
        for c in _cubic_roots1(cubic[0], cubic[1], cubic[2], cubic[3] - (R * R + H * H)):
            beta, lean = math.acos(c), None
            for sign in (1.0, -1.0):
                b = sign * beta
                q3 = _bend1(b, 2, s, off, ctr)
                if not lo_m[2] <= q3 <= hi_m[2]:
                    continue
                q4 = _bend1(b, 3, s, off, ctr)
                q5 = _bend1(b, 4, s, off, ctr)
                if not (lo_m[3] <= q4 <= hi_m[3] and lo_m[4] <= q5 <= hi_m[4]):
                    continue
                if lean is None:
                    s1 = math.sqrt(1.0 - c * c)
                    s2, c2 = 2 * s1 * c, 2 * c * c - 1
                    lean = math.atan2(L2 * s1 + L3 * s2 + L4 * (s1 * c2 + c * s2),
                                      L1 + L2 * c + L3 * c2 + L4 * (c * c2 - s1 * s2))
                q2 = _bend1(toward - sign * lean - math.pi / 2, 1, s, off, ctr)
                if lo_m[1] <= q2 <= hi_m[1]:
                    out.append((min(q2 - lo[1], hi[1] - q2, q3 - lo[2], hi[2] - q3, q4 - lo[3], hi[3] - q4,
                                    q5 - lo[4], hi[4] - q5), q2, q3, q4, q5))
    elif k == 1:
        if not usable:
            return out
        for q2, phi1 in zip(pins, shoulder):
            vr, vh = R - L1 * math.sin(phi1), H - L1 * math.cos(phi1)
            toward = math.atan2(vr, vh)
            for c in _quadratic_roots1(quad[0], quad[1], quad[2] - (vr * vr + vh * vh)):
                beta, lean = math.acos(c), None
                for sign in (1.0, -1.0):
                    b = sign * beta
                    q4 = _bend1(b, 3, s, off, ctr)
                    q5 = _bend1(b, 4, s, off, ctr)
                    if not (lo_m[3] <= q4 <= hi_m[3] and lo_m[4] <= q5 <= hi_m[4]):
                        continue
                    if lean is None:
                        s1 = math.sqrt(1.0 - c * c)
                        lean = math.atan2(L3 * s1 + L4 * 2 * s1 * c, L2 + L3 * c + L4 * (2 * c * c - 1))
                    q3 = _bend1(toward - sign * lean - phi1, 2, s, off, ctr)
                    if lo_m[2] <= q3 <= hi_m[2]:
                        out.append((min(q3 - lo[2], hi[2] - q3, q4 - lo[3], hi[3] - q4, q5 - lo[4], hi[4] - q5),
                                    q2, q3, q4, q5))
    elif L3 * L4 > 0:
        for q2, q3, phi2, er, eh in corners:
            vr, vh = R - er, H - eh
            c = (vr * vr + vh * vh - L3 * L3 - L4 * L4) / (2 * L3 * L4)
            if not abs(c) <= 1.0:
                continue
            bend = math.acos(c)
            toward = math.atan2(vr, vh)
            for sign in (1.0, -1.0):
                eps = sign * bend
                q5 = _bend1(eps, 4, s, off, ctr)
                if not lo_m[4] <= q5 <= hi_m[4]:
                    continue
                q4 = _bend1(toward - math.atan2(L4 * math.sin(eps), L3 + L4 * math.cos(eps)) - phi2, 3, s, off, ctr)
                if lo_m[3] <= q4 <= hi_m[3]:
                    out.append((min(q4 - lo[3], hi[3] - q4, q5 - lo[4], hi[4] - q5), q2, q3, q4, q5))
    return out


def relaxed_one(pa: cf.PlanarArm, x, y, z, seed=None):
    """The relaxed rule for one target (m, base frame), seed (5,) floats or None.

    Returns (q tuple (5,), sigma, family, margin) -- sigma +1 with the base facing the target, -1 turned
    away; family an index into FAMILIES; margin the room kept (rad, one of MARGINS) --, or None when no
    family has a candidate within the limits (then ``arpa.ik`` searches exactly).
    """
    branches = cf._branches1(pa.scalar, x, y, z, 0.0 if seed is None else seed[0])
    if not branches:
        return None
    wrap = cf._wrap1
    for margin in MARGINS:
        const = _constants(pa, margin)
        for family in range(3):
            scored = []
            for q1, R, H, sigma in branches:
                for c in _candidates1(family, const, R, H):
                    q = (q1, c[1], c[2], c[3], c[4])
                    score = c[0] if seed is None else -sum(wrap(a - b, 0.0) ** 2 for a, b in zip(q, seed))
                    scored.append((score, q, sigma))
            if len(scored) == 1:
                return scored[0][1], scored[0][2], family, margin
            if scored:
                top = max(sc for sc, _, _ in scored)
                q, sigma = next((q, sigma) for sc, q, sigma in scored if sc >= top - TIE)  # see _relaxed_many
                return q, sigma, family, margin
    return None


def pitches1(pa: cf.PlanarArm, q, sigma):
    """Pointer pitch and hand pitch (rad, see arpa.ik) of configuration q (5,) on base branch sigma (+1 / -1)."""
    c = pa.scalar
    s, off = c[4], c[5]
    phi3 = math.pi / 2 + s * (q[1] + q[2] + q[3] + off[1] + off[2] + off[3])
    phi4 = phi3 + s * (q[4] + off[4]) + s * c[6]
    return math.atan2(math.cos(phi4), sigma * math.sin(phi4)), math.atan2(math.cos(phi3), sigma * math.sin(phi3))


# --- Many targets, numpy ------------------------------------------------------------------------------------


def _cubic_roots(coef, d):
    """_cubic_roots1 for constant a, b, c and d (u,): roots (3, u), NaN where absent or outside [-1, 1]."""
    a = coef[0]
    b, c = coef[1] / a, coef[2] / a
    d = d / a
    p = c - b * b / 3.0
    q = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d
    disc = 0.25 * q * q + p * p * p / 27.0
    one = disc >= 0.0
    sq = np.sqrt(np.where(one, disc, 0.0))
    x = np.full((3,) + d.shape, np.nan)
    x[0] = np.cbrt(-0.5 * q + sq) + np.cbrt(-0.5 * q - sq) - b / 3.0
    if p < 0.0:  # p is a constant of the arm: three real roots are possible
        r = 2.0 * math.sqrt(-p / 3.0)
        th = np.arccos(np.clip(3.0 * q / (p * r), -1.0, 1.0)) / 3.0
        for k in range(3):
            x[k] = np.where(one, x[k], r * np.cos(th - 2.0 * math.pi * k / 3.0) - b / 3.0)
    f, df = ((x + b) * x + c) * x + d, (3.0 * x + 2.0 * b) * x + c
    x = x - np.divide(f, df, out=np.zeros_like(f), where=df != 0.0)
    return np.where(np.abs(x) <= 1.0 + 1e-12, np.clip(x, -1.0, 1.0), np.nan)


def _quadratic_roots(a, b, c):
    """Real roots of a x^2 + b x + c for constant a, b and c (u,) in [-1, 1]: (2, u), NaN where absent."""
    disc = b * b - 4.0 * a * c
    sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    x = np.stack([(-b + sq) / (2 * a), (-b - sq) / (2 * a)])
    return np.where(np.abs(x) <= 1.0 + 1e-12, np.clip(x, -1.0, 1.0), np.nan)


def _drop_absent(roots):
    """Roots (K, u) without the rows that are NaN for every target (the order of the rest is kept)."""
    return roots[~np.all(np.isnan(roots), axis=1)]


def _candidates(k, const, R, H):
    """Family k for in-plane targets R, H (u,): joints q2..q5 as four arrays (K, u), candidates in
    _candidates1's order (NaN where absent), and which of the four the rule chose (free, 4 bools).
    Candidates come first and targets last, so that numpy's reductions over candidates run fast."""
    L1, L2, L3, L4, s, off, lo, hi, cubic, quad, pins, shoulder, corners, usable, ctr, _, _ = const
    sign = np.array([1.0, -1.0])[:, None]  # (2, 1): against the targets axis
    if k < 2 and not usable:
        return None, None
    if k == 0:
        c = _drop_absent(_cubic_roots(cubic[:3], cubic[3] - (R * R + H * H)))[:, None, :]  # (<=3, 1, u)
        s1 = np.sqrt(1.0 - c * c)
        s2, c2 = 2 * s1 * c, 2 * c * c - 1
        s3, c3 = s1 * c2 + c * s2, c * c2 - s1 * s2
        lean = sign * np.arctan2(L2 * s1 + L3 * s2 + L4 * s3, L1 + L2 * c + L3 * c2 + L4 * c3)
        b = sign * np.arccos(c)  # (<=3, 2, u)
        phi1 = np.arctan2(R, H) - lean
        shape = (-1,) + R.shape
        q2 = cf._wrap(s * (phi1 - math.pi / 2) - off[1], ctr[1]).reshape(shape)
        bent = {}  # joints 3-5 share the bend: computed once per distinct (offset, limit centre)
        for j in (2, 3, 4):
            key = (off[j], lo[j] + hi[j])
            if key not in bent:
                bent[key] = cf._wrap(s * b - off[j], ctr[j]).reshape(shape)
        q3, q4, q5 = (bent[off[j], lo[j] + hi[j]] for j in (2, 3, 4))
        return (q2, q3, q4, q5), (True, True, True, True)
    parts = []
    shape = (-1,) + R.shape
    if k == 1:
        for q2, phi1 in zip(pins, shoulder):
            vr, vh = R - L1 * math.sin(phi1), H - L1 * math.cos(phi1)
            c = _drop_absent(_quadratic_roots(quad[0], quad[1], quad[2] - (vr * vr + vh * vh)))[:, None, :]
            s1 = np.sqrt(1.0 - c * c)
            lean = sign * np.arctan2(L3 * s1 + L4 * 2 * s1 * c, L2 + L3 * c + L4 * (2 * c * c - 1))
            b = sign * np.arccos(c)  # (<=2, 2, u)
            phi2 = np.arctan2(vr, vh) - lean
            q4 = cf._wrap(s * b - off[3], ctr[3]).reshape(shape)
            same = (off[4], lo[4] + hi[4]) == (off[3], lo[3] + hi[3])  # wrist and pointer share the bend
            q5 = q4 if same else cf._wrap(s * b - off[4], ctr[4]).reshape(shape)
            parts.append((np.full(b.shape, q2).reshape(shape),
                          cf._wrap(s * (phi2 - phi1) - off[2], ctr[2]).reshape(shape), q4, q5))
        free = (False, True, True, True)
    else:
        for q2, q3, phi2, er, eh in corners:
            vr, vh = R - er, H - eh
            if L3 * L4 > 0:
                c = (vr * vr + vh * vh - L3 * L3 - L4 * L4) / (2 * L3 * L4)
                c = np.where(np.abs(c) <= 1.0, c, np.nan)
            else:
                c = np.full(R.shape, np.nan)
            eps = sign * np.arccos(c)  # (2, u)
            phi3 = np.arctan2(vr, vh) - np.arctan2(L4 * np.sin(eps), L3 + L4 * np.cos(eps))
            parts.append((np.full(eps.shape, q2), np.full(eps.shape, q3),
                          cf._wrap(s * (phi3 - phi2) - off[3], ctr[3]), cf._wrap(s * eps - off[4], ctr[4])))
        free = (False, False, True, True)
    cols = []
    for j in range(4):  # keep arrays shared between joints shared (they are checked once)
        shared = j > 0 and all(p[j] is p[j - 1] for p in parts)
        cols.append(cols[-1] if shared else np.concatenate([p[j] for p in parts], axis=0))
    return tuple(cols), free


CHUNK = 16384  # targets per vectorized pass: large enough that numpy's per-call cost stays small


def relaxed_many(pa: cf.PlanarArm, targets, seeds=None):
    """The relaxed rule for targets (N, 3) m, seeds (N, 5) or None.

    Returns q (N, 5) radians (NaN rows where no family has a candidate), sigma (N,) (+1 base facing the
    target, -1 turned away; 0 where none), family (N,) (index into FAMILIES, -1 where none) and margin (N,)
    (rad, the room kept; NaN where none).
    """
    targets = np.asarray(targets, dtype=float)
    n = targets.shape[0]
    out = (np.full((n, 5), np.nan), np.zeros(n), np.full(n, -1), np.full(n, np.nan))
    for i in range(0, n, CHUNK):
        part = _relaxed_many(pa, targets[i:i + CHUNK], None if seeds is None else seeds[i:i + CHUNK])
        for whole, piece in zip(out, part):
            whole[i:i + CHUNK] = piece
    return out


def _relaxed_many(pa, targets, seeds):
    n = targets.shape[0]
    q1, R, H, _, inside = cf.planar_target(pa, targets, 0.0 if seeds is None else seeds[:, 0])
    lo, hi = pa.scalar[7], pa.scalar[8]
    usable = (lo[0] - q1 <= cf._ANGLE_TOL) & (q1 - hi[0] <= cf._ANGLE_TOL) & inside[:, None]  # (N, 2)
    q = np.full((n, 5), np.nan)
    sigma = np.zeros(n)
    family = np.full(n, -1)
    kept = np.full(n, np.nan)
    # Work on the usable (target, base branch) pairs only: most targets have one.
    tu, bu = np.nonzero(usable)
    for margin in MARGINS:
        const = _constants(pa, margin)
        lo_m, hi_m = const.lo_m, const.hi_m
        for k in range(3):
            if tu.size == 0:
                return q, sigma, family, kept
            joints, free = _candidates(k, const, R[tu, bu], H[tu, bu])  # 4 x (K, u)
            if joints is None or joints[0].shape[0] == 0:  # no link lengths for it, or no root for any target
                continue
            inl, seen = None, set()
            for j, qj in enumerate(joints, start=1):
                if (id(qj), lo_m[j], hi_m[j]) in seen:  # the same array with the same limits: checked already
                    continue
                seen.add((id(qj), lo_m[j], hi_m[j]))
                ok = (qj >= lo_m[j]) & (qj <= hi_m[j])
                inl = ok if inl is None else inl & ok
            if seeds is None:
                score, seen = None, set()
                for j, qj in enumerate(joints, start=1):
                    if free[j - 1] and (id(qj), lo[j], hi[j]) not in seen:
                        seen.add((id(qj), lo[j], hi[j]))
                        m = np.minimum(qj - lo[j], hi[j] - qj)
                        score = m if score is None else np.minimum(score, m)
            else:
                sd = seeds[tu]
                score = -cf._wrap(q1[tu, bu] - sd[:, 0]) ** 2
                for j, qj in enumerate(joints, start=1):
                    score = score - cf._wrap(qj - sd[:, j]) ** 2
            kk = joints[0].shape[0]
            # The targets still open (tt) and, for each pair, its target's place among them (inv).
            tt, inv = np.unique(tu, return_inverse=True)
            m = tt.size
            # Candidates first (branch, then family order), targets last: numpy reduces fast across rows.
            dense = np.full((2, kk, m), -np.inf)
            dense[bu, :, inv] = np.where(inl, score, -np.inf).T
            dense = dense.reshape(2 * kk, m)
            top = dense.max(axis=0)
            found = np.isfinite(top)
            # The first candidate within TIE of the best: mirror-image postures (base facing / away with the
            # joints negated) score the same up to rounding, and the first (facing) must win in both paths.
            thr = top - TIE
            first = np.zeros(m, dtype=int)
            for c in range(2 * kk - 1, 0, -1):
                first = np.where(dense[c] >= thr, c, first)
            first = np.where(dense[0] >= thr, 0, first)
            local = np.flatnonzero(found)
            rows = tt[local]
            best = first[local]
            br, kj = best // kk, best % kk
            pos = np.full((m, 2), -1)
            pos[inv, bu] = np.arange(tu.size)
            u = pos[local, br]
            q[rows, 0] = q1[rows, br]
            for j, qj in enumerate(joints, start=1):
                q[rows, j] = qj[kj, u]
            sigma[rows] = np.where(br == 0, 1.0, -1.0)
            family[rows] = k
            kept[rows] = margin
            keep = ~found[inv]
            tu, bu = tu[keep], bu[keep]
    return q, sigma, family, kept


def main():
    """Solve a few targets of the default arm with the relaxed rule and print the family used."""
    from arpa.kinematics import tip_position
    from arpa.model import load_arm

    arm = load_arm()
    pa = cf.planar_arm(arm)
    pts = np.array([[0.12, 0.0, 0.0], [0.10, 0.10, 0.15], [0.0, 0.15, 0.25], [0.06, 0.0, 0.0]])
    q, _, family, margin = relaxed_many(pa, pts)
    for p, qi, f, m in zip(pts, q, family, margin):
        name = f"{FAMILIES[f]}, {math.degrees(m):.2f} deg from the limits" if f >= 0 else "none (the exact search decides)"
        err = np.linalg.norm(tip_position(arm, qi) - p) if f >= 0 else float("nan")
        print(f"{p}: {name}; q = {np.degrees(qi).round(1)} deg, error {err:.1e} m")


if __name__ == "__main__":
    main()
