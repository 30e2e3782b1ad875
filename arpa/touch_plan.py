"""Planning one touch: joint waypoints that approach a table point from above, descend, and return home.

Every move between waypoints is a straight line in joint space (that is what the servo motion law does), so
a path is checked by sampling each segment and computing how high the joints and the tip stay above the
table (base frame, table at z = 0, metres). The descent from the approach pose is a straight vertical line
of the tip: short joint-space segments between IK poses on the line (``straight_line``), as few as keep the
tip within ``LINE_TOLERANCE`` of it, so the pointer meets the marker from above; the lift retraces them.

The return home is torque-aware by default (``home_rule="torque"``): of a few ways home (``home_candidates``)
the fastest that keeps every servo's gravity load at or under ``LOAD_SHARE`` of its stall torque
(``arpa.path_load``). ``home_rule="2018"`` is the fixed order the 2018 system used: when the shoulder leans
at least 20 deg forward or 30 deg back of home, first fold the wrist, then the elbow, to 90 deg against the
lean, then straighten the wrist, then bring shoulder, elbow, pointer and base home in one move; with a
smaller lean everything goes home at once. ``home_rule="direct"`` moves every joint at once.

``lift_off`` is the first step of a safe return from near the table: straight up, then the way home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from arpa.ik import STEEPEST, solve, solve_many
from arpa.kinematics import joint_frames, tip_position
from arpa.model import ArmModel
from arpa.path_load import LOAD_SHARE, fastest_within, shortest_path_s

SHOULDER, ELBOW, WRIST, POINTER, BASE = 1, 2, 3, 4, 0
FOLD_FORWARD_LEAN = math.radians(20)  # shoulder lean from home (rad) at or beyond which the arm folds first
FOLD_BACKWARD_LEAN = math.radians(-30)
LINE_TOLERANCE = 0.0005  # m: how far the tip may stray from a straight descent
MAX_LINE_SEGMENTS = 8
HOME_RULES = ("torque", "2018", "direct")


@dataclass
class TouchPlan:
    """Joint waypoints (radians) and what was decided on the way. ok=False means: do not move."""

    ok: bool
    reason: str
    target_xyz: np.ndarray
    q_approach: np.ndarray | None = None
    q_touch: np.ndarray | None = None
    pitch: float | None = None
    descent: list[np.ndarray] = field(default_factory=list)  # poses after q_approach, the last = q_touch
    came: list[np.ndarray] = field(default_factory=list)  # per pose of [q_approach, *descent]: each joint's
    # direction of arrival (+1 up, -1 down) when the poses are commands that allow for it (arpa.sag)
    notes: list[str] = field(default_factory=list)

    @property
    def lift(self) -> list[np.ndarray]:
        """The descent retraced: poses after q_touch up to q_approach (radians)."""
        return [*self.descent[-2::-1], self.q_approach]


def clearance(model: ArmModel, q_from, q_to, samples: int = 24) -> tuple[float, float]:
    """Lowest height (m) of the elbow, wrist and pointer joints, and of the tip, along q_from -> q_to."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    q = (1 - s) * np.asarray(q_from, dtype=float) + s * np.asarray(q_to, dtype=float)
    z = joint_frames(model, q)[:, :, 2, 3]  # heights of joint frames 1..n and the tip
    return float(z[:, ELBOW : model.n_joints].min()), float(z[:, -1].min())


def line_deviation(model: ArmModel, q_from, q_to, line_from, line_to, samples: int = 24) -> float:
    """Largest distance (m) of the tip from the line through points line_from, line_to (m, base frame) along
    the joint-space move q_from -> q_to (radians)."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    tips = tip_position(model, (1 - s) * np.asarray(q_from, float) + s * np.asarray(q_to, float))
    a, b = np.asarray(line_from, float), np.asarray(line_to, float)
    axis = (b - a) / np.linalg.norm(b - a)
    off = tips - a
    return float(np.linalg.norm(off - np.outer(off @ axis, axis), axis=1).max())


def line_poses(model: ArmModel, a, b, pitch: float, n: int, q_seed) -> list[np.ndarray] | None:
    """Poses (radians) with the tip at a + (b - a) k / n for k = 1..n (points a, b in m, base frame), at the
    given pitch (rad), each IK solution seeded with the one before (the first with q_seed); None if one
    is out of reach."""
    poses, prev = [], np.asarray(q_seed, float)
    for k in range(1, n + 1):
        step = solve(
            model, np.asarray(a, float) + (np.asarray(b, float) - a) * k / n, pitch=pitch, q_seed=prev
        )
        if not step.ok:
            return None
        poses.append(prev := step.q)
    return poses


def straight_line(model: ArmModel, q_from, q_to, pitch: float, tolerance: float = LINE_TOLERANCE):
    """Poses (radians) after q_from, the last = q_to, at equal steps along the straight tip line between
    them (``line_poses``): the fewest steps whose joint-space moves keep the tip within tolerance m of the
    line. None if no pose on the line is in reach or MAX_LINE_SEGMENTS steps are not enough."""
    a, b = tip_position(model, q_from), tip_position(model, q_to)
    for n in range(1, MAX_LINE_SEGMENTS + 1):
        inner = line_poses(model, a, a + (b - a) * (n - 1) / n, pitch, n - 1, q_from) if n > 1 else []
        if inner is None:
            return None
        poses = [*inner, np.asarray(q_to, float)]
        path = [np.asarray(q_from, float), *poses]
        if max(line_deviation(model, p, q, a, b) for p, q in zip(path, path[1:])) <= tolerance:
            return poses
    return None


def plan_touch(
    model: ArmModel,
    table_xy,
    q_now,
    touch_height: float = 0.002,
    approach_height: float = 0.02,
    joint_clearance: float = 0.02,
) -> TouchPlan:
    """IK for touching table point (x, y) m from above: an approach pose approach_height over it, then down.

    Refuses (ok=False, with the reason) when either pose is out of reach or a move would bring a joint within
    joint_clearance of the table or the tip below the touch height.
    """
    xy = np.asarray(table_xy, dtype=float)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise ValueError(f"table_xy must be two finite numbers (metres), got {table_xy!r}")
    target = np.array([xy[0], xy[1], touch_height])
    touch = solve(model, target, pitch=STEEPEST, q_seed=q_now)
    if not touch.ok:
        return TouchPlan(False, f"target ({xy[0]:.3f}, {xy[1]:.3f}) m: {touch.reason}", target)
    above = target + [0.0, 0.0, approach_height]
    approach = solve(model, above, pitch=STEEPEST, q_seed=touch.q)
    if not approach.ok:
        return TouchPlan(
            False,
            f"no approach pose {approach_height * 1000:.0f} mm above the target: {approach.reason}",
            target,
        )
    # Descend at the approach's pitch when the touch point allows it (the pointer then goes straight down);
    # solve_many answers that quickly, without the best-effort search of a failing solve().
    if solve_many(model, target[None], pitch=approach.pitch)[1][0]:
        same_pitch = solve(model, target, pitch=approach.pitch, q_seed=approach.q)
        if same_pitch.ok:
            touch = same_pitch
    descent = straight_line(model, approach.q, touch.q, touch.pitch) if approach_height > 0 else [touch.q]
    if descent is None:
        return TouchPlan(
            False, f"no straight descent within {LINE_TOLERANCE * 1000:.1f} mm is in reach", target
        )
    plan = TouchPlan(True, "", target, approach.q, touch.q, touch.pitch, descent)
    legs = [("travel to the approach pose", q_now, approach.q, touch_height + approach_height / 2)]
    for a, b in zip([approach.q, *descent], descent):
        legs.append(("descent", a, b, touch_height - 1e-4))
    for label, a, b, tip_floor in legs:
        joints_z, tip_z = clearance(model, a, b)
        if joints_z < joint_clearance or tip_z < tip_floor:
            plan.ok = False
            plan.reason = (
                f"unsafe {label}: a joint comes within {joints_z * 1000:.0f} mm of the table "
                f"(needs {joint_clearance * 1000:.0f}) or the tip dips to {tip_z * 1000:.0f} mm"
            )
            return plan
    return plan


def lift_off(model: ArmModel, q_now, height: float) -> list[np.ndarray]:
    """Waypoints (radians) that lift the tip straight up by `height` m when it is lower than that above
    the table (base frame, table at z = 0): one pose at the steepest comfortable pitch, or none when the
    tip is high enough already or no such pose is in reach (then the way home starts where the arm is)."""
    q_now = np.asarray(q_now, dtype=float)
    tip = tip_position(model, q_now)
    if tip[2] >= height:
        return []
    lifted = solve(model, tip + [0.0, 0.0, height], pitch=STEEPEST, q_seed=q_now)
    return [lifted.q] if lifted.ok else []


def fold_2018(model: ArmModel, q_now) -> list[np.ndarray]:
    """2018's return order (module doc): waypoints (radians) from q_now to model.home."""
    q = np.array(q_now, dtype=float)
    home = np.asarray(model.home, dtype=float)
    steps = []
    lean = q[SHOULDER] - home[SHOULDER]
    if lean >= FOLD_FORWARD_LEAN or lean <= FOLD_BACKWARD_LEAN:
        fold = -math.pi / 2 if lean > 0 else math.pi / 2
        for joint, value in ((WRIST, fold), (ELBOW, fold), (WRIST, home[WRIST])):
            lo, hi = model.joint_limits[joint]
            q[joint] = min(max(value, lo), hi)
            steps.append(q.copy())
    steps.append(home.copy())  # shoulder, elbow, pointer and base together
    return steps


def home_candidates(model: ArmModel, q_now) -> list[list[np.ndarray]]:
    """Ways home from q_now (lists of poses, radians): all joints at once; the joints beyond the shoulder
    first, then shoulder and base; shoulder and base first, then the rest; 2018's fold order."""
    q, home = np.asarray(q_now, dtype=float), np.asarray(model.home, dtype=float)
    distal_first, proximal_first = q.copy(), home.copy()
    distal_first[[ELBOW, WRIST, POINTER]] = home[[ELBOW, WRIST, POINTER]]
    proximal_first[[ELBOW, WRIST, POINTER]] = q[[ELBOW, WRIST, POINTER]]
    return [[home], [distal_first, home], [proximal_first, home], fold_2018(model, q)]


def return_home_waypoints(
    model: ArmModel, q_now, home_rule: str = "torque", share: float = LOAD_SHARE
) -> list[np.ndarray]:
    """Waypoints (radians) from q_now to model.home, the last = home. home_rule "torque": the fastest of
    ``home_candidates`` that keeps every servo's gravity load at or under share of its stall torque
    (``arpa.path_load``); "2018": 2018's fold order; "direct": every joint at once."""
    if home_rule not in HOME_RULES:
        raise ValueError(f"home_rule must be one of {HOME_RULES}, got {home_rule!r}")
    if home_rule == "2018":
        return fold_2018(model, q_now)
    if home_rule == "direct":
        return [np.asarray(model.home, dtype=float).copy()]
    return fastest_within(model, q_now, home_candidates(model, q_now), share)


def cycle_bound_s(model: ArmModel, q_start, plan: TouchPlan, fixed_s: float) -> float:
    """The time (s) of one touch cycle at the limits: start -> approach pose -> touch -> approach pose ->
    home, each move the shortest the motion law allows (one joint-space move each way between approach and
    touch), plus fixed_s (the dwell and the camera frames). A bound up to the servo grid: a move's first
    frame comes at the next 20 ms tick after its command, so a cycle can beat it by up to 20 ms a move."""
    poses = [q_start, plan.q_approach, plan.q_touch, plan.q_approach, model.home]
    return shortest_path_s(model, poses) + fixed_s


def touch_bound_s(model: ArmModel, q_start, plan: TouchPlan, fixed_s: float) -> float:
    """The time (s) of the cycle's first part at the limits, ready -> touch: start -> approach pose -> touch
    (as ``cycle_bound_s``, and as near a bound), plus fixed_s (the camera frames before the touch)."""
    return shortest_path_s(model, [q_start, plan.q_approach, plan.q_touch]) + fixed_s
