"""The main job: the full loop, end to end, on the simulated arm (or the real one).

``python -m arpa demo`` builds the twin with its rendered camera (a typical webcam's lens distortion,
``TWIN_WEBCAM``, and sensor noise, ``SENSOR_NOISE``), calibrates the camera by the student's procedures (the
intrinsics from ChArUco board views, then the table; the twin moves the board and the marker itself), then
runs one touch cycle per marker placement and writes: a JSON record per cycle, an HTML page replaying the run
in meshcat, and a PNG of the camera view with the detection drawn, into ``out_dir`` (default: ``demo/`` in the
user data folder, ``arpa.paths``). With ``--port`` and ``--camera`` the same loop drives the real arm and
webcam.

The twin runs a servo unit (``arpa.servo_model``; ``servo_errors``: the seed ``DEFAULT_UNIT`` unless told
otherwise, None for the exact twin): the controller sees what the firmware believes, the records say where
the modelled shafts were at the touch (``q_touch``, rad) and how far the modelled tip was from the marker's
true centre (``error_mm``). Mirroring a real arm (``port``) the twin is exact: the real servos err there.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arpa.bounds import CAMERA_INDEX, COUNT, SEED, check_range, check_targets
from arpa.c_output import redirect_c_output
from arpa.controller import Controller, ControllerConfig, CycleResult
from arpa.interrupts import as_interrupted
from arpa.kinematics import tip_position
from arpa.model import ArmModel, load_arm
from arpa.paths import data_dir
from arpa.record_file import RecordWriter
from arpa.servo_model import DEFAULT_UNIT
from arpa.sim_camera import CameraConfig
from arpa.table import MARKER_RADIUS
from arpa.touch_plan import plan_touch

EXIT_OK, EXIT_ERROR, EXIT_REFUSED = 0, 1, 3  # 2 is argparse's bad usage
# Calibration reference points on the table (m): origin, x-max, y-max, the fourth corner, as in the lesson.
REFERENCE_XY = np.array([[0.06, -0.12], [0.24, -0.12], [0.06, 0.12], [0.24, 0.12]])
VERIFY_XY = (0.15, 0.0)
TWIN_WEBCAM = CameraConfig.webcam()  # the demo's twin sees through a webcam lens (arpa.sim_camera)
SENSOR_NOISE = 2.0  # grey levels (standard deviation): a webcam's sensor noise in a lit room (TwinCamera)
WATCHDOG_S = 1.0  # on the serial path: a host silent this long (it died) leaves the arm holding


@dataclass
class DemoOutputs:
    records: list[dict]
    json_path: Path | None
    html_path: Path | None
    png_path: Path | None
    exit_code: int
    message: str = ""  # after a signal: what happened, where the arm was left


def random_reachable_targets(
    model: ArmModel, n: int, seed: int, config: ControllerConfig | None = None
) -> np.ndarray:
    """n table points (m) that the arm can touch from above, drawn from the band in front of it."""
    config = config or ControllerConfig()
    rng = np.random.default_rng(seed)
    out = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > 1000 * n:
            raise RuntimeError("could not find reachable table points: is the arm model right?")
        r = rng.uniform(0.07, 0.19)
        a = rng.uniform(-math.radians(60), math.radians(60))
        xy = np.array([r * math.cos(a), r * math.sin(a)])
        plan = plan_touch(
            model, xy, model.home, config.touch_height, config.approach_height, config.joint_clearance
        )
        if plan.ok:
            out.append(xy)
    return np.array(out)


def record_of(result: CycleResult, target_xy) -> dict:
    """The JSON record of one cycle (metres, radians, seconds of the arm's clock, millimetres for the
    error: the tip's horizontal distance from target_xy)."""
    error_mm = None
    if result.tip_xyz is not None and target_xy is not None:
        error_mm = float(np.hypot(result.tip_xyz[0] - target_xy[0], result.tip_xyz[1] - target_xy[1]) * 1000)
    return {
        "target_xy": None if target_xy is None else [float(v) for v in target_xy],
        "detected_xy": None if result.detected_xy is None else list(result.detected_xy),
        "q_touch": result.q_touch,
        "correction_steps": result.correction_steps,
        "tip_xyz": None if result.tip_xyz is None else list(result.tip_xyz),
        "error_mm": error_mm,
        "touch_s": result.touch_s,
        "touch_bound_s": result.touch_bound_s,
        "cycle_s": result.cycle_s,
        "cycle_bound_s": result.cycle_bound_s,
        "peak_load": result.peak_load,
        "plan_ms": result.plan_ms,
        "ok": bool(result.ok),
        "reason": result.reason,
        "moved": bool(result.moved),
        "error": bool(result.error),
        "interrupted": result.interrupted,
        "left_at": result.left_at,
    }


def calibrate_in_twin(twin, camera, marker_id: int, frames_per_point: int = 5):
    """The calibration procedures of lesson 06, the twin holding the ChArUco board (when its camera has a
    lens to measure) and placing the marker at each reference point.

    Returns (TableCalibration, CalibrationReport)."""
    from arpa.calibration_procedure import run_calibration, twin_placer
    from arpa.intrinsics_procedure import TwinBoard, run_intrinsics

    intrinsics = None
    if twin.camera.dist is not None:
        board = TwinBoard(twin.camera)
        intrinsics = run_intrinsics(board, board.show, out=None)
    return run_calibration(
        camera,
        REFERENCE_XY,
        place=twin_placer(twin, marker_id),
        frames_per_point=frames_per_point,
        verify_xy=VERIFY_XY,
        out=None,
        intrinsics=intrinsics,
    )


def run_demo(
    targets=None,
    seed: int | None = None,
    n_random: int = 3,
    json_path: str | None = None,
    out_dir: str | Path | None = None,
    arm_name: str | None = None,
    port: str | None = None,
    camera_index: int | None = None,
    config: ControllerConfig | None = None,
    interactive: bool = False,
    log=print,
    servo_errors=DEFAULT_UNIT,
    arm_calibration: bool = True,
) -> DemoOutputs:
    """Run the demo; returns the records and where the outputs went. See the module docstring.

    servo_errors: the twin's servo unit (a seed, or an ``arpa.servo_model.ServoErrors``); None: exact.
    arm_calibration: on the twin, calibrate the arm with the camera before the first cycle (the unit's
    arm file goes to the data folder's arms/).

    Every argument is checked before anything moves, and the records' destination is opened then too.
    SIGINT/SIGTERM (as ``KeyboardInterrupt``) during a cycle: the arm goes home (``arpa.controller``), the
    records so far are kept, and the exit code is 130/143 with ``message`` saying what happened."""
    model = load_arm(arm_name)
    config = (config or ControllerConfig()).check()
    if camera_index is not None:
        check_range(camera_index, "camera_index", CAMERA_INDEX, integer=True)
    if targets is None or len(targets) == 0:
        seed = 0 if seed is None else check_range(seed, "seed", SEED, integer=True)
        n_random = check_range(n_random, "n_random", COUNT, integer=True)
        targets = random_reachable_targets(model, n_random, seed, config)
    targets = [np.array(t) for t in check_targets(targets)]
    out_dir = data_dir() / "demo" if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run = DemoRun(model, targets, RecordWriter(json_path), log)
    try:
        run.start(port, camera_index, config, None if port is not None else servo_errors, arm_calibration)
        run.cycles(interactive)
        run.write_views(out_dir)
    except KeyboardInterrupt as exc:
        run.interrupted(as_interrupted(exc))
    finally:
        run.close()
    for label, path in (
        ("camera view", run.png_path),
        ("meshcat replay", run.html_path),
        ("records", run.writer.path),
    ):
        if path is not None:
            log(f"{label}: {path}")
    return DemoOutputs(
        run.records, run.writer.path, run.html_path, run.png_path, run.exit_code(), run.message
    )


class DemoRun:
    """One run of the demo: the twin (and the serial arm, the webcam), the controller and its records."""

    def __init__(self, model: ArmModel, targets, writer: RecordWriter, log):
        self.model, self.targets, self.writer, self.log = model, targets, writer, log
        self.records: list[dict] = []
        self.closers: list = [writer]
        self.controller: Controller | None = None
        self.twin = self.marker = self.html_path = self.png_path = None
        self.real_camera = False
        self.cycle = -1  # index of the cycle under way
        self.cycle_t0 = 0.0  # the arm's clock at its start
        self.arm_calibration = None  # the fit, when the arm was calibrated with the camera
        self.dwell_s = 0.0
        self.signal = None
        self.message = ""

    def start(
        self, port, camera_index, config: ControllerConfig, servo_errors=None, arm_calibration=True
    ) -> None:
        """Build the twin (with the servo unit), connect the arm (watchdog on) and the camera, calibrate,
        make the controller; on the twin, with arm_calibration, calibrate the arm with the camera first."""
        from arpa.sim import Twin

        with redirect_c_output((1,), to=2):  # pybullet prints on stdout, which --json - keeps for records
            self.twin = Twin(  # realtime: a real arm's clock
                self.model, realtime=port is not None, camera=TWIN_WEBCAM, servo_errors=servo_errors
            )
        self.closers.append(self.twin)
        self.dwell_s = config.dwell_s
        if servo_errors is not None:
            unit = f"unit {servo_errors}" if isinstance(servo_errors, int) else "a given unit"
            self.log(f"the twin's servos: {unit} (--ideal for the exact twin)")
        arm = self.twin
        if port is not None:  # the real (or simulated) firmware, mirrored 1:1 by the twin
            from arpa.hardware import SerialArm
            from arpa.mirror import Mirror

            serial_arm = SerialArm(port, self.model, watchdog=WATCHDOG_S)
            self.closers.append(serial_arm)
            arm = Mirror([serial_arm, self.twin])
        camera, calibration = self._calibrate(camera_index)
        if port is None and not self.real_camera:
            self.twin.add_fiducial()  # the green ball on the pointer: arm calibration, touch correction
            if arm_calibration:
                arm = self._calibrate_arm(camera, calibration, servo_errors)
        self.controller = Controller(arm, camera, calibration, config)

    def _calibrate_arm(self, camera, calibration, servo_errors):
        """Calibrate the arm with the camera and drive the twin through the unit's new arm file from now on
        (``arpa.arm_calibration_file.calibrate_unit``); returns the twin."""
        from arpa.arm_calibration_file import calibrate_unit

        self.log("calibrating the arm: the camera watches the pointer's green ball in 24 poses ...")
        quiet = self.log is not print or os.environ.get("ARPA_RUNNING_AS_TEST")
        unit = f"unit{servo_errors}" if isinstance(servo_errors, int) else "unit"
        fit, path = calibrate_unit(self.twin, camera, calibration, unit, None if quiet else "stdout")
        self.arm_calibration = fit
        self.log(
            f"  arm calibration: {fit.rms_px:.2f} px RMS in {fit.seconds:.1f} s of the arm's clock; {path}"
        )
        return self.twin

    def _calibrate(self, camera_index):
        """The camera (webcam, or the twin's) and its table calibration, checked at a verification point."""
        from arpa.camera import TwinCamera, Webcam

        self.real_camera = camera_index is not None  # a webcam: a person places the marker
        if self.real_camera:
            from arpa.calibration_procedure import run_calibration

            camera = Webcam(camera_index)
            self.closers.append(camera)
            self.log("calibration: place the marker at each reference point when asked")
            calibration, report = run_calibration(camera, REFERENCE_XY, place=None, verify_xy=VERIFY_XY)
        else:
            camera = TwinCamera(self.twin, noise=SENSOR_NOISE)
            marker = self.twin.add_marker(REFERENCE_XY[0])
            self.log("calibrating the camera: the twin holds the ChArUco board, then moves the marker ...")
            calibration, report = calibrate_in_twin(self.twin, camera, marker)
            self.twin.remove_marker(marker)
        self.log(
            f"  calibration: verification point off by {report.verification_error_mm:.2f} mm "
            f"({'passed' if report.passed else 'FAILED'})"
        )
        if not report.passed:
            raise RuntimeError(f"camera calibration failed its verification point:\n{report}")
        return camera, calibration

    def cycles(self, interactive: bool) -> None:
        """One touch cycle per target; each record is written (and flushed) as soon as it is known."""
        for cycle, target in enumerate(self.targets):
            self.cycle = cycle
            if not self.real_camera and not self._place_marker(target):
                continue
            if interactive:
                from arpa.ready import wait_for_key

                if not wait_for_key(self.controller.ready_signal):
                    break
            else:
                self.controller.ready()
            self.cycle_t0 = self.twin.now()
            self._keep(self._at_the_shafts(self.controller.run_cycle(wait_for_ready=True, timeout=600)))

    def _at_the_shafts(self, result: CycleResult) -> CycleResult:
        """The cycle's record with q_touch and tip_xyz where the twin's modelled shafts were at the end of
        the dwell at the marker (the controller records what the firmware believes)."""
        if result.touch_s is None or self.real_camera or self.twin.servo_model is None:
            return result  # the exact twin's shafts are the law
        t_end = self.cycle_t0 + result.touch_s + self.dwell_s
        q = self.twin.shaft_trajectory.at([t_end + 1e-6])[0]
        tip = tip_position(self.model, q)
        return dataclasses.replace(result, q_touch=[float(v) for v in q], tip_xyz=tuple(map(float, tip)))

    def _place_marker(self, target) -> bool:
        """Put the twin's marker at target (m); False (and a refusal record) when that is off the table."""
        if self.marker is not None:
            self.twin.remove_marker(self.marker)
            self.marker = None
        if not self.twin.on_table(target, radius=MARKER_RADIUS):
            self._keep(
                CycleResult(
                    ok=False,
                    reason=f"target ({target[0]:.3f}, {target[1]:.3f}) m is off the "
                    "simulated table: nothing placed, nothing moved",
                )
            )
            return False
        self.marker = self.twin.add_marker(target, radius=MARKER_RADIUS)
        return True

    def _keep(self, result: CycleResult) -> None:
        rec = record_of(result, None if self.real_camera else self.targets[self.cycle])
        self.records.append(rec)
        self.writer.write(rec)
        self.log(_cycle_line(self.cycle, rec))

    def interrupted(self, signal) -> None:
        """A signal: keep the interrupted cycle's record (the controller brought the arm home) and say so."""
        self.signal = signal
        result = None if self.controller is None else self.controller.last_result
        if result is not None and result.interrupted and len(self.records) == self.cycle:
            self._keep(result)
            where = f"during cycle {self.cycle + 1}; the arm was left {result.left_at}"
        else:
            where = "between cycles; the arm was not moving" if self.cycle >= 0 else "before the first cycle"
        self.message = f"stopped by {signal} {where}; {len(self.records)} record(s) kept"

    def write_views(self, out_dir: Path) -> None:
        """The camera image with the detection drawn, and the meshcat replay of the run."""
        self.png_path = _write_camera_png(self.controller, out_dir)
        self.html_path = _write_replay(
            self.model, self.twin, [] if self.real_camera else list(self.targets), out_dir
        )

    def close(self) -> None:
        for c in reversed(self.closers):
            c.close()

    def exit_code(self) -> int:
        """128 + the signal after one; else 1 if a cycle failed, 3 if one was refused, 0 if all touched."""
        if self.signal is not None:
            return self.signal.exit_code
        if any(r["error"] for r in self.records):
            return EXIT_ERROR
        return EXIT_OK if all(r["ok"] for r in self.records) else EXIT_REFUSED


def _cycle_line(i: int, rec: dict) -> str:
    if rec["ok"]:
        return (
            f"cycle {i + 1}: touched ({rec['tip_xyz'][0]:.3f}, {rec['tip_xyz'][1]:.3f}) m, "
            f"{rec['error_mm']:.2f} mm from the marker, "
            f"touch {rec['touch_s']:.2f} s, home {rec['cycle_s']:.2f} s, planning {rec['plan_ms']:.1f} ms"
        )
    return f"cycle {i + 1}: refused{' after moving' if rec['moved'] else ', nothing moved'}: {rec['reason']}"


def _write_camera_png(controller: Controller, out_dir: Path):
    import cv2

    from arpa.vision import draw_markers

    if controller.last_frame is None:
        return None
    path = out_dir / "camera_view.png"
    cv2.imwrite(str(path), draw_markers(controller.last_frame, controller.last_markers))
    return path


def _write_replay(model, twin, marker_xy, out_dir: Path):
    from arpa.viz import replay_html

    traj = twin.shaft_trajectory  # where the arm was (the modelled shafts), not what it was told
    path = out_dir / "replay.html"
    replay_html(model, traj.t, traj.q, markers=marker_xy, path=path, camera=twin.camera)
    return path
