"""Touch error on seeded servo units: before arm calibration, after it, and with the correction at the touch.

For each unit (``Twin(servo_errors=seed)``): the lesson-06 table calibration, the green fiducial on the
pointer, then one cycle of the full loop (``arpa.controller``, one frame to acquire) per seeded placement with
(a) the nominal arm file and no correction, (b) the unit's arm file fitted by ``calibrate_arm`` and no
correction, (c) that file and the controller's default correction (``ControllerConfig``: one look above the
marker). Every case plans with the modelled sag (and, calibrated, the fitted play: ``arpa.sag``). The touch
error is the modelled tip's horizontal distance from the marker's true centre at the dwell. Also: the
calibration's time on the arm's clock, the fitted centre offsets against the unit's truth, and each servo's
peak holding torque along every cycle as a share of its stall torque (``arpa.statics``, the arm file's
datasheets).

Run: .venv/bin/python benchmarks/bench_touch.py [UNITS] [PLACEMENTS] [WORKERS]
"""

import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from arpa.arm_calibration import calibrate_arm, calibrated_model
from arpa.camera import TwinCamera
from arpa.controller import Controller, ControllerConfig, State
from arpa.demo import REFERENCE_XY, calibrate_in_twin, random_reachable_targets
from arpa.model import load_arm
from arpa.path_load import stall_torques
from arpa.sim import Twin
from arpa.statics import gravity_torques

CASES = ("before calibration", "after calibration", "with correction")


def touch_errors(twin, camera, table, model, targets, correct: bool):
    """Touch errors (mm) of one cycle per target, the host using `model`; and the peak load per joint."""
    twin.model = model
    tips = []
    config = ControllerConfig(frames=1) if correct else ControllerConfig(frames=1, correction_steps=0)
    at_dwell = lambda state: state is State.DWELL and tips.append(twin.tip_position())  # noqa: E731
    controller = Controller(twin, camera, table, config, on_transition=at_dwell)
    errors, start = [], len(twin.shaft_trajectory.t)
    for xy in targets:
        marker = twin.add_marker(xy)
        controller.ready()
        ok = controller.run_cycle().ok
        errors.append(1000 * np.hypot(*(tips[-1][:2] - xy)) if ok else np.nan)
        twin.remove_marker(marker)
    shafts = np.asarray(twin.shaft_trajectory.q[start:])
    stall = stall_torques(model)
    return errors, np.abs(gravity_torques(model, shafts)).max(axis=0) / stall


def one_unit(seed: int, placements: int):
    """Everything measured on one unit."""
    nominal = load_arm()
    targets = random_reachable_targets(nominal, placements, seed=100 + seed)
    with Twin(nominal, servo_errors=seed) as twin:
        camera = TwinCamera(twin)
        marker = twin.add_marker(REFERENCE_XY[0])
        table, _ = calibrate_in_twin(twin, camera, marker)
        twin.remove_marker(marker)
        twin.add_fiducial()
        before, load_a = touch_errors(twin, camera, table, nominal, targets, False)
        twin.model = nominal
        fit = calibrate_arm(twin, camera, table, out=None)
        model = calibrated_model(nominal, fit)
        after, load_b = touch_errors(twin, camera, table, model, targets, False)
        corrected, load_c = touch_errors(twin, camera, table, model, targets, True)
        offset_error = np.degrees(np.abs(fit.offset - twin.servo_model.errors.offset_rad))
    load = np.max([load_a, load_b, load_c], axis=0)
    return dict(errors=(before, after, corrected), seconds=fit.seconds, offset_error=offset_error, load=load)


def summary(values) -> str:
    v = np.asarray(values, float)
    ok = v[np.isfinite(v)]
    return f"{np.median(ok):7.2f} {np.percentile(ok, 95):7.2f} {ok.max():7.2f}  ({len(v) - len(ok)} refused)"


def main(units: int = 20, placements: int = 10, workers: int = 2):
    t0 = time.time()
    with ProcessPoolExecutor(workers) as pool:
        runs = list(pool.map(one_unit, range(1, units + 1), [placements] * units))
    print(
        f"{time.strftime('%Y-%m-%d')}, {platform.machine()}, {os.cpu_count()} cores; {units} servo units "
        f"(seeds 1..{units}) x {placements} placements; {time.time() - t0:.0f} s wall"
    )
    print(f"{'touch error (mm)':24s} {'median':>7s} {'p95':>7s} {'max':>7s}")
    for k, case in enumerate(CASES):
        print(f"{case:24s} {summary(np.concatenate([r['errors'][k] for r in runs]))}")
    seconds = np.array([r["seconds"] for r in runs])
    print(f"arm calibration, arm's clock: median {np.median(seconds):.1f} s, max {seconds.max():.1f} s")
    errors = np.array([r["offset_error"] for r in runs])
    names = load_arm().joint_names
    print(
        "fitted centre offset - truth (deg), per joint max: "
        + ", ".join(f"{n} {e:.2f}" for n, e in zip(names, errors.max(axis=0)))
        + f"; all joints: median {np.median(errors):.2f}, p95 {np.percentile(errors, 95):.2f}"
    )
    load = np.max([r["load"] for r in runs], axis=0)
    print(
        "peak holding torque / stall, every cycle: " + ", ".join(f"{n} {v:.0%}" for n, v in zip(names, load))
    )


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]))
