"""One interface for every arm backend: the pybullet twin, the serial (real or simulated) firmware, a mirror.

Controller code talks only to ``ArmInterface``. Every backend checks commands the same way, with
``command_pulses``: a bad joint vector raises ValueError, an out-of-limit one raises JointLimitError, and
in both cases nothing moves.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from arpa.model import ArmModel, check_joint_vector


class JointLimitError(ValueError):
    """A commanded joint angle lies outside its limits; the command was refused and nothing moved."""


def command_pulses(model: ArmModel, q) -> np.ndarray:
    """Check a joint command q (5,) radians and return the pulse widths to send (5,) int microseconds.

    Rounds to the nearest microsecond (2018 truncated to whole degrees). Raises ValueError for a wrong
    shape or NaN and JointLimitError for an angle outside the model's limits.
    """
    q = check_joint_vector(q)
    if q.shape != (5,):
        raise ValueError(f"a joint command is one vector of 5 angles (radians), got shape {q.shape}")
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    bad = np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))
    if bad.size:
        parts = [
            f"{model.joint_names[i]} {math.degrees(q[i]):.1f} deg "
            f"(limits {math.degrees(lo[i]):.0f}..{math.degrees(hi[i]):.0f})"
            for i in bad
        ]
        raise JointLimitError("refused, outside joint limits: " + "; ".join(parts) + ". Nothing moved.")
    q = np.clip(q, lo, hi)
    pulses = np.rint([s.to_us(qi) for s, qi in zip(model.servos, q)]).astype(np.int64)
    limits = model.pulse_limits_us()
    return np.clip(pulses, np.ceil(limits[:, 0]), np.floor(limits[:, 1])).astype(np.int64)


def pulses_to_angles(model: ArmModel, pulses_us) -> np.ndarray:
    """Pulse widths (5,) us -> joint angles (5,) radians through each joint's servo calibration."""
    return np.array([s.to_rad(p) for s, p in zip(model.servos, np.asarray(pulses_us, dtype=float))])


class ArmInterface(ABC):
    """What every arm offers. Angles are radians in the order of ``model.joint_names``."""

    model: ArmModel

    @abstractmethod
    def move_to(self, q, duration: float | None = None) -> float:
        """Start a coordinated, speed-limited move to q; returns the planned duration in seconds.

        duration (s) stretches the move if it is longer than the speed limits need. Does not wait.
        """

    @abstractmethod
    def positions(self) -> np.ndarray:
        """Current joint angles (5,) radians, as the servos are being driven now."""

    @abstractmethod
    def is_moving(self) -> bool:
        """True while a move is under way."""

    @abstractmethod
    def wait_until_still(self, timeout: float = 10.0) -> None:
        """Block until the move ends; raise TimeoutError after timeout seconds of the arm's clock."""

    @abstractmethod
    def stop(self) -> None:
        """Hold where the arm is now."""

    @abstractmethod
    def now(self) -> float:
        """The arm's clock in seconds: simulated time for the twin, monotonic wall time for hardware."""

    @abstractmethod
    def close(self) -> None:
        """Release the backend (port, physics client). Safe to call twice."""

    def home(self, duration: float | None = None) -> float:
        """Start a move to the model's home pose (arm straight up)."""
        return self.move_to(self.model.home, duration)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
