"""Full-loop timings on the twin against the servo limits: cycle time over its lower bound, touch time, touch
error and the peak servo load, for each return-home rule, and for the default rule without the correction.

The loop is ``make demo``'s: servo unit 4, calibrated with the camera first (``run_demo``).

Placements: a polar grid over the whole reachable table (every point the planner accepts from home, radius
and bearing in even steps), at least 50. Per rule it prints the median and worst ``cycle_s / cycle_bound_s``
(``cycle_bound_s``: the cycle's moves at the speed and acceleration limits + dwell + camera frames), the
median and 95th percentile touch time (ready -> touch) and cycle time (simulated s), planning time (wall
ms), the touch error (modelled tip to the marker's true centre, median / p95 / max mm), and each servo's
largest gravity load as a share of its stall torque over all cycles. ``touch/bound`` is the median of
``touch_s / touch_bound_s`` (ready -> touch over its moves at the limits and its camera frames). The last
rows are the default loop without the look above the marker, and with the acquisition reading all 5 frames
every time (no early decision on 3 clean ones).
Run: .venv/bin/python benchmarks/bench_loop.py [N]
"""

import datetime
import math
import os
import platform
import sys

import numpy as np

from arpa.controller import ControllerConfig
from arpa.demo import run_demo
from arpa.model import load_arm
from arpa.path_load import LOAD_SHARE
from arpa.table import MARKER_RADIUS, on_table
from arpa.touch_plan import plan_touch


def placements(arm, n: int) -> np.ndarray:
    """At least n table points (m) the planner accepts from home, spread in radius and bearing."""
    config = ControllerConfig()
    for steps in range(4, 40):
        grid = [
            (r * math.cos(a), r * math.sin(a))
            for r in np.linspace(0.04, 0.30, steps)
            for a in np.radians(np.linspace(-90, 90, steps))
        ]
        ok = [
            xy
            for xy in grid
            if on_table(xy, MARKER_RADIUS)
            and plan_touch(arm, xy, arm.home, config.touch_height, config.approach_height).ok
        ]
        if len(ok) >= n:
            return np.array(ok)
    raise RuntimeError("too few reachable placements")


def main(n: int = 50):
    arm = load_arm()
    targets = placements(arm, n)
    radius, speeds = np.hypot(*targets.T), sorted({s.speed_deg_s for s in arm.servos})
    print(
        f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M UTC}, {platform.machine()}, {os.cpu_count()} "
        f"cores, load {os.getloadavg()[0]:.1f}; arm {arm.name}, speeds {speeds}"
        f" deg/s, accelerations {list(arm.accel_deg_s2)} deg/s^2; {len(targets)} placements, radius "
        f"{radius.min() * 100:.0f}..{radius.max() * 100:.0f} cm; load share limit {LOAD_SHARE:.0%}"
    )
    print(
        f"{'rule':8s} {'ok':>6s} {'ratio med/max':>14s} {'touch_s med/p95':>16s} {'cycle_s med/p95':>16s} "
        f"{'bound_s med':>11s} {'touch/bound':>11s} {'plan_ms med':>11s} {'error_mm med/p95/max':>20s}  "
        "peak load / stall per joint (base first)"
    )
    rows = [(r, ControllerConfig(home_rule=r)) for r in ("torque", "2018", "direct")]
    options = [  # the default loop without the look, and with all 5 acquisition frames always read
        ("no look", ControllerConfig(correction_steps=0)),
        ("5 frames", ControllerConfig(early_frames=5)),
    ]
    for rule, config in [*rows, *options]:
        out = run_demo(targets=targets, config=config, out_dir="out/bench_loop", log=lambda *a: None)
        rec = [r for r in out.records if r["ok"]]
        keys = ("touch_s", "touch_bound_s", "cycle_s", "cycle_bound_s", "plan_ms", "error_mm")
        pick = {k: np.array([r[k] for r in rec]) for k in keys}
        errors = pick["error_mm"]
        ratio = pick["cycle_s"] / pick["cycle_bound_s"]
        touch_ratio = pick["touch_s"] / pick["touch_bound_s"]
        peak = np.max([r["peak_load"] for r in rec], axis=0)

        def fmt(k, digits, pick=pick):
            return f"{np.median(pick[k]):.{digits}f} / {np.percentile(pick[k], 95):.{digits}f}"

        print(
            f"{rule:8s} {len(rec):>3d}/{len(out.records):<2d} {np.median(ratio):>7.2f} / {ratio.max():4.2f} "
            f"{fmt('touch_s', 2):>16s} {fmt('cycle_s', 2):>16s} {np.median(pick['cycle_bound_s']):>11.2f} "
            f"{np.median(touch_ratio):>11.2f} {np.median(pick['plan_ms']):>11.1f} {np.median(errors):6.2f} / "
            f"{np.percentile(errors, 95):4.2f} / {errors.max():4.2f}  {' '.join(f'{v:.0%}' for v in peak)}"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 50)
