"""Checked numbers: every numeric option and argument of the demo is finite and within a stated range.

``check_range`` raises ValueError naming the value, its range and what was given; the ranges below are the
ones the command line and ``arpa.demo.run_demo`` state (and check before anything moves).
"""

from __future__ import annotations

import math
import numbers

DWELL_S = (0.0, 60.0)  # seconds at the marker
COUNT = (1, 1000)  # random placements (cycles) in one run
CAMERA_INDEX = (0, 63)  # webcam index (OpenCV's device number)
SEED = (0, 2**32 - 1)  # random placements' seed
TARGET_M = (-1.0, 1.0)  # each coordinate of a marker placement, metres, base frame


def in_range(value, lo: float, hi: float, whole: bool = False) -> bool:
    """True when value is a finite real number (not a bool) in lo..hi, and a whole one (3 or 3.0) if asked:
    the test every number read from a file passes (the arm file's checks raise their own errors)."""
    number = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    return number and lo <= value <= hi and (not whole or value == int(value))


def check_range(value, name: str, bounds: tuple, integer: bool = False):
    """value as an int (integer=True) or a float, if it is a finite number in bounds (inclusive);
    else ValueError saying so."""
    lo, hi = bounds
    kind = numbers.Integral if integer else numbers.Real
    ok = isinstance(value, kind) and not isinstance(value, bool) and math.isfinite(value)
    if not (ok and lo <= value <= hi):
        what = "a whole number" if integer else "a number"
        raise ValueError(f"{name} must be {what} in {lo}..{hi}, got {value!r}")
    return int(value) if integer else float(value)


def check_targets(targets) -> list:
    """Marker placements: a sequence of (x, y) pairs of finite metres within TARGET_M, as float pairs."""
    out = []
    for t in targets:
        if isinstance(t, (str, bytes)) or not hasattr(t, "__len__") or len(t) != 2:
            raise ValueError(f"a target is two numbers (x, y) in metres, got {t!r}")
        out.append(tuple(check_range(v, "a target coordinate (m)", TARGET_M) for v in t))
    return out
