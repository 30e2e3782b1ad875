"""Feed-forward for the servos' sag and play: command each joint a little past where the plan wants it, so
that it comes to rest on it.

A servo holding the arm's weight stops short of its setpoint by tau / k (``arpa.arm_calibration.
shaft_angles``: tau the joint's gravity torque from ``arpa.statics``, k the servo's stiffness from the arm
file's datasheet), and short by its play p on the side it came from (gear backlash and deadband, measured by
the arm calibration; none without one). The planner's poses say where the joints should *be*; sent as they
are, they leave the tip millimetres low and short at the touch. ``commands_for(model, q, came)`` solves
shaft_angles(q_c, came) = q for the command q_c by the fixed-point steps

    q_c <- q_c + (q - shaft_angles(q_c, came)),

which converge because the sag changes little with the pose (a few steps reach a micro-radian); came (n,)
is the direction each joint moved to get there (+1 up, -1 down, ``arrival_directions``).
``compensated(model, plan, q_start)`` applies it to every pose of a touch plan. What it cannot know, and
leaves to the camera's correction (``arpa.touch_correction``): how far the real stiffness differs from
the datasheet's, and a deadband that a load takes up on one side whichever way the joint came.
Angles in radians.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from arpa.arm_calibration import model_params, shaft_angles
from arpa.kinematics import tip_position
from arpa.model import ArmModel
from arpa.touch_plan import TouchPlan

STEPS = 6  # fixed-point steps: each shrinks the error 10- to 100-fold on this arm (1e-9 rad after 6)
MOVED = 1e-4  # rad: a joint turning less than this between two poses keeps the direction it had


def arrival_directions(path) -> np.ndarray:
    """(len(path) - 1, n): for each pose after the first of path (m, n) rad, the direction each joint last
    moved to reach it: +1 up, -1 down, 0 not moved yet."""
    path, out = np.asarray(path, dtype=float), []
    came = np.zeros(path.shape[1])
    for a, b in zip(path, path[1:]):
        came = np.where(np.abs(b - a) > MOVED, np.sign(b - a), came)
        out.append(came)
    return np.array(out)


def commands_for(model: ArmModel, q, came=0.0) -> np.ndarray:
    """Commands (..., n) rad whose shafts come to rest at q (..., n) rad, arriving the ways came (..., n).

    Example: ``shaft_angles(model, model_params(model), commands_for(model, q, c), c)`` is q to 1e-9 rad."""
    q = np.asarray(q, dtype=float)
    params, q_c = model_params(model), q.copy()
    for _ in range(STEPS):
        q_c = q_c + (q - shaft_angles(model, params, q_c, came))
    return q_c


def compensated(model: ArmModel, plan: TouchPlan, q_start) -> TouchPlan:
    """The plan, reached from q_start (rad), with every pose replaced by its command (``commands_for``) and
    ``came`` set. A command past a joint limit is held at the limit (that joint then errs by the rest, and
    the plan's notes say which)."""
    path = np.array([q_start, plan.q_approach, *plan.descent], dtype=float)
    came = arrival_directions(path)
    wanted = commands_for(model, path[1:], came)
    commands = np.clip(wanted, *model.joint_limits.T)
    notes = [*plan.notes, "commands raised by the modelled sag and play"]
    short = [name for name, cut in zip(model.joint_names, np.any(commands != wanted, axis=0)) if cut]
    if short:
        notes.append(f"{', '.join(short)} held at the limit, short of the sag and play")
    return replace(
        plan,
        q_approach=commands[0],
        q_touch=commands[-1],
        descent=list(commands[1:]),
        came=list(came),
        notes=notes,
    )


def resting_tip(model: ArmModel, plan: TouchPlan, q) -> np.ndarray:
    """Where the model puts the tip (3,) m, base frame, with the arm commanded to q (n,) rad at the end of
    the plan's descent: its shafts sagged and short by their plays when the plan's poses are commands
    (``compensated``), else at q."""
    if not plan.came:
        return tip_position(model, q)
    return tip_position(model, shaft_angles(model, model_params(model), q, plan.came[-1]))
