"""The digital twin: the arm's URDF in pybullet, on a table, with red marker discs and a webcam.

``Twin`` is an ``ArmInterface``: commands are checked with ``command_pulses`` and run through the same
motion law as the firmware (``arpa.motion.ServoStepper``, integer microseconds, one frame every 20 ms);
each frame the joints are set to the angles those pulses mean (``pulses_to_angles``).

With ``servo_errors`` (a seed, or an ``arpa.servo_model.ServoErrors``) each joint's shaft is where a real
hobby servo would put it (``arpa.servo_model.ServoModel``: centre and scale errors, deadband, backlash, lag
slowing with load, sag, stall): ``pulses``, ``positions()`` and ``trajectory`` stay the motion law (what the
firmware believes), while the joints in pybullet (``joint_angles()``, ``tip_position()``, the camera's view
and ``shaft_trajectory``) are the modelled shafts. ``servo_errors=None`` (the default) is the exact twin.

Joints are driven kinematically by default (``drive="kinematic"``: ``resetJointState`` every frame): the twin
is the motion law frame by frame, its tip the model's FK. ``drive="position"`` runs pybullet's position
controller against gravity (4 ms steps, 1 N m servos) and lags the law by up to a frame (``tests/test_sim.py``
measures it). Collisions are not simulated.

Simulated time (``now()``) advances only with ``sleep()`` / ``wait_until_still()``, as fast as the computer
goes; with ``realtime=True`` it follows the wall clock instead. The trajectory holds one sample per frame.
Base frame = pybullet world frame (metres).
"""

from __future__ import annotations

import math
import time

import numpy as np

from arpa.arm_interface import ArmInterface, check_seconds, command_pulses, pulses_to_angles
from arpa.c_output import redirect_c_output
from arpa.fiducial import FiducialBall
from arpa.model import ArmModel, load_arm
from arpa.motion import FRAME_MS, ServoStepper, Trajectory
from arpa.motion_limits import accel_limits_us_s2, speed_limits_us_s
from arpa.servo_model import ServoModel, unit_errors
from arpa.sim_camera import CameraConfig, Light, SimCamera
from arpa.table import (
    DISC_THICKNESS,
    MARKER_RADIUS,
    MARKER_RED,
    TABLE_CENTER,
    TABLE_RGB,
    TABLE_SIZE,
    TABLE_THICKNESS,
    on_table,
    table_extent,
)
from arpa.urdf import SERVO_TORQUE_NM, urdf_file

with redirect_c_output((1, 2)):
    import pybullet as p
    from pybullet_utils.bullet_client import BulletClient

__all__ = ["Twin", "CameraConfig", "Light", "SimCamera"]

PHYSICS_STEP_S = 0.004


class Twin(ArmInterface):
    """The simulated arm. Angles in radians (model joint order), positions in metres, base frame."""

    def __init__(
        self,
        arm: ArmModel | str | None = None,
        table_z: float = 0.0,
        camera: CameraConfig | None = None,
        gui: bool = False,
        realtime: bool = False,
        drive: str = "kinematic",
        table_size=TABLE_SIZE,
        table_center=TABLE_CENTER,
        servo_errors=None,
    ):
        self._model = arm if isinstance(arm, ArmModel) else load_arm(arm)
        if drive not in ("kinematic", "position"):
            raise ValueError(f"drive must be 'kinematic' or 'position', got {drive!r}")
        if servo_errors is not None and drive != "kinematic":
            raise ValueError(
                "the servo model drives the joints itself: use drive='kinematic' with servo_errors"
            )
        errors = None if servo_errors is None else unit_errors(servo_errors, self.model.n_joints)
        self.servo_model = None if errors is None else ServoModel(self.model, errors)
        self.drive, self.realtime, self.table_z = drive, bool(realtime), float(table_z)
        self.table_size = (float(table_size[0]), float(table_size[1]))
        self.table_center = (float(table_center[0]), float(table_center[1]))
        with redirect_c_output():
            self._client = BulletClient(connection_mode=p.GUI if gui else p.DIRECT)
        c = self._client
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(PHYSICS_STEP_S)
        urdf = str(urdf_file(self.model))
        self.robot = c.loadURDF(urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE)
        self._joints = list(range(self.model.n_joints))
        for j in self._joints:  # no default velocity motors fighting the kinematic drive
            c.setJointMotorControl2(self.robot, j, p.VELOCITY_CONTROL, force=0)
        centre = (*self.table_center, self.table_z - TABLE_THICKNESS / 2)
        self._table = self._box(centre, (*self.table_size, TABLE_THICKNESS), TABLE_RGB)
        self._markers: dict[int, tuple[float, float]] = {}
        self._fiducial: FiducialBall | None = None
        self.camera = SimCamera(c, camera)
        home_us = command_pulses(self.model, self.model.home)
        self._stepper = ServoStepper(home_us, speed_limits_us_s(self.model), accel_limits_us_s2(self.model))
        self._t_ms = 0
        self._command_ms: int | None = None  # simulated ms at which the last move_to took effect
        self._wall0 = time.monotonic()
        self._trajectory = Trajectory(self.model.n_joints)
        self._shaft_trajectory = Trajectory(self.model.n_joints)
        self._apply(home_us, reset=True)
        self._record()

    # --- ArmInterface -------------------------------------------------------------------------------
    def move_to(self, q, duration: float | None = None) -> float:
        duration_ms = 0 if duration is None else int(round(check_seconds(duration) * 1000))
        pulses = command_pulses(self.model, q)  # raises before anything moves
        self._catch_up()
        self._command_ms = self._t_ms
        return self._stepper.move(pulses, duration_ms) / 1000.0

    def positions(self) -> np.ndarray:
        self._catch_up()
        return self._q.copy()

    def is_moving(self) -> bool:
        self._catch_up()
        return self._stepper.moving

    def wait_until_still(self, timeout: float = 10.0) -> None:
        """Advance simulated time frame by frame until the move ends (TimeoutError after timeout s of it)."""
        self._catch_up()
        end_ms = self._t_ms + int(round(timeout * 1000))
        while self._stepper.moving:
            next_frame = self._next_frame_ms()
            if next_frame > end_ms:
                raise TimeoutError(f"the twin was still moving after {timeout} s of simulated time")
            if self.realtime:
                time.sleep(max(0.0, self._wall0 + next_frame / 1000 - time.monotonic()))
                self._catch_up()
            else:
                self._advance_to(next_frame)

    def sleep(self, seconds: float) -> None:
        """Advance simulated time by `seconds` (running every 20 ms servo frame in between); a realtime
        twin waits that long on the wall clock."""
        seconds = check_seconds(seconds, "seconds")
        if self.realtime:
            time.sleep(seconds)
            self._catch_up()
        else:
            self._advance_to(self._t_ms + int(round(seconds * 1000)))

    @property
    def trajectory(self) -> Trajectory:
        """One sample per 20 ms servo frame (and one per ``reset``), t in simulated seconds."""
        return self._trajectory

    @property
    def shaft_trajectory(self) -> Trajectory:
        """The joints' shafts (rad), sampled with ``trajectory``: the modelled servos (the law if exact)."""
        return self._shaft_trajectory

    @property
    def last_command_time(self) -> float | None:
        """Simulated time (s) at which the last move_to took effect; None before the first."""
        return None if self._command_ms is None else self._command_ms / 1000.0

    def now(self) -> float:
        self._catch_up()
        return self._t_ms / 1000.0

    def stop(self) -> None:
        self._catch_up()
        self._stepper.stop()

    def close(self) -> None:
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    # --- twin extras -------------------------------------------------------------------------------
    @property
    def model(self) -> ArmModel:
        """The arm file the twin is driven through. Another one (a unit's) brings its pulses and its speed and
        acceleration limits from then on, as ``SerialArm`` configures the firmware from its file."""
        return self._model

    @model.setter
    def model(self, model: ArmModel) -> None:
        self._model = model
        self._stepper.set_limits(speed_limits_us_s(model), accel_limits_us_s2(model))

    @property
    def client(self) -> BulletClient:
        """The pybullet client (for students who want to poke at the simulation)."""
        if self._client is None:
            raise RuntimeError("this twin is closed")
        return self._client

    @property
    def pulses(self) -> np.ndarray:
        """The pulse widths (us) the simulated servos get in the current frame."""
        return self._stepper.current.copy()

    def reset(self, q) -> None:
        """Teleport the joints to q (checked like a command) with no motion: for set-ups, not control."""
        pulses = command_pulses(self.model, q)
        self._stepper = ServoStepper(pulses, self._stepper.speed, self._stepper.accel)
        self._apply(pulses, reset=True)
        self._record()

    def joint_angles(self) -> np.ndarray:
        """The simulated joints' angles (n,) radians as pybullet has them: the modelled shafts with servo
        errors, else = positions() when kinematic."""
        return np.array([s[0] for s in self.client.getJointStates(self.robot, self._joints)])

    def link_frames(self) -> np.ndarray:
        """(n + 1, 4, 4) base-frame poses of link1..link<n> and the tip from pybullet (pybullet link indices
        0..n; compare kinematics.joint_frames)."""
        links = list(range(self.model.n_joints + 1))
        out = np.zeros((len(links), 4, 4))
        states = self.client.getLinkStates(self.robot, links, computeForwardKinematics=True)
        for i, state in enumerate(states):
            out[i, :3, :3] = np.reshape(self.client.getMatrixFromQuaternion(state[5]), (3, 3))
            out[i, :3, 3] = state[4]
            out[i, 3, 3] = 1.0
        return out

    def tip_position(self) -> np.ndarray:
        """The pointer tip (3,) metres in the base frame, from pybullet's link state."""
        tip_link = self.model.n_joints  # links 0..n-1 are link1..link<n>, then the tip
        state = self.client.getLinkState(self.robot, tip_link, computeForwardKinematics=True)
        return np.array(state[4])

    # --- markers ------------------------------------------------------------------------------------
    def add_marker(self, xy, radius: float = MARKER_RADIUS, rgb=MARKER_RED) -> int:
        """Put a flat red disc (visual only, no collision) on the table top at xy (m); returns its id."""
        return self.add_disc(xy, radius, rgb)

    def add_disc(self, xy, radius: float, rgb) -> int:
        """A flat disc of any colour (rgb 0..1) on the table, e.g. an orange distractor; returns its id."""
        xy = self._check_on_table(xy, radius)
        if len(rgb) != 3 or not all(0.0 <= float(v) <= 1.0 for v in rgb):
            raise ValueError(f"rgb must be three numbers in 0..1, got {rgb!r}")
        c = self.client
        shape = c.createVisualShape(
            p.GEOM_CYLINDER,
            radius=radius,
            length=DISC_THICKNESS,
            rgbaColor=[*map(float, rgb), 1.0],
            specularColor=[0, 0, 0],
        )
        body = c.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, basePosition=self._disc_position(xy))
        self._markers[body] = (xy, float(radius))
        return body

    def move_marker(self, marker_id: int, xy) -> None:
        """Move a marker or disc to xy (m) on the table."""
        _, radius = self._marker(marker_id)
        xy = self._check_on_table(xy, radius)
        self.client.resetBasePositionAndOrientation(marker_id, self._disc_position(xy), [0, 0, 0, 1])
        self._markers[marker_id] = (xy, radius)

    def remove_marker(self, marker_id: int) -> None:
        self._marker(marker_id)
        self.client.removeBody(marker_id)
        del self._markers[marker_id]

    def marker_position(self, marker_id: int) -> np.ndarray:
        """Centre of a marker's top face (3,) metres in the base frame."""
        xy, _ = self._marker(marker_id)
        return np.array([xy[0], xy[1], self.table_z + DISC_THICKNESS])

    @property
    def markers(self) -> dict[int, tuple[float, float]]:
        """{id: (x, y)} of every marker and disc on the table."""
        return {k: v[0] for k, v in self._markers.items()}

    def on_table(self, xy, radius: float = 0.0) -> bool:
        """True if a disc of `radius` centred at xy (m) lies wholly on this twin's table top."""
        return on_table(xy, radius, self.table_size, self.table_center)

    def add_fiducial(self, offset=None, radius: float | None = None, rgb=None) -> FiducialBall:
        """Fix a ball (visual only) to the pointer, by default ``arpa.fiducial``'s green ball on a stalk
        (offset (3,) m in the tool frame, radius m, rgb 0..1). It follows the simulated pointer every frame:
        the camera sees where the arm is, not where it was told to go."""
        if self._fiducial is not None:
            raise RuntimeError("this twin has a fiducial already")
        self._fiducial = FiducialBall(self.client, self.robot, self.model.n_joints, offset, radius, rgb)
        return self._fiducial

    def fiducial_position(self) -> np.ndarray:
        """The fiducial's centre (3,) metres in the base frame, from pybullet's pointer link."""
        if self._fiducial is None:
            raise RuntimeError("this twin has no fiducial: call add_fiducial() first")
        return self._fiducial.position()

    # --- internals ----------------------------------------------------------------------------------
    def _box(self, center, size, rgb) -> int:
        c = self.client
        half = [s / 2 for s in size]
        vis = c.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[*rgb, 1.0], specularColor=[0, 0, 0]
        )
        col = c.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        return c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis, basePosition=center
        )

    def _check_on_table(self, xy, radius):
        try:
            x, y = (float(v) for v in xy)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"xy must be two numbers (metres, base frame), got {xy!r}") from exc
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"xy must be finite, got {xy!r}")
        if not (math.isfinite(radius) and 0 < radius < 0.1):
            raise ValueError(f"radius must be between 0 and 0.1 m, got {radius!r}")
        if not self.on_table((x, y), radius):
            raise ValueError(
                f"a disc of radius {radius * 1000:.1f} mm at ({x:.3f}, {y:.3f}) m is off the table "
                f"({table_extent(self.table_size, self.table_center)}); nothing placed"
            )
        return (x, y)

    def _disc_position(self, xy):
        return [xy[0], xy[1], self.table_z + DISC_THICKNESS / 2]

    def _marker(self, marker_id):
        if marker_id not in self._markers:
            raise KeyError(f"no marker with id {marker_id}; markers: {sorted(self._markers)}")
        return self._markers[marker_id]

    def _next_frame_ms(self) -> int:
        return (self._t_ms // FRAME_MS + 1) * FRAME_MS

    def _catch_up(self) -> None:
        if self.realtime:
            self._advance_to(int((time.monotonic() - self._wall0) * 1000))

    def _advance_to(self, t_ms: int) -> None:
        while self._next_frame_ms() <= t_ms:
            self._t_ms = self._next_frame_ms()
            self._apply(self._stepper.frame())
            self._record()
        self._t_ms = max(self._t_ms, t_ms)

    def _record(self) -> None:
        self._trajectory.append(self._t_ms / 1000.0, self._q)
        self._shaft_trajectory.append(self._t_ms / 1000.0, self._shaft)

    def _apply(self, pulses, reset: bool = False) -> None:
        """Drive the joints for one 20 ms frame: to the angles the pulses mean, or to where the servo model
        puts the shafts."""
        self._q = pulses_to_angles(self.model, pulses)
        if self.servo_model is None:
            self._shaft = self._q
        else:
            self._shaft = self.servo_model.reset(pulses) if reset else self.servo_model.frame(pulses)
        c = self.client
        if self.drive == "kinematic" or reset:
            for j, qj in zip(self._joints, self._shaft):
                c.resetJointState(self.robot, j, float(qj), 0.0)
        if self.drive == "position":
            n = len(self._joints)
            c.setJointMotorControlArray(
                self.robot,
                self._joints,
                p.POSITION_CONTROL,
                targetPositions=self._q.tolist(),
                forces=[SERVO_TORQUE_NM] * n,
                positionGains=[0.5] * n,
                velocityGains=[1.0] * n,
            )
            if not reset:
                for _ in range(round(FRAME_MS / 1000 / PHYSICS_STEP_S)):
                    c.stepSimulation()
        if self._fiducial is not None:
            self._fiducial.place()


def main():
    """Move the twin, print its tip against the model's FK, and save a camera frame."""
    import cv2

    from arpa.kinematics import tip_position

    with Twin() as twin:
        marker = twin.add_marker((0.15, -0.05))
        q = np.radians([-20, 30, 40, 30, 20])
        planned = twin.move_to(q)
        twin.wait_until_still()
        print(f"planned {planned:.3f} s, took {twin.now():.3f} s simulated")
        print("twin tip", twin.tip_position(), "FK tip", tip_position(twin.model, twin.positions()))
        print("marker at pixel", twin.camera.project(twin.marker_position(marker))[0])
        cv2.imwrite("twin_camera.png", twin.camera.render())
        print("wrote twin_camera.png")


if __name__ == "__main__":
    main()
