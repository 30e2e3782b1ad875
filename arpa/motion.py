"""The servo motion law shared by the firmware and the twin: coordinated, acceleration-limited, time-based,
on 20 ms frames.

Everything is in whole microseconds of pulse width and whole milliseconds, the way the firmware
(``firmware/arpa_arm/motion.cpp``) does it in integer arithmetic, so the twin can follow the firmware exactly.
Every joint of a move follows one time scaling s(t), 0 -> 1, a trapezoid in speed: s accelerates for
``ramp`` ms, cruises, and decelerates for the last ``ramp`` ms of the move's ``T`` ms, so all joints start,
reach their cruise speed, slow down and arrive together.

- A joint moving D us with speed limit v (us/s) and acceleration limit a (us/s^2) needs the cruise-plus-ramp
  time u = T - ramp >= D / v and ramp * u >= D / a. With U = max_j ceil(1000 D_j / v_j) ms and
  A = max_j ceil(10^6 D_j / a_j) ms^2, the shortest move is the trapezoid ramp = ceil(A / U), T = U + ramp
  when that ramp is at most U, else the triangle ramp = ceil(sqrt(A)), T = 2 ramp. A longer requested
  duration stretches the cruise (same ramp). An acceleration limit of 0 means none: ramp = 0, constant speed.
- ``elapsed`` ms after the start (t < T, u = T - ramp) each joint is at start + (target - start) * n / m:
  n / m = t^2 / (2 ramp u) while accelerating, (2 t - ramp) / (2 u) while cruising, and
  1 - (T - t)^2 / (2 ramp u) while decelerating; the division truncates toward zero, as in C. At the k-th
  servo frame after the command (one every 20 ms) elapsed = 20 k; from elapsed >= T on, every joint is at
  its target.
- A new move starts from wherever the joints are, from rest; STOP makes the current position the target.

``Trajectory`` is what every arm backend records of its motion: (t, q) samples on the arm's own clock.
"""

from __future__ import annotations

import math

import numpy as np

FRAME_MS = 20
FRAME_S = FRAME_MS / 1000.0


def _as_int(values) -> np.ndarray:
    return np.asarray(values, dtype=np.int64)


def move_timing_ms(
    start_us, target_us, speed_us_s, accel_us_s2=None, duration_ms: int = 0
) -> tuple[int, int]:
    """(T, ramp) in ms of a coordinated move: its duration and its acceleration (= deceleration) time.

    speed_us_s (us/s) must be positive; accel_us_s2 (us/s^2, None = all 0) 0 or positive, 0 = no limit."""
    delta = np.abs(_as_int(target_us) - _as_int(start_us))
    speed = _as_int(speed_us_s)
    accel = np.zeros_like(speed) if accel_us_s2 is None else _as_int(accel_us_s2)
    if np.any(speed <= 0) or np.any(accel < 0):
        raise ValueError(
            f"speed limits must be positive (us/s), got {speed}; accelerations >= 0, got {accel}"
        )
    cruise = int(((delta * 1000 + speed - 1) // speed).max(initial=0))  # ceil, per joint: U
    limited = accel > 0
    area = int(((delta[limited] * 1_000_000 + accel[limited] - 1) // accel[limited]).max(initial=0))  # A
    if area == 0:
        return max(cruise, int(duration_ms)), 0
    ramp = -(-area // cruise)
    if ramp > cruise:  # no time at cruise speed: a triangle
        ramp = math.isqrt(area - 1) + 1
        cruise = ramp
    return max(cruise + ramp, int(duration_ms)), ramp


def move_duration_ms(start_us, target_us, speed_us_s, duration_ms: int = 0, accel_us_s2=None) -> int:
    """Duration of a coordinated move in ms (``move_timing_ms``); without accel_us_s2, at constant speed:
    the slowest joint at its speed limit, or duration_ms if longer."""
    return move_timing_ms(start_us, target_us, speed_us_s, accel_us_s2, duration_ms)[0]


def scaling_fraction(duration_ms: int, ramp_ms: int, elapsed_ms: int) -> tuple[int, int]:
    """The time scaling s = n / m (integers) elapsed_ms into a move of duration_ms with ramp_ms ramps."""
    t, total, ramp = int(elapsed_ms), int(duration_ms), int(ramp_ms)
    cruise = total - ramp
    if t < ramp:
        return t * t, 2 * ramp * cruise
    if t <= cruise:
        return 2 * t - ramp, 2 * cruise
    return 2 * ramp * cruise - (total - t) ** 2, 2 * ramp * cruise


def pulses_at(start_us, target_us, duration_ms: int, elapsed_ms: int, ramp_ms: int = 0) -> np.ndarray:
    """Pulse widths (us, int) elapsed_ms after the start of a move lasting duration_ms (ramps of ramp_ms)."""
    start = _as_int(start_us)
    target = _as_int(target_us)
    if duration_ms <= 0 or elapsed_ms >= duration_ms:
        return target.copy()
    n, m = scaling_fraction(duration_ms, ramp_ms, elapsed_ms)
    num = (target - start) * n
    step = np.sign(num) * (np.abs(num) // m)  # C division truncates toward zero
    return start + step


class ServoStepper:
    """The motion law as a state machine: call ``frame()`` once per 20 ms servo frame.

    speed_us_s (us/s) and accel_us_s2 (us/s^2, None or 0 = no acceleration limit) per joint."""

    def __init__(self, start_us, speed_us_s, accel_us_s2=None):
        self.current = _as_int(start_us).copy()
        self.set_limits(speed_us_s, accel_us_s2)
        self._start = self.current.copy()
        self._target = self.current.copy()
        self._duration_ms = 0
        self._ramp_ms = 0
        self._elapsed_ms = 0

    def set_limits(self, speed_us_s, accel_us_s2=None) -> None:
        """Speed (us/s) and acceleration (us/s^2; None or 0 = none) limits per joint for the moves that
        start from now on (the firmware's SPEED and ACCEL commands)."""
        self.speed = _as_int(speed_us_s).copy()
        self.accel = np.zeros_like(self.speed) if accel_us_s2 is None else _as_int(accel_us_s2).copy()

    @property
    def target(self) -> np.ndarray:
        return self._target.copy()

    @property
    def moving(self) -> bool:
        return bool(np.any(self.current != self._target))

    def move(self, target_us, duration_ms: int = 0) -> int:
        """Start a coordinated move from the current pulses; returns its duration in ms."""
        self._start = self.current.copy()
        self._target = _as_int(target_us).copy()
        self._duration_ms, self._ramp_ms = move_timing_ms(
            self._start, self._target, self.speed, self.accel, duration_ms
        )
        self._elapsed_ms = 0
        return self._duration_ms

    def stop(self) -> None:
        """Hold where the joints are now."""
        self._start = self.current.copy()
        self._target = self.current.copy()
        self._duration_ms = self._ramp_ms = 0

    def frame(self) -> np.ndarray:
        """Advance one 20 ms frame and return the pulse widths sent in it (us)."""
        if self.moving:
            self._elapsed_ms += FRAME_MS
            self.current = pulses_at(
                self._start, self._target, self._duration_ms, self._elapsed_ms, self._ramp_ms
            )
        return self.current.copy()


class Trajectory:
    """A recorded motion: times t (N,) seconds on the arm's clock, joint angles q (N, n_joints) radians."""

    def __init__(self, n_joints: int):
        self.n_joints = int(n_joints)
        self._t: list[float] = []
        self._q: list[np.ndarray] = []

    def append(self, t: float, q) -> None:
        """Add one sample: time t (s), joint angles q (n_joints,) rad."""
        q = np.array(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"a sample has {self.n_joints} joint angles (radians), got shape {q.shape}")
        self._t.append(float(t))
        self._q.append(q)

    def clear(self) -> None:
        self._t.clear()
        self._q.clear()

    def __len__(self) -> int:
        return len(self._t)

    @property
    def t(self) -> np.ndarray:
        return np.array(self._t)

    @property
    def q(self) -> np.ndarray:
        return np.array(self._q).reshape(-1, self.n_joints)

    def at(self, times) -> np.ndarray:
        """Joint angles (M, n_joints) held from the last sample at or before each time (pulses hold too)."""
        if not self._t:
            raise ValueError("the trajectory is empty")
        idx = np.searchsorted(self.t, np.asarray(times, dtype=float), side="right") - 1
        return self.q[np.clip(idx, 0, len(self) - 1)]
