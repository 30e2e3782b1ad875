"""Servo load along joint-space paths, and the fastest of several paths that keeps every servo under a share
of its stall torque.

A path is a list of poses (radians); the arm moves between consecutive poses in straight joint-space lines
(the motion law). The load of servo j at pose q is an upper bound of the torque it gives there, over its
datasheet stall torque (the arm file's [servo_datasheet] of the joint's servo model):

    load_j = (|tau_j(q)| + I_j(q) a_j) / stall_j,

tau the torque that holds q against gravity (``arpa.statics.gravity_torques``, N m) and I_j a_j the torque
that accelerates everything beyond joint j at the joint's acceleration limit a_j (rad/s^2, [motion]): I_j(q)
is the moment of inertia about the joint's axis of the link masses beyond it, taken as points at their
centres of mass (kg m^2; the links' own inertia and the speed-dependent torques are small beside it).
"""

from __future__ import annotations

import numpy as np

from arpa.arm_interface import command_pulses
from arpa.kinematics import joint_frames
from arpa.model import ArmModel
from arpa.motion import FRAME_MS, FRAME_S, move_duration_ms
from arpa.motion_limits import accel_limits_us_s2, speed_limits_us_s
from arpa.servo_model import servo_specs
from arpa.statics import gravity_torques, point_jacobian
from arpa.urdf import link_masses

LOAD_SHARE = 0.6  # the share of stall torque no servo may exceed on the way home


def has_stall_torques(model: ArmModel) -> bool:
    """True when the arm file gives a servo datasheet for every joint's servo model."""
    return {s.model for s in model.servos} <= set(model.servo_datasheets)


def stall_torques(model: ArmModel) -> np.ndarray:
    """Each joint's servo stall torque (n,) N m, from the arm file's servo datasheets (``servo_specs``)."""
    return np.array([spec.stall_torque_nm for spec in servo_specs(model)])


def inertia_about_joints(model: ArmModel, q) -> np.ndarray:
    """I_j(q) (..., n) kg m^2: the link masses beyond joint j, as points, about joint j's axis, at q rad:
    sum over the masses of m |J_v[:, j]|^2, since a point's speed per rad/s of joint j (its point Jacobian's
    column, ``arpa.statics.point_jacobian``) is its distance from the axis."""
    frames = joint_frames(model, q)
    return sum(
        mass * np.sum(point_jacobian(model, frames, k, com) ** 2, axis=-2)
        for k, (mass, com) in enumerate(link_masses(model))
    )


def load_share(model: ArmModel, q) -> np.ndarray:
    """Each servo's load (..., n) at poses q (..., n) rad, holding against gravity and accelerating at its
    limit, as a share of its stall torque (module doc)."""
    accel = np.radians(model.accel_deg_s2)
    return (np.abs(gravity_torques(model, q)) + inertia_about_joints(model, q) * accel) / stall_torques(model)


def path_poses(poses, samples: int = 16) -> np.ndarray:
    """The poses (m, n) the arm passes through along a path: each straight joint-space move sampled."""
    poses = [np.asarray(p, float) for p in poses]
    s = np.linspace(0.0, 1.0, samples)[:, None]
    moves = [(1 - s) * a + s * b for a, b in zip(poses, poses[1:])]
    return np.concatenate(moves) if moves else np.array(poses)


def peak_share(model: ArmModel, poses) -> np.ndarray:
    """Each servo's largest load share (n,) along a path of poses (radians)."""
    return load_share(model, path_poses(poses)).max(axis=0)


def shortest_move_s(model: ArmModel, q_from, q_to) -> float:
    """Shortest time (s) of the joint-space move q_from -> q_to (radians) at the arm's speed and
    acceleration limits: the motion law's duration, before rounding up to whole 20 ms frames."""
    a, b = command_pulses(model, q_from), command_pulses(model, q_to)
    return move_duration_ms(a, b, speed_limits_us_s(model), accel_us_s2=accel_limits_us_s2(model)) / 1000


def shortest_path_s(model: ArmModel, poses) -> float:
    """Shortest time (s) along a path of poses (radians): its moves' ``shortest_move_s``, not rounded."""
    return float(sum(shortest_move_s(model, a, b) for a, b in zip(poses, poses[1:])))


def path_time_s(model: ArmModel, poses) -> float:
    """Time (s) the arm takes along a path, each move rounded up to whole servo frames (in whole
    milliseconds, as the motion law counts: 140 ms is 7 frames, not the 8 a float division can give)."""
    ms = [round(shortest_move_s(model, a, b) * 1000) for a, b in zip(poses, poses[1:])]
    return sum(-(-m // FRAME_MS) for m in ms) * FRAME_S


def fastest_within(model: ArmModel, q_now, candidates, share: float = LOAD_SHARE) -> list[np.ndarray]:
    """Of candidate paths (lists of poses after q_now, radians), the fastest whose every servo stays at or
    under share of stall torque; if none does, the one with the lowest peak load."""
    paths = [[np.asarray(q_now, float), *c] for c in candidates]
    peaks = [float(peak_share(model, p).max()) for p in paths]
    within = [i for i, peak in enumerate(peaks) if peak <= share]
    if within:
        best = min(within, key=lambda i: path_time_s(model, paths[i]))
    else:
        best = int(np.argmin(peaks))
    return paths[best][1:]
