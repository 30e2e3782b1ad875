"""Closing the loop at the touch: move the arm until the camera sees the pointer's fiducial where the
plan puts it, above the marker before descending (and, if asked, again at the touch).

At a planned pose q_goal the model puts the fiducial (``arpa.fiducial``) at p_goal = FK(q_goal) (with the
servos' sag and play, ``arpa.arm_calibration.shaft_angles``). The camera sees it at pixel (u, v), i.e. at
the table point ``calibration.to_table((u, v), height=z)`` of the height z the model gives it: the error
e = p_goal - p_seen (horizontal, metres) is how far the real arm is from the model. One step of visual
servoing on the fiducial's position Jacobian J (3 x n, ``arpa.statics.point_jacobian``) asks for the
horizontal move e at constant height, damped least squares:

    dq = J^T (J J^T + lambda^2 I)^-1 [e_x, e_y, 0],

scaled down so that no joint turns more than ``MAX_STEP`` per step and ``MAX_TOTAL`` in all. ``correct``
looks, steps, and looks again until |e| is under the tolerance or it has taken ``steps`` steps; the last
step is not moved there but added to the rest of the plan (``shifted``), so the descent that follows
takes it on its way down, and no time is spent on a move of its own or on a look after it. Each look costs
``LOOK_FRAMES`` camera frames: a webcam's first frame after a move was partly exposed during it (and its
readout and transfer lag the exposure), and the shafts trail the command by the servos' lag (band / no-load
speed, 6-15 ms for this arm's servos); the frame after it is the first to see a still arm. The marker is
not looked at here: from above it is mostly hidden under the pointer, so its position is the one the camera
measured before the arm moved (same camera, same calibration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from arpa.arm_calibration import model_params, shaft_angles
from arpa.fiducial import FIDUCIAL_OFFSET, detect_fiducial, expected_radius_px, fiducial_position
from arpa.kinematics import joint_frames
from arpa.model import ArmModel
from arpa.statics import point_jacobian
from arpa.touch_plan import TouchPlan, clearance

DAMPING = 0.01  # m: lambda of the damped least squares
MAX_STEP = math.radians(1.5)  # rad per joint per step
MAX_TOTAL = math.radians(6.0)  # rad per joint over the whole correction
LOOK_FRAMES = 2  # camera frames per look: the shafts settle during the first, the second sees the ball


@dataclass
class Correction:
    """Commanded minus planned angles (n,) rad, steps moved, the error seen at the last look, before the
    last step (mm; NaN if the fiducial was not seen whole, and then dq is what the steps before did), and
    the looks taken (each ``LOOK_FRAMES`` camera frames)."""

    dq: np.ndarray
    steps: int
    error_mm: float
    looks: int


def fiducial_error(model: ArmModel, calibration, q, q_goal, image, sag: bool = True, came=0.0):
    """Horizontal error (2,) m: where the model puts the fiducial commanded to q_goal minus where the camera
    sees it with the arm commanded to q (seen at the height the model gives it there); both with the servos'
    sag and play (the joints arrived the ways came, ``arpa.sag``) unless ``sag`` is False (an exact
    twin). None when it is not seen whole."""
    both = np.array([q, q_goal], dtype=float)
    shafts = shaft_angles(model, model_params(model), both, came) if sag else both
    expected, goal = fiducial_position(model, shafts)
    sighting = detect_fiducial(image, expected_radius_px(calibration, expected))
    if sighting is None:
        return None
    seen = calibration.to_table(np.array([sighting.center]), height=float(expected[2]))[0]
    return goal[:2] - seen


def servo_step(model: ArmModel, q, error_xy, damping: float = DAMPING, max_step: float = MAX_STEP):
    """dq (n,) rad that moves the fiducial by error_xy (2,) m at constant height (damped least squares on
    its position Jacobian), scaled so that no joint turns more than max_step."""
    J = point_jacobian(model, joint_frames(model, q), model.n_joints, FIDUCIAL_OFFSET)
    e = np.array([error_xy[0], error_xy[1], 0.0])
    dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(3), e)
    biggest = np.abs(dq).max()
    return dq if biggest <= max_step else dq * (max_step / biggest)


def correct(
    arm,
    camera,
    calibration,
    q_goal,
    q_start=None,
    steps: int = 4,
    tolerance: float = 0.0005,
    sag: bool = True,
    came=0.0,
) -> Correction:
    """Visual servoing (module doc) toward the fiducial's place at q_goal (rad), the arm commanded to
    q_start (rad, default q_goal) already; a Correction relative to q_goal. Up to `steps` looks, each
    giving a step; every step but the last is moved here, the last is left to the caller's next move (it
    shifts the plan, ``shifted``). sag, came: see fiducial_error."""
    model, q_goal = arm.model, np.asarray(q_goal, dtype=float)
    q, taken, looks, error = np.array(q_goal if q_start is None else q_start, dtype=float), 0, 0, None
    lo, hi = model.joint_limits.T
    while taken < steps:
        for _ in range(LOOK_FRAMES - 1):  # the shafts settle meanwhile (module doc): not used
            camera.read()
        error = fiducial_error(model, calibration, q, q_goal, camera.read(), sag, came)
        looks += 1
        if error is None or np.linalg.norm(error) < tolerance:
            break
        q = np.clip(
            q + servo_step(model, q, error),
            np.maximum(lo, q_goal - MAX_TOTAL),
            np.minimum(hi, q_goal + MAX_TOTAL),
        )
        taken += 1
        if taken < steps:
            arm.move_to(q)
            arm.wait_until_still(15.0)
    error_mm = float("nan") if error is None else float(np.linalg.norm(error) * 1000)
    return Correction(q - q_goal, taken, error_mm, looks)


def shifted(model: ArmModel, plan: TouchPlan, dq, joint_clearance: float) -> TouchPlan | None:
    """The plan with dq (rad) added to its approach pose and every pose of its descent, or None when that
    leaves the joint limits or brings a joint within joint_clearance (m) of the table on the way down."""
    q_approach, descent = plan.q_approach + dq, [q + dq for q in plan.descent]
    path = [q_approach, *descent]
    if not np.all(model.within_limits(np.array(path))):
        return None
    if min(clearance(model, a, b)[0] for a, b in zip(path, path[1:])) < joint_clearance:
        return None
    return replace(
        plan,
        q_approach=q_approach,
        q_touch=descent[-1],
        descent=descent,
        notes=[*plan.notes, "corrected by the camera"],
    )
