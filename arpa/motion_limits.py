"""The arm's motion limits: the servos' speed limits (``servo.speed_deg_s`` in each joint) and the [motion]
section's acceleration limits, per joint, as the arm file gives them and as the firmware uses them.

    [motion]
    accel_deg_s2 = [3000, 1500, 3000, 4000, 4000]   # base first, degrees per second^2

Every move ramps each joint's speed up and down within its acceleration limit (``arpa.motion``). A file
without a [motion] section gets ``DEFAULT_ACCEL_DEG_S2`` on every joint.
"""

from __future__ import annotations

import math

import numpy as np

from arpa.bounds import in_range

# 100 deg/s^2 takes 1.5 s to reach 150 deg/s; 20000 deg/s^2 is more than an unloaded hobby servo manages
# (0.18 s per 60 deg reached within about 20 ms).
ACCEL_DEG_S2 = (100.0, 20000.0)
DEFAULT_ACCEL_DEG_S2 = 1000.0


def parse_motion(section, n_joints: int, where: str, error) -> tuple[float, ...]:
    """The [motion] section's accel_deg_s2 (n_joints numbers in ACCEL_DEG_S2), checked; error(msg) raises."""
    if section is None:
        return (DEFAULT_ACCEL_DEG_S2,) * n_joints
    if not isinstance(section, dict):
        raise error(f"{where}: [motion] must be a table with accel_deg_s2 = [...]")
    unknown = sorted(set(section) - {"accel_deg_s2"})
    if unknown:
        raise error(f"{where}: [motion] has unknown fields {unknown}; it takes accel_deg_s2 only")
    accel = section.get("accel_deg_s2")
    lo, hi = ACCEL_DEG_S2
    ok = isinstance(accel, list) and len(accel) == n_joints
    ok = ok and all(in_range(a, lo, hi) for a in accel)
    if not ok:
        raise error(
            f"{where}: [motion] 'accel_deg_s2' must list {n_joints} accelerations (deg/s^2, base first), "
            f"each {lo:g}..{hi:g}, got {accel!r}"
        )
    return tuple(float(a) for a in accel)


def speed_limits_us_s(model) -> np.ndarray:
    """Each joint's speed limit (n,) in whole us of pulse width per second, as the firmware uses it."""
    return np.array([int(round(s.speed_us_s)) for s in model.servos], dtype=np.int64)


def accel_limits_us_s2(model) -> np.ndarray:
    """Each joint's acceleration limit (n,) in whole us of pulse width per s^2, as the firmware uses it."""
    return np.array(
        [int(round(math.radians(a) * s.us_per_rad)) for s, a in zip(model.servos, model.accel_deg_s2)],
        dtype=np.int64,
    )
