"""A hobby servo as it really moves: where the shaft of each joint is, given the pulses it is sent.

Per unit (``ServoErrors``, drawn from a seed within ``SPREADS`` or given): a centre offset o (rad), a scale
error s, a deadband w (us) and a gear backlash b (rad). Per servo model (the arm file's datasheets,
``arpa.servo_datasheet.ServoSpec``): stall torque tau_s (N m), no-load speed omega_0 (rad/s) and the
proportional band B (rad). Each 20 ms frame runs ``SUBSTEPS`` steps of dt:

- setpoint   r = (1 + s) q_p + o, q_p the angle the pulse means nominally (``Servo.to_rad``);
- deadband   e = r - x less w/2 (in rad) towards zero; no drive inside it;
- drive      u = clip(e / B, -1, 1), the motor's duty (full torque at the band's edge);
- speed      dx/dt = omega_0 (u - tau / tau_s) on the torque-speed line, tau the static load torque
             on the joint (``arpa.statics.gravity_torques`` at the shaft); |tau| >= tau_s stalls it
             (dx/dt = 0: the shaft stops where it is);
- backlash   the output shaft y stays put until the servo x is b/2 past it: y in [x - b/2, x + b/2].

So inside the band the servo is a first-order lag of time constant B / omega_0, beyond it a slew at
omega_0 (1 - tau / tau_s) that drops with the load, and at rest it sags by tau / k, k = tau_s / B.
Angles in radians in the model's joint order, torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arpa.arm_interface import pulses_to_angles
from arpa.model import ArmModel
from arpa.motion import FRAME_S
from arpa.servo_datasheet import ServoSpec
from arpa.statics import gravity_forces, gravity_torques

SUBSTEPS = 20  # 1 ms Euler steps per frame: the fastest lag (6 ms) within 1.5 % of a step of the exact one
DEFAULT_UNIT = 4  # the demo's and the loop lessons' unit: a typical one (median touch error of units 0..39)
SPREADS = {  # unit-to-unit spreads, drawn uniformly: (lowest, highest)
    "offset_deg": (-10.0, 10.0),  # spline mounting and pot tolerance: 5-10 deg is typical
    "scale": (-0.04, 0.04),  # us per degree a few per cent off
    "deadband_us": (2.0, 6.0),
    "backlash_deg": (0.5, 1.5),
}
ERROR_BOUNDS = {  # what an explicit ServoErrors may hold, per field: (lowest, highest)
    "offset_rad": (-0.5, 0.5),
    "scale": (-0.5, 0.5),
    "deadband_us": (0.0, 50.0),
    "backlash_rad": (0.0, 0.2),
}


@dataclass(frozen=True)
class ServoErrors:
    """One set of servos: per joint (n,) centre offset (rad), scale error (fraction), deadband (us),
    backlash (rad)."""

    offset_rad: np.ndarray
    scale: np.ndarray
    deadband_us: np.ndarray
    backlash_rad: np.ndarray

    @classmethod
    def draw(cls, seed: int, n: int = 5) -> ServoErrors:
        """A unit drawn from ``SPREADS`` with a seeded generator: the same seed, the same unit."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"a servo unit's seed is a whole number >= 0, got {seed!r}")
        rng = np.random.default_rng([int(seed), 15])
        draw = {k: rng.uniform(lo, hi, n) for k, (lo, hi) in SPREADS.items()}
        return cls(
            np.radians(draw["offset_deg"]),
            draw["scale"],
            draw["deadband_us"],
            np.radians(draw["backlash_deg"]),
        )

    @classmethod
    def none(cls, n: int = 5) -> ServoErrors:
        """A perfect unit: the servos still lag, sag and stall, but are centred, scaled and tight."""
        return cls(*(np.zeros(n) for _ in range(4)))

    def checked(self, n: int) -> ServoErrors:
        """Self as float arrays of shape (n,), or ValueError naming the field that is wrong."""
        fields = {}
        for name, (lo, hi) in ERROR_BOUNDS.items():
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any((v < lo) | (v > hi)):
                raise ValueError(f"ServoErrors.{name} must be {n} finite numbers in {lo}..{hi}, got {v}")
            fields[name] = v
        return ServoErrors(**fields)


def unit_errors(servo_errors, n: int) -> ServoErrors:
    """A seed (int) or a ServoErrors as checked ServoErrors for n joints."""
    if isinstance(servo_errors, ServoErrors):
        return servo_errors.checked(n)
    return ServoErrors.draw(servo_errors, n)


def servo_specs(arm: ArmModel) -> list[ServoSpec]:
    """The datasheet of each joint's servo model, or ValueError naming the joints that have none."""
    missing = [
        f"{name} ({s.model or 'no model'})"
        for name, s in zip(arm.joint_names, arm.servos)
        if s.model not in arm.servo_datasheets
    ]
    if missing:
        raise ValueError(
            f'arm {arm.name!r} has no [servo_datasheet."<model>"] for: {", ".join(missing)}; add one per '
            "servo model (see arpa/arms/arpa2018.toml): without them the servos' loads are unknown and the "
            "twin can only be exact (servo_errors=None)"
        )
    return [arm.servo_datasheets[s.model] for s in arm.servos]


class ServoModel:
    """The shafts of one arm's servos, advanced one 20 ms frame at a time by the pulses (us) sent in it."""

    def __init__(self, arm: ArmModel, errors: ServoErrors):
        self.arm, self.errors = arm, errors.checked(arm.n_joints)
        specs = servo_specs(arm)
        self.stall = np.array([s.stall_torque_nm for s in specs])
        self.speed = np.array([s.no_load_speed_rad_s for s in specs])
        self.band = np.array([s.band_rad for s in specs])
        us_per_rad = np.array([s.us_per_rad for s in arm.servos])
        self.deadband_rad = self.errors.deadband_us / us_per_rad * (1 + self.errors.scale)
        self._forces = gravity_forces(arm)
        self.servo = self.shaft = np.array(arm.home, dtype=float)  # x and the output shaft y

    def setpoint(self, pulses) -> np.ndarray:
        """The angle (n,) rad this unit turns to for the pulses (n,) us: r = (1 + s) q_p + o."""
        q_p = pulses_to_angles(self.arm, pulses)
        return (1 + self.errors.scale) * q_p + self.errors.offset_rad

    def load(self) -> np.ndarray:
        """The static load torque (n,) N m on each servo where the output shafts are."""
        return gravity_torques(self.arm, self.shaft, self._forces)

    def velocity(self, r, tau) -> np.ndarray:
        """dx/dt (n,) rad/s towards the setpoint r under the load tau: the deadband, the drive's duty,
        the torque-speed line, and zero for a stalled servo."""
        e = r - self.servo
        e = np.sign(e) * np.maximum(np.abs(e) - self.deadband_rad / 2, 0.0)
        u = np.clip(e / self.band, -1.0, 1.0)
        v = self.speed * (u - tau / self.stall)
        return np.where(np.abs(tau) >= self.stall, 0.0, v)

    def frame(self, pulses) -> np.ndarray:
        """Run one 20 ms frame of the pulses (n,) us; returns the output shafts' angles (n,) rad."""
        r, tau, dt = self.setpoint(pulses), self.load(), FRAME_S / SUBSTEPS
        for _ in range(SUBSTEPS):
            self.servo = self.servo + self.velocity(r, tau) * dt
            self.shaft = np.clip(
                self.shaft,
                self.servo - self.errors.backlash_rad / 2,
                self.servo + self.errors.backlash_rad / 2,
            )
        return self.shaft.copy()

    def reset(self, pulses) -> np.ndarray:
        """Put the shafts at rest at the pulses' setpoint, sagged under their load (no motion, no time):
        x = r - sign(tau) w / 2 - tau / k (where not stalled), y = x. Returns y (n,) rad."""
        r = self.setpoint(pulses)
        self.servo = self.shaft = r
        for _ in range(3):  # the load depends on where the shaft sags to: a few fixed-point steps
            tau = self.load()
            sag = np.sign(tau) * self.deadband_rad / 2 + tau * self.band / self.stall
            self.servo = self.shaft = np.where(np.abs(tau) >= self.stall, r, r - sag)
        return self.shaft.copy()

    def describe(self) -> str:
        """The unit's errors per joint, one line each (degrees, us)."""
        e = self.errors
        return "\n".join(
            f"{name}: centre {math.degrees(o):+.2f} deg, scale {s * 100:+.2f} %, deadband {w:.1f} us, "
            f"backlash {math.degrees(b):.2f} deg"
            for name, o, s, w, b in zip(
                self.arm.joint_names, e.offset_rad, e.scale, e.deadband_us, e.backlash_rad
            )
        )
