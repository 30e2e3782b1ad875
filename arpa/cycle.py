"""What one touch cycle is: its settings (``ControllerConfig``, checked against ``CONFIG_RANGES``) and its
record (``CycleResult``). Lengths in metres, times in seconds of the arm's clock."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from arpa.bounds import DWELL_S, check_range
from arpa.touch_plan import HOME_RULES


@dataclass
class ControllerConfig:
    """Settings of one cycle. Lengths in metres, times in seconds of the arm's clock."""

    frames: int = 5  # frames looked at to acquire the marker, at the most
    early_frames: int = 3  # enough when each shows the marker alone, steady (arpa.acquire.look); < frames
    min_found_fraction: float = 0.8  # the marker must be in at least this share of them
    max_spread_px: float = 2.0  # and move no more than this (standard deviation of its centre, px)
    ambiguity_area_ratio: float = 0.5  # a second blob this large (relative) makes the frame ambiguous
    touch_height: float = 0.002  # tip height above the table at touch (the marker's top)
    approach_height: float = 0.02  # the approach pose is this far above the touch point: a straight descent
    joint_clearance: float = 0.02  # joints stay this far above the table while travelling
    dwell_s: float = 0.5  # time at the marker
    move_timeout_s: float = 15.0
    marker_moved_tolerance: float = 0.01  # abort if the marker is seen this far from the plan
    correction_steps: int = 1  # visual-servoing looks and steps (arpa.touch_correction; 0: no correction)
    correction_tolerance: float = 0.0005  # they stop when the fiducial is seen this near its place (m)
    correction_at: str = "above"  # where: "above" the marker, at the "touch", or "both" (CORRECTION_AT)
    expect_sag: bool | None = None  # servos that sag and have play (arpa.sag); None: the arm's (for_arm)
    home_rule: str = "torque"  # the way home (arpa.touch_plan.HOME_RULES): "torque", "2018" or "direct"

    def check(self) -> ControllerConfig:
        """Raise ValueError naming the first setting not finite or outside CONFIG_RANGES; else self."""
        for name, (bounds, integer) in CONFIG_RANGES.items():
            check_range(getattr(self, name), f"ControllerConfig.{name}", bounds, integer)
        if self.expect_sag is not None and not isinstance(self.expect_sag, bool):
            raise ValueError(
                f"ControllerConfig.expect_sag must be True, False or None, got {self.expect_sag!r}"
            )
        if self.correction_at not in CORRECTION_AT:
            raise ValueError(
                f"ControllerConfig.correction_at must be one of {CORRECTION_AT}, got {self.correction_at!r}"
            )
        if self.home_rule not in HOME_RULES:
            raise ValueError(
                f"ControllerConfig.home_rule must be one of {HOME_RULES}, got {self.home_rule!r}"
            )
        return self

    def for_arm(self, arm) -> ControllerConfig:
        """Self with expect_sag decided by the arm when it is None: False for an exact twin (a ``Twin``
        without a servo model) or a ``Mirror`` of exact twins only, True for any other arm (a real one)."""
        if self.expect_sag is not None:
            return self
        parts = getattr(arm, "arms", [arm])  # a Mirror's arms
        return replace(self, expect_sag=any(getattr(a, "servo_model", True) is not None for a in parts))


CORRECTION_AT = ("above", "touch", "both")
CONFIG_RANGES = {  # setting: ((lowest, highest), whole number?) in the units of ControllerConfig
    "frames": ((1, 100), True),
    "early_frames": ((1, 100), True),
    "min_found_fraction": ((0.0, 1.0), False),
    "max_spread_px": ((0.0, 100.0), False),
    "ambiguity_area_ratio": ((0.0, 1.0), False),
    "touch_height": ((0.0, 0.05), False),
    "approach_height": ((0.0, 0.15), False),
    "joint_clearance": ((0.0, 0.1), False),
    "dwell_s": (DWELL_S, False),
    "move_timeout_s": ((0.1, 600.0), False),
    "marker_moved_tolerance": ((0.0, 0.1), False),
    "correction_steps": ((0, 20), True),
    "correction_tolerance": ((0.0, 0.01), False),
}


@dataclass
class CycleResult:
    """What one cycle did. Times: the arm's clock (simulated s for the twin) from the ready signal."""

    ok: bool
    reason: str = ""
    moved: bool = False
    error: bool = False  # True when something failed (not a refusal the student can fix)
    detected_px: tuple[float, float] | None = None
    detected_xy: tuple[float, float] | None = None
    q_touch: list[float] | None = None  # the command at the touch (rad; the demo's records: the shafts)
    correction_steps: int | None = None  # steps the camera's correction took (None: not tried)
    tip_xyz: tuple[float, float, float] | None = None  # where the model puts the tip then (m, arpa.sag)
    touch_s: float | None = None
    touch_bound_s: float | None = None  # ready -> touch at the limits + the camera frames before the touch
    cycle_s: float | None = None
    cycle_bound_s: float | None = None  # the cycle's moves at the limits + dwell + camera frames (touch_plan)
    peak_load: list[float] | None = None  # each servo's largest gravity load / stall torque during the cycle
    plan_ms: float | None = None
    events: list[tuple[str, float, float, str]] = field(default_factory=list)
    interrupted: str | None = None  # the signal's name (SIGINT, SIGTERM) when one stopped the cycle
    left_at: str = ""  # where the arm was left after a failure or a signal ("home", "holding at ...")
