"""Numerical inverse kinematics for any 5-joint parameter set: damped least squares (Levenberg-Marquardt).

Task: the tip position (metres, base frame) and optionally the pointer pitch (radians, angle of the tool
x axis to the horizontal, measured from the horizontal direction pointing away from the base axis; see
``arpa.ik``). Each iteration linearises with the analytic geometric Jacobian (``arpa.kinematics.jacobian``),
takes the damped step ``dq = (J^T J + lambda I)^-1 J^T e``, clips q to the joint limits (so an answer is
never out of limits) and adapts lambda: accepted steps shrink it, rejected ones grow it. Starts that do
not converge are restarted from random in-limit configurations (seeded, so results are repeatable).
Everything is vectorized over a batch of problems.
"""

from __future__ import annotations

import numpy as np

from arpa.kinematics import jacobian, joint_frames, joint_frames_checked
from arpa.model import ArmModel

PITCH_WEIGHT = 0.1  # metres per radian: 1 rad of pitch error costs like 0.1 m of position error
TOL = 1e-10  # metres (and radians times PITCH_WEIGHT): converged below this residual
READY = np.array([0.0, 0.3, 0.6, 0.6, 0.3])  # a start bent forwards: home (straight up) is singular
LIBRARY_SIZE = 4096  # seeded in-limit poses to start from (their tips are computed once per arm)
FIRST_STARTS = 4  # starts refined side by side in the first pass


def pointer_pitch_from_frames(frames):
    """Pointer pitch (...) in radians from joint frames (..., 6, 4, 4): tool x axis vs the outward horizontal.

    The outward horizontal is the arm's horizontal forward axis (frame 1 x), flipped when the tip is behind
    the base axis, so a pointer aimed away from the base at any base angle has pitch 0 when level.
    """
    t = frames[..., -1, :3, 0]
    tip = frames[..., -1, :3, 3]
    x1 = frames[..., 0, :3, 0]
    side = np.where(np.sum(x1[..., :2] * tip[..., :2], axis=-1) >= 0.0, 1.0, -1.0)
    o = side[..., None] * x1
    return np.arctan2(t[..., 2], np.sum(t * o, axis=-1))


def _residual_and_jacobian(arm, q, target, pitch, has_pitch):
    """Residual (M, 4) = [tip - target, w (pitch - target pitch)] and its Jacobian (M, 4, 5); without a pitch
    task (M, 3) and (M, 3, 5)."""
    frames = joint_frames_checked(arm, q)  # q is clipped to the limits by refine: finite, shape (M, 5)
    J6 = jacobian(arm, q, frames=frames)
    tip = frames[:, -1, :3, 3]
    if not has_pitch:
        return tip - target, J6[:, :3]
    res = np.zeros((q.shape[0], 4))
    res[:, :3] = tip - target
    J = np.zeros((q.shape[0], 4, 5))
    J[:, :3] = J6[:, :3]
    # The pitch row: d(pitch)/dq from omega_i x t (t the tool x axis) against the outward horizontal.
    t = frames[:, -1, :3, 0]
    x1 = frames[:, 0, :3, 0]
    side = np.where(np.sum(x1[:, :2] * tip[:, :2], axis=-1) >= 0.0, 1.0, -1.0)
    o = side[:, None] * x1
    tz, th = t[:, 2], np.sum(t * o, axis=-1)
    dt = np.cross(np.swapaxes(J6[:, 3:], 1, 2), t[:, None, :])  # (M, 5, 3): omega_i x t
    dtz = dt[:, :, 2]
    dth = np.sum(dt * o[:, None, :], axis=-1)
    norm = np.maximum(tz * tz + th * th, 1e-300)
    err = np.arctan2(tz, th) - pitch
    err = (err + np.pi) % (2 * np.pi) - np.pi
    res[:, 3] = PITCH_WEIGHT * np.where(np.isnan(pitch), 0.0, err)
    J[:, 3] = PITCH_WEIGHT * np.where(np.isnan(pitch)[:, None], 0.0, (th[:, None] * dtz - tz[:, None] * dth) / norm[:, None])
    return res, J


def refine(arm: ArmModel, q0, target, pitch=None, max_iter=60, tol=TOL, group=None):
    """Run Levenberg-Marquardt from starts q0 (M, 5) towards targets (M, 3) [and pitches (M,), NaN = free].

    group (M,) ints: starts of the same problem; once one converges the others stop.
    Returns q (M, 5) within limits, the residual norm (M,) and the number of iterations used.
    """
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    q = np.clip(np.array(q0, dtype=float), lo, hi)
    m = q.shape[0]
    has_pitch = pitch is not None
    pitch = np.full(m, np.nan) if pitch is None else np.asarray(pitch, dtype=float)
    lam = np.full(m, 1e-4)
    res, J = _residual_and_jacobian(arm, q, target, pitch, has_pitch)
    cost = np.sum(res * res, axis=1)
    active = np.flatnonzero(cost > tol * tol)
    eye = np.eye(5)
    done = None if group is None else np.zeros(int(group.max()) + 1 if m else 0, bool)  # groups with a converged start
    it = 0
    for it in range(1, max_iter + 1):
        if active.size == 0:
            break
        Ja, ra = J[active], res[active]
        JT = np.swapaxes(Ja, 1, 2)
        A = JT @ Ja + lam[active, None, None] * eye
        g = (JT @ ra[..., None])[..., 0]
        dq = -np.linalg.solve(A, g[..., None])[..., 0]
        # Joints pinned at a limit and pushed further out are frozen, and the step re-solved without them.
        qa = q[active]
        pinned = ((qa <= lo + 1e-12) & (dq < 0)) | ((qa >= hi - 1e-12) & (dq > 0))
        redo = np.flatnonzero(pinned.any(axis=1))
        if redo.size:
            free = ~pinned[redo]
            Jf = Ja[redo] * free[:, None, :]
            A2 = np.swapaxes(Jf, 1, 2) @ Jf + lam[active[redo], None, None] * eye + (~free)[:, :, None] * eye
            g2 = (np.swapaxes(Jf, 1, 2) @ ra[redo][..., None])[..., 0]
            dq[redo] = -np.linalg.solve(A2, g2[..., None])[..., 0] * free
        q_new = np.clip(qa + dq, lo, hi)
        res_new, J_new = _residual_and_jacobian(arm, q_new, target[active], pitch[active], has_pitch)
        cost_new = np.sum(res_new * res_new, axis=1)
        good = cost_new < cost[active]
        ia = active[good]
        q[ia], res[ia], J[ia], cost[ia] = q_new[good], res_new[good], J_new[good], cost_new[good]
        lam[ia] = np.maximum(lam[ia] / 3.0, 1e-12)
        lam[active[~good]] *= 8.0
        converged = cost[active] <= tol * tol
        keep = ~converged & (lam[active] < 1e6)
        if group is not None and converged.any():
            done[group[active[converged]]] = True
            keep &= ~done[group[active]]
        active = active[keep]
    return q, np.sqrt(cost), it


def solve_batch(arm: ArmModel, targets, pitch=None, seeds=None, restarts=32, tol=TOL, max_iter=60, rng_seed=0):
    """Numerical IK for targets (N, 3) [pitch (N,) or None].

    First pass, run side by side: the seed (N, 5) if given, and the poses of a fixed library of in-limit
    configurations whose tips lie nearest the target (in distance from the base axis and height), each
    with the base turned towards the target. Then up to ``restarts`` random in-limit starts for the
    problems that have not converged. Returns q (N, 5) within limits (the best attempt), residual (N,),
    converged mask (N,).
    """
    targets = np.asarray(targets, dtype=float)
    n = targets.shape[0]
    lo, hi = arm.joint_limits[:, 0], arm.joint_limits[:, 1]
    pitch = None if pitch is None else np.asarray(pitch, dtype=float)
    starts = nearest_starts(arm, targets, FIRST_STARTS - (seeds is not None))
    if seeds is not None:
        starts = np.concatenate([np.asarray(seeds, dtype=float)[:, None, :], starts], axis=1)
    q, res = _best_of(arm, starts, targets, pitch, max_iter, tol)
    rng = None
    batch = 8
    for _ in range(0, restarts, batch):
        todo = np.flatnonzero(res > tol)
        if todo.size == 0:
            break
        rng = np.random.default_rng(rng_seed) if rng is None else rng
        tries = rng.uniform(lo, hi, (todo.size, batch, 5))
        qt, rt = _best_of(arm, tries, targets[todo], None if pitch is None else pitch[todo], max_iter, tol)
        better = rt < res[todo]
        res[todo[better]] = rt[better]
        q[todo[better]] = qt[better]
    return q, res, res <= tol


def _best_of(arm, starts, targets, pitch, max_iter, tol):
    """Refine K starts per target (N, K, 5) side by side; the best result per target: q (N, 5), residual (N,)."""
    n, k = starts.shape[:2]
    rep = np.repeat(np.arange(n), k)
    s = face_target(arm, starts.reshape(-1, 5), targets[rep])
    q, res, _ = refine(arm, s, targets[rep], None if pitch is None else pitch[rep], max_iter, tol, group=rep)
    res = res.reshape(n, k)
    j = np.argmin(res, axis=1)
    return q.reshape(n, k, 5)[np.arange(n), j], res[np.arange(n), j]


_LIBRARY: dict[int, tuple[ArmModel, np.ndarray, np.ndarray]] = {}


def nearest_starts(arm: ArmModel, targets, k):
    """k start poses per target (N, k, 5): library poses whose tips are nearest in (radius, height)."""
    hit = _LIBRARY.get(id(arm))
    if hit is None or hit[0] is not arm:
        rng = np.random.default_rng(12345)
        poses = np.vstack([READY, rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (LIBRARY_SIZE - 1, 5))])
        tips = joint_frames(arm, poses)[:, -1, :3, 3]
        key = np.column_stack([np.hypot(tips[:, 0], tips[:, 1]), tips[:, 2]])
        if len(_LIBRARY) > 64:
            _LIBRARY.clear()
        _LIBRARY[id(arm)] = hit = (arm, poses, key)
    _, poses, key = hit
    t = np.column_stack([np.hypot(targets[:, 0], targets[:, 1]), targets[:, 2]])
    idx = np.empty((len(t), k), dtype=int)
    kr, kh = key[:, 0].copy(), key[:, 1].copy()
    for i in range(0, len(t), 256):  # in chunks: the distance table is (chunk, LIBRARY_SIZE)
        dr, dh = t[i:i + 256, :1] - kr, t[i:i + 256, 1:] - kh  # (a sum over an axis of 2 is slow in numpy)
        d = dr * dr + dh * dh
        idx[i:i + 256] = np.argpartition(d, k - 1, axis=1)[:, :k]
    return poses[idx]


def face_target(arm: ArmModel, q, targets):
    """Starts q (M, 5) with the base turned so the tip's azimuth matches the target's (kept within limits)."""
    q = np.array(q, dtype=float)
    tip = joint_frames(arm, q)[:, -1, :3, 3]
    turn = np.arctan2(targets[:, 1], targets[:, 0]) - np.arctan2(tip[:, 1], tip[:, 0])
    near = np.hypot(targets[:, 0], targets[:, 1]) < 1e-9
    q1 = (q[:, 0] + np.where(near, 0.0, turn) + np.pi) % (2 * np.pi) - np.pi
    lo, hi = arm.joint_limits[0]
    flip = (q1 < lo) | (q1 > hi)
    q1 = np.where(flip, (q1 + 2 * np.pi) % (2 * np.pi) - np.pi, q1)
    q[:, 0] = np.clip(q1, lo, hi)
    return q


def main():
    """Solve a few random reachable targets of the default arm and print the convergence."""
    from arpa.kinematics import tip_position
    from arpa.model import load_arm

    arm = load_arm()
    rng = np.random.default_rng(0)
    q_true = rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (5, 5))
    targets = tip_position(arm, q_true)
    q, res, ok = solve_batch(arm, targets)
    for t, r, k in zip(targets, res, ok):
        print(f"target {t.round(4)} m: converged={k} residual={r:.1e} m")


if __name__ == "__main__":
    main()
