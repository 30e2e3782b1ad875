"""Forward kinematics and the geometric Jacobian, numpy, vectorized over any leading shape.

All poses are 4x4 homogeneous transforms in the arm's base frame (metres); joint angles are radians.
The tool frame's x axis points along the pointer and its z axis is the last pitch axis.
"""

from __future__ import annotations

import numpy as np

from arpa.model import ArmModel, check_joint_vector


def link_transforms(arm: ArmModel, q) -> np.ndarray:
    """The six link transforms T_{i-1,i} (five joints, then the tool): shape (..., 6, 4, 4)."""
    q = check_joint_vector(q)
    theta = np.concatenate([q, np.zeros(q.shape[:-1] + (1,))], axis=-1) + arm.theta_offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(arm.alpha), np.sin(arm.alpha)
    T = np.zeros(theta.shape + (4, 4))
    # Rx(alpha) Tx(a) Rz(theta) Tz(d), multiplied out.
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st
    T[..., 0, 3] = arm.a
    T[..., 1, 0] = st * ca
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -sa
    T[..., 1, 3] = -sa * arm.d
    T[..., 2, 0] = st * sa
    T[..., 2, 1] = ct * sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = ca * arm.d
    T[..., 3, 3] = 1.0
    return T


def joint_frames(arm: ArmModel, q) -> np.ndarray:
    """Base-frame poses of joint frames 1..5 and the tool: shape (..., 6, 4, 4). z of frame i is joint i's axis."""
    links = link_transforms(arm, q)
    frames = np.empty_like(links)
    acc = links[..., 0, :, :]
    frames[..., 0, :, :] = acc
    for i in range(1, links.shape[-3]):
        acc = acc @ links[..., i, :, :]
        frames[..., i, :, :] = acc
    return frames


def forward(arm: ArmModel, q) -> np.ndarray:
    """Tip pose(s) in the base frame: q (..., 5) radians -> (..., 4, 4)."""
    return joint_frames(arm, q)[..., -1, :, :]


def tip_position(arm: ArmModel, q) -> np.ndarray:
    """Pointer-tip position(s) in the base frame: q (..., 5) radians -> (..., 3) metres."""
    return forward(arm, q)[..., :3, 3]


def jacobian(arm: ArmModel, q, frames=None) -> np.ndarray:
    """Geometric Jacobian of the tip in the base frame: (..., 6, 5); rows 0-2 linear (m/rad), 3-5 angular.

    frames: ``joint_frames(arm, q)`` if the caller has them already (saves computing them twice).
    """
    if frames is None:
        frames = joint_frames(arm, q)
    z = frames[..., :5, :3, 2]  # joint axes
    d = frames[..., -1:, :3, 3] - frames[..., :5, :3, 3]  # joint origin -> tip
    J = np.empty(frames.shape[:-3] + (6, 5))
    # z x d written out: np.cross costs more than the rest on the small batches the numerical IK uses
    J[..., 0, :] = z[..., 1] * d[..., 2] - z[..., 2] * d[..., 1]
    J[..., 1, :] = z[..., 2] * d[..., 0] - z[..., 0] * d[..., 2]
    J[..., 2, :] = z[..., 0] * d[..., 1] - z[..., 1] * d[..., 0]
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J


def main():
    """Print the home pose and the tip at a few configurations of the default arm."""
    from arpa.model import load_arm

    arm = load_arm()
    np.set_printoptions(precision=4, suppress=True)
    print(f"{arm.name}: tip at home {tip_position(arm, arm.home)} m")
    for q in ([0.3, 0, 0, 0, 0], [0, 0.5, 0.5, 0.5, 0]):
        print(f"q = {q} rad -> tip {tip_position(arm, q)} m")


if __name__ == "__main__":
    main()
