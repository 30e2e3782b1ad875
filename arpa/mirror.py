"""One command stream to several arms at once (the real arm and its twin: 2018's "1:1 relationship").

``Mirror`` is itself an ``ArmInterface``. A command is checked against every arm's model first and sent to
none of them if any would refuse it, so all arms refuse the same commands (JointLimitError) and nothing
moves. Each arm's motion is recorded as a ``Trajectory`` of (t, q) on that arm's own clock: an arm that
records itself (it has a ``trajectory``, like ``arpa.sim.Twin``, one sample per 20 ms frame) is used as it
is; any other arm is sampled by the mirror while it waits for the move to end.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from arpa.arm_interface import ArmInterface, command_pulses, pulses_to_angles


class Trajectory:
    """A recorded motion: times t (N,) seconds on the arm's clock, joint angles q (N, 5) radians."""

    def __init__(self):
        self._t: list[float] = []
        self._q: list[np.ndarray] = []

    def append(self, t: float, q) -> None:
        self._t.append(float(t))
        self._q.append(np.array(q, dtype=float))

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
        return np.array(self._q).reshape(-1, 5)

    def at(self, times) -> np.ndarray:
        """Joint angles (M, 5) held from the last sample at or before each time (servo pulses hold too)."""
        if not self._t:
            raise ValueError("the trajectory is empty")
        idx = np.searchsorted(self.t, np.asarray(times, dtype=float), side="right") - 1
        return self.q[np.clip(idx, 0, len(self) - 1)]


@dataclass(frozen=True)
class Command:
    """One command the mirror sent: when each arm took it (its own clock, s), the target (5,) rad, the
    requested duration and each arm's planned seconds."""

    times: tuple[float, ...]
    q: np.ndarray
    duration: float | None
    planned: tuple[float, ...]


class Mirror(ArmInterface):
    """Sends every command to all `arms`; the first arm is the primary (positions(), now())."""

    def __init__(self, arms: list[ArmInterface], poll_s: float = 0.005):
        if not arms:
            raise ValueError("a Mirror needs at least one arm")
        self.arms = list(arms)
        self.model = self.arms[0].model
        self.poll_s = poll_s
        self.commands: list[Command] = []
        self._own = [getattr(a, "trajectory", None) if isinstance(getattr(a, "trajectory", None), Trajectory) else None
                     for a in self.arms]
        self._sampled = [Trajectory() for _ in self.arms]
        self.sample()

    @property
    def trajectories(self) -> list[Trajectory]:
        """Each arm's recorded trajectory (t on that arm's clock, q radians), in the order of `arms`."""
        return [own if own is not None else mine for own, mine in zip(self._own, self._sampled)]

    def sample(self) -> None:
        """Record (now, positions) of every arm that does not record itself."""
        for arm, own, traj in zip(self.arms, self._own, self._sampled):
            if own is None:
                traj.append(arm.now(), arm.positions())

    def move_to(self, q, duration: float | None = None) -> float:
        if duration is not None and not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, got {duration!r}")
        for arm in self.arms:  # every arm's check first: refuse for all or send to all
            command_pulses(arm.model, q)
        self.sample()
        times, planned = [], []
        for arm in self.arms:
            planned.append(arm.move_to(q, duration))
            # when the arm took the command: exactly, if it says (the twin), else its clock just after
            exact = getattr(arm, "last_command_time", None)
            times.append(exact if exact is not None else arm.now())
        self.commands.append(Command(tuple(times), np.array(q, dtype=float), duration, tuple(planned)))
        return max(planned)

    def positions(self) -> np.ndarray:
        return self.arms[0].positions()

    def is_moving(self) -> bool:
        return any(arm.is_moving() for arm in self.arms)

    def wait_until_still(self, timeout: float = 10.0) -> None:
        """Wait for the arms on the wall clock (sampling them), then let self-recording arms finish."""
        polled = [arm for arm, own in zip(self.arms, self._own) if own is None]
        end = time.monotonic() + timeout
        while any(arm.is_moving() for arm in polled):
            if time.monotonic() > end:
                raise TimeoutError(f"an arm was still moving after {timeout} s")
            self.sample()
            time.sleep(self.poll_s)
        self.sample()
        for arm, own in zip(self.arms, self._own):
            if own is not None:
                arm.wait_until_still(timeout)

    def stop(self) -> None:
        for arm in self.arms:
            arm.stop()

    def now(self) -> float:
        return self.arms[0].now()

    def close(self) -> None:
        for arm in self.arms:
            arm.close()


# --- synchronization: compare two arms' per-frame records of the same command stream ------------------


def frame_trajectory(model, widths_us, frame_s: float = 0.02) -> Trajectory:
    """A pulse log grouped by servo frame (N, 5) us -> Trajectory with t = frame number x 20 ms."""
    traj = Trajectory()
    for k, w in enumerate(np.asarray(widths_us, dtype=float)):
        traj.append(k * frame_s, pulses_to_angles(model, w))
    return traj


def running_median(x, width: int = 5) -> np.ndarray:
    """Running median along the first axis over `width` samples (odd; the ends mirrored).

    Applied to a tracking error it removes pulse jitter, glitches shorter than width / 2 frames, and keeps
    any error that lasts longer: a lag, a wrong speed, a frame slip.
    """
    if width < 1 or width % 2 == 0:
        raise ValueError(f"width must be an odd number of samples, got {width}")
    x = np.asarray(x, dtype=float)
    h = width // 2
    if len(x) == 0:
        return x.copy()
    pad = [(h, h)] + [(0, 0)] * (x.ndim - 1)
    padded = np.pad(x, pad, mode="reflect" if len(x) > h else "edge")
    return np.median(np.stack([padded[k : k + len(x)] for k in range(width)]), axis=0)


def frames_after(traj: Trajectory, command_times) -> list[np.ndarray]:
    """Split a per-frame trajectory at the commands: for command i, the samples (n_i, 5) strictly after it
    and up to (and including) the last frame before command i + 1."""
    t, q = traj.t, traj.q
    cuts = list(command_times) + [np.inf]
    return [q[(t > cuts[i]) & (t <= cuts[i + 1])] for i in range(len(command_times))]


def tracking_error(a: Trajectory, a_commands, b: Trajectory, b_commands) -> np.ndarray:
    """q_a - q_b (N, 5) rad over every frame after each command, frames matched by their number after it.

    a_commands, b_commands: the times of the same commands on each trajectory's clock. Where one arm's
    stretch is shorter (it got the next command sooner, or stopped recording) it is held at its last sample.
    """
    if len(a_commands) != len(b_commands):
        raise ValueError(f"need the same commands on both clocks, got {len(a_commands)} and {len(b_commands)}")
    def held(s, n):
        return np.vstack([s, np.repeat(s[-1:], n - len(s), axis=0)])

    out = []
    for sa, sb in zip(frames_after(a, a_commands), frames_after(b, b_commands)):
        if len(sa) == 0 or len(sb) == 0:
            raise ValueError("a command has no recorded frames after it on one of the arms")
        n = max(len(sa), len(sb))
        out.append(held(sa, n) - held(sb, n))
    return np.vstack(out)
