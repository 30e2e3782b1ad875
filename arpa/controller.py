"""The full loop as an explicit state machine: wait for ready -> acquire -> plan -> approach -> touch ->
dwell -> return home -> idle.

Each state does its work and ends with an ``Event``; ``next_state(state, event)`` (the table ``TRANSITIONS``)
says which state comes next. One target per ready signal, and nothing is blind: the marker must be seen in
most frames, alone and steady (``acquisition``); the plan is refused with a reason before anything moves;
every move waits for the arm to report that it has finished (no fixed sleeps); a refusal after the arm has
moved, and an error in any state, stop the arm and bring it home along a checked path, every step of that
return tried even if an earlier one failed. Ctrl-C or SIGTERM (``arpa.interrupts``) during a cycle does the
same, then re-raises; a second one during the return stops the arm where it is. Each transition is logged
with the arm's clock and the wall clock.

``Controller(..., acquisition=f, transition=g)`` runs the loop with other versions of its two decisions (a
lesson plugs in the student's); the defaults are this module's ``acquisition`` and ``next_state``.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from arpa.acquire import acquisition, look, one_marker_centres, refusal, sighting, spread_px
from arpa.arm_interface import ArmInterface
from arpa.cycle import CONFIG_RANGES, ControllerConfig, CycleResult
from arpa.interrupts import as_interrupted
from arpa.kinematics import tip_position
from arpa.path_load import has_stall_torques, load_share
from arpa.ready import ReadySignal
from arpa.sag import compensated, resting_tip
from arpa.states import MAX_TRANSITIONS, TRANSITIONS, Event, State, next_state
from arpa.touch_correction import LOOK_FRAMES, correct, shifted
from arpa.touch_plan import cycle_bound_s, lift_off, plan_touch, return_home_waypoints, touch_bound_s

log = logging.getLogger("arpa.controller")
# The loop's front door: its runner, and (from arpa.acquire and arpa.states) its decisions and state machine.
__all__ = ["Controller", "ControllerConfig", "CycleResult", "Refused", "CONFIG_RANGES", "Event", "State"]
__all__ += ["acquisition", "one_marker_centres", "refusal", "sighting", "spread_px"]
__all__ += ["TRANSITIONS", "MAX_TRANSITIONS", "next_state"]


class Refused(Exception):
    """The cycle cannot go on for a reason the user can fix (no marker, unreachable, ...)."""


class Controller:
    """Runs touch cycles on any ArmInterface, with any camera that has ``read() -> BGR image``."""

    def __init__(
        self,
        arm: ArmInterface,
        camera,
        calibration,
        config: ControllerConfig | None = None,
        detector=None,
        on_transition=None,
        acquisition=acquisition,
        transition=next_state,
    ):
        """on_transition(state) is called on entering each state (a status display, a lesson's what-if);
        acquisition(markers_per_frame, config) and transition(state, event) replace the module's versions."""
        if calibration is None or not callable(getattr(calibration, "to_table", None)):
            raise ValueError(
                "the controller needs a table calibration (arpa.calibration: run the "
                f"calibration procedure, or TableCalibration.load()), got {calibration!r}"
            )
        if detector is None:
            from arpa.vision import detect_markers as detector
        self.arm, self.model, self.camera, self.calibration = arm, arm.model, camera, calibration
        self.config = (config or ControllerConfig()).check().for_arm(arm)  # expect_sag decided
        if self.config.home_rule == "torque" and not has_stall_torques(self.model):
            raise ValueError(
                f"home_rule 'torque' needs the servos' stall torques: arm {self.model.name!r} has no "
                "[servo_datasheet] for every servo model; add them, or use home_rule='direct'"
            )
        self.detect = detector
        self.on_transition = on_transition
        self.acquisition, self.transition = acquisition, transition
        self.ready_signal = ReadySignal()
        self.state = State.IDLE
        self.last_frame, self.last_markers = None, []
        self._t0 = self.arm.now()  # the arm's clock at the start of the cycle
        self._result = CycleResult(ok=False)
        self.last_result = self._result  # the record of the latest cycle, also when a signal ended it

    def ready(self) -> None:
        """Start the next cycle (what the Ready button or a key press does)."""
        self.ready_signal.set()

    # -- one cycle -------------------------------------------------------------------------------
    def run_cycle(self, wait_for_ready: bool = True, timeout: float | None = None) -> CycleResult:
        """Wait for the ready signal (unless told not to), then run the states from idle back to idle, each
        chosen by the transition function from how the one before ended; returns the cycle's record."""
        result = CycleResult(ok=False)
        self._result = self.last_result = result
        if wait_for_ready and not self.ready_signal.wait(timeout):
            result.reason = "no ready signal"
            return result
        self._t0 = self.arm.now()
        self._q_start = self.arm.positions()
        self._acquired_frames = self._look_frames = 0  # camera frames the acquisition and the looks took
        self._centre = self._touch_plan = self._planned_xy = None  # nothing from an earlier cycle is used
        state, event = State.IDLE, Event.READY
        try:
            for _ in range(MAX_TRANSITIONS):
                state = self._next(state, event)
                if state is State.IDLE:
                    break
                self._enter(state)
                event = self._run(state, event)
            else:
                self._abort(RuntimeError(f"the cycle did not end within {MAX_TRANSITIONS} transitions"))
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: the same safe return, then stop the program
            self._interrupted(result, as_interrupted(exc))
            raise
        self._enter(State.IDLE)
        return result

    def _next(self, state: State, event: Event) -> State:
        """The transition function's next state; if it raises or gives no State: home the safe way, idle."""
        try:
            after = self.transition(state, event)
            if not isinstance(after, State):
                raise TypeError(f"the transition function gave {after!r} for ({state}, {event}), not a State")
        except Exception as exc:  # noqa: BLE001 - a broken transition function: still get home
            self._abort(exc)
            return State.IDLE
        return after

    def _run(self, state: State, came_by: Event) -> Event:
        """Do one state's work and say how it ended; refusals and errors go into the cycle's record."""
        work = {
            State.ACQUIRE: self._acquire,
            State.PLAN: self._plan,
            State.APPROACH: self._approach,
            State.TOUCH: self._touch,
            State.DWELL: self._dwell,
        }
        try:
            if state is State.RETURN:
                return self._return(planned=came_by is Event.WAITED)
            return work[state]()
        except Refused as exc:
            self._result.reason = str(exc)
            self._log(f"refused: {exc}")
            return Event.REFUSED
        except Exception as exc:  # noqa: BLE001 - any failure: the transition function decides
            self._fail(exc)
            return Event.FAILED

    # -- states ---------------------------------------------------------------------------------
    def _acquire(self) -> Event:
        """Look at up to config.frames frames (``arpa.acquire.look``): FOUND (the marker's median centre kept
        for the plan) or Refused."""
        cfg, start = self.config, time.perf_counter()
        seen = look(self.camera.read, self.detect, self.acquisition, cfg)
        frames, markers = seen.frames, seen.markers
        self._acquired_frames = len(frames)
        self.last_frame, self.last_markers = frames[-1], markers[-1]
        if seen.verdict != "found":
            raise Refused(refusal(seen.verdict, markers, cfg))
        centres = one_marker_centres(markers, cfg.ambiguity_area_ratio)
        if len(centres) == 0:
            raise ValueError("the acquisition said 'found', but no frame shows exactly one marker")
        self._centre = np.median(centres, axis=0)
        self._plan_clock = start + seen.capture_s  # planning time counts detection and IK, not the frames
        u, v = self._centre
        self._log(f"marker at pixel ({u:.1f}, {v:.1f}) in {len(centres)} of {len(frames)} frames")
        return Event.FOUND

    def _plan(self) -> Event:
        """The marker's table point and a checked plan to touch it: PLANNED, or Refused with the reason."""
        cfg, result = self.config, self._result
        xy = self._to_table(self._centre)
        result.detected_px = (float(self._centre[0]), float(self._centre[1]))
        result.detected_xy, q_now = (float(xy[0]), float(xy[1])), self.arm.positions()
        plan = plan_touch(
            self.model,
            xy,
            q_now,
            touch_height=cfg.touch_height,
            approach_height=cfg.approach_height,
            joint_clearance=cfg.joint_clearance,
        )
        result.plan_ms = (time.perf_counter() - self._plan_clock) * 1000
        if not plan.ok:
            raise Refused(plan.reason)
        if cfg.expect_sag and has_stall_torques(self.model):
            plan = compensated(self.model, plan, q_now)  # the servos come to rest on its poses
        self._touch_plan, self._planned_xy = plan, xy
        self._log(f"target {plan.target_xyz.round(4).tolist()} m, pitch {np.degrees(plan.pitch):.0f} deg")
        return Event.PLANNED

    def _approach(self) -> Event:
        """Move above the marker, then look again: ARRIVED, or Refused if the marker was moved meanwhile."""
        self._result.moved = True
        planned_s = self.arm.move_to(self._touch_plan.q_approach)
        # The look's frame is exposed during the last camera frame period of the move, not after it.
        self.arm.sleep(max(0.0, planned_s - float(getattr(self.camera, "frame_period_s", 0.0))))
        frame = self.camera.read()
        self.arm.wait_until_still(self.config.move_timeout_s)
        self._check_marker_still_there(self._planned_xy, frame)
        return Event.ARRIVED

    def _touch(self) -> Event:
        """Correct the residual above the marker, descend onto it, correct again at the touch (``_correct``,
        where config.correction_at says), and record where the tip is (base frame, metres)."""
        planned, where = self._touch_plan, self.config.correction_at
        if where != "touch":
            self._correct(planned, planned.q_approach, planned.q_approach, 0)
        for q in self._touch_plan.descent:
            self._move(q)
        if where != "above":
            self._correct(planned, planned.q_touch, self._touch_plan.q_touch, -1)
        result, q_touch = self._result, self.arm.positions()
        result.touch_s = self.arm.now() - self._t0
        result.touch_bound_s = touch_bound_s(self.model, self._q_start, self._touch_plan, self._frames_s())
        result.q_touch = [float(v) for v in q_touch]
        result.tip_xyz = tuple(float(v) for v in resting_tip(self.model, self._touch_plan, q_touch))
        return Event.ARRIVED

    def _correct(self, planned, q_goal, q_start, pose: int) -> None:
        """Visual servoing on the pointer's fiducial from q_start toward its place at q_goal (rad), pose
        `pose` of [approach, *descent] (``arpa.touch_correction``); the plan's poses shifted by it when safe,
        the last step taken by the next move. Nothing without a camera matrix (heights) or with
        config.correction_steps = 0; a fiducial not seen leaves the plan as it was."""
        cfg = self.config
        if cfg.correction_steps == 0 or getattr(self.calibration, "K", None) is None:
            return
        came = planned.came[pose] if planned.came else 0.0
        settings = (cfg.correction_steps, cfg.correction_tolerance, cfg.expect_sag, came)
        fix = correct(self.arm, self.camera, self.calibration, q_goal, q_start, *settings)
        self._result.correction_steps = (self._result.correction_steps or 0) + fix.steps
        self._look_frames += LOOK_FRAMES * fix.looks
        plan = shifted(self.model, planned, fix.dq, cfg.joint_clearance)
        if plan is None:
            self._log(f"correction of {np.degrees(fix.dq).round(2).tolist()} deg is unsafe: not applied")
            return
        self._touch_plan = plan
        self._log(f"corrected in {fix.steps} step(s), fiducial {fix.error_mm:.2f} mm from its place")
        if pose == -1 and fix.steps:  # at the touch there is no next move: take the last step now
            self._move(plan.q_touch)

    def _dwell(self) -> Event:
        """Stay at the marker for config.dwell_s seconds of the arm's clock."""
        self.arm.sleep(self.config.dwell_s)
        return Event.WAITED

    def _return(self, planned: bool) -> Event:
        """Home. After the dwell the planned way (up to the approach pose, then the torque-aware way home);
        after a refusal or a failure, or when the planned way fails, the safe way (``_safe_home``)."""
        if planned:
            try:
                for q in self._touch_plan.lift:  # straight up to the approach pose
                    self._move(q)
                self._fold()
                self._move(self.model.home)
                self._result.cycle_s = self.arm.now() - self._t0
                self._result.cycle_bound_s = self._cycle_bound()
                self._result.peak_load = self._peak_load()
                self._result.ok = self._result.tip_xyz is not None  # touched, and home
                self._result.left_at = "home"
                return Event.ARRIVED
            except Exception as exc:  # noqa: BLE001 - recorded, then the safe way
                self._fail(exc)
        self._safe_home(self._result)
        return Event.ARRIVED if self._result.left_at == "home" else Event.FAILED

    def _frames_s(self) -> float:
        """Time (s) of the camera frames taken so far this cycle that the arm waited for: the acquisition's
        and the correction's looks (the look at the end of the approach is taken during the move)."""
        frame_s = float(getattr(self.camera, "frame_period_s", 0.0))
        return (self._acquired_frames + self._look_frames) * frame_s

    def _cycle_bound(self) -> float:
        """The cycle's time at the limits (s, ``cycle_bound_s``): moves, dwell and camera frames."""
        return cycle_bound_s(
            self.model, self._q_start, self._touch_plan, self.config.dwell_s + self._frames_s()
        )

    def _peak_load(self) -> list[float] | None:
        """Each servo's largest gravity load share of stall torque at the poses the arm reported this
        cycle; None when the arm file gives no servo datasheets."""
        if not has_stall_torques(self.model):
            return None
        traj = self.arm.trajectory
        q = traj.q[traj.t >= self._t0]
        return [float(v) for v in load_share(self.model, q).max(axis=0)]

    def _check_marker_still_there(self, planned_xy, frame) -> None:
        """The look at the end of the approach: abort if the marker is seen far from where we planned (it
        was moved)."""
        markers = self.detect(frame)
        if not markers:
            self._log("marker hidden by the arm at the approach pose: going on with the plan")
            return
        moved = float(np.linalg.norm(self._to_table(markers[0].center) - planned_xy))
        if moved > self.config.marker_moved_tolerance:
            raise Refused(
                f"the marker moved {moved * 1000:.0f} mm during the move: going home, press ready again"
            )

    def _fold(self) -> None:
        """The torque-aware waypoints before home (none when the arm does not lean far)."""
        for q in return_home_waypoints(self.model, self.arm.positions(), self.config.home_rule)[:-1]:
            self._move(q)

    def _lift(self) -> None:
        """Straight up by the approach height if the tip is nearer the table than that."""
        for q in lift_off(self.model, self.arm.positions(), self.config.approach_height):
            self._move(q)

    def _safe_home(self, result: CycleResult) -> None:
        """After a failure: hold, lift straight up if near the table, fold, home. Each step is tried even if
        an earlier one failed (each failure is logged); result.left_at says where the arm was left."""
        steps = (
            ("stop", self.arm.stop),
            ("lift", self._lift),
            ("fold", self._fold),
            ("home", lambda: self._move(self.model.home)),
        )
        self._enter(State.RETURN)
        for name, step in steps:
            try:
                step()
            except Exception as exc:
                log.exception("safe return: %s failed", name)
                self._log(f"safe return: {name} failed: {type(exc).__name__}: {exc}")
        result.left_at = self._where()
        self._log(f"arm left {result.left_at}")

    def _interrupted(self, result: CycleResult, signal: KeyboardInterrupt) -> None:
        """A signal mid-cycle: the safe return if the arm moved; a second signal then stops it where it is."""
        result.interrupted = str(signal)
        result.reason = f"interrupted by {signal} in state {self.state.value}"
        self._log(result.reason)
        if not result.moved:
            result.left_at = "where it was (nothing moved)"
            return
        try:
            self._safe_home(result)
        except KeyboardInterrupt as again:
            self._log(f"{as_interrupted(again)} again during the return: stopping where the arm is")
            try:
                self.arm.stop()
            finally:
                result.left_at = f"stopped where it is by a second signal, {self._where()}"

    def _where(self) -> str:
        """Where the arm is: "home", or the tip's position (mm, base frame) it holds."""
        try:
            q = self.arm.positions()
        except Exception as exc:
            return f"unknown (the arm did not report its position: {type(exc).__name__})"
        if np.allclose(q, self.model.home, atol=1e-3):
            return "home"
        x, y, z = tip_position(self.model, q) * 1000
        return f"holding with the tip at ({x:.0f}, {y:.0f}, {z:.0f}) mm"

    # -- helpers --------------------------------------------------------------------------------
    def _to_table(self, pixel) -> np.ndarray:
        """A marker centre (u, v) pixels -> table point (x, y) metres, base frame."""
        return np.asarray(self.calibration.to_table(np.array([pixel], dtype=float))[0], dtype=float)

    def _abort(self, exc: Exception) -> None:
        """The state machine itself broke (a bad transition function): record it, home the safe way."""
        self._fail(exc)
        self._safe_home(self._result)

    def _fail(self, exc: Exception) -> None:
        """Record an error of the current state in the cycle's record (after any earlier reason); log it."""
        result, what = self._result, f"error in state {self.state.value}: {type(exc).__name__}: {exc}"
        result.error, result.ok = True, False
        result.reason = f"{result.reason}; then {what}" if result.reason else what
        log.error("cycle failed", exc_info=exc)
        self._log(what)

    def _move(self, q) -> None:
        self.arm.move_to(q)
        self.arm.wait_until_still(self.config.move_timeout_s)

    def _enter(self, state: State) -> None:
        self.state = state
        self._log(f"-> {state.value}")
        if self.on_transition is not None:
            self.on_transition(state)

    def _log(self, message: str) -> None:
        t_arm = self.arm.now() - self._t0
        self._result.events.append((self.state.value, round(t_arm, 4), time.time(), message))
        log.info("[%7.3f s] %-8s %s", t_arm, self.state.value, message)
