"""The twin harness of lesson 08's checks: scenes on the twin's table, and cycles of the real controller
with the student's function plugged into its ``acquisition=`` or ``transition=`` seam.

The scenes run in the checks' own twin of the course's arm, built once per kernel (well under a second); a
cycle takes a few tenths of a second. Marker places are metres in the base frame, pixels (u, v) the camera's.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import logging
import math
from dataclasses import dataclass

import numpy as np

from arpa.controller import Controller, ControllerConfig, State
from arpa.exercises.core import NotYet, StudentError, Wrong, call
from arpa.table import DISC_THICKNESS
from arpa.vision import Marker


def recording(student, calls: list):
    """The student's function as a seam of the controller that appends (*arguments, answer) to calls."""

    def plugged(*args):
        calls.append((*args, call(student, *args)))
        return calls[-1][-1]

    return plugged


@dataclass(frozen=True)
class Outcome:
    """What a cycle did, as seen from outside: the states it went through and where the arm ended."""

    states: tuple[str, ...]
    ok: bool
    moved: bool
    at_home: bool
    endless: bool


@dataclass
class Rig:
    """The checks' own twin (``arpa.sim.Twin``), its ``TwinCamera`` and their ``TableCalibration``."""

    twin: object
    camera: object
    calibration: object


@functools.cache
def twin_rig() -> Rig:
    """The checks' own twin of the course's arm. Its camera is the lesson's with the middle quarter of the
    image (320 x 240 pixels, the same focal length: a frame renders four times faster), calibrated exactly:
    the homography through the pinhole projections of the reference points (lesson 06 measures the same)."""
    from arpa.calibration import fit_homography
    from arpa.camera import TwinCamera
    from arpa.demo import REFERENCE_XY
    from arpa.sim import CameraConfig, Twin

    fov_deg = 2 * math.degrees(math.atan(math.tan(math.radians(CameraConfig.fov_deg / 2)) / 2))
    twin = Twin("arpa2018", camera=CameraConfig(width=320, height=240, fov_deg=fov_deg))
    atexit.register(twin.close)
    tops = np.c_[REFERENCE_XY, np.full(len(REFERENCE_XY), DISC_THICKNESS)]  # the marker's top face
    return Rig(twin, TwinCamera(twin), fit_homography(twin.camera.project(tops), REFERENCE_XY))


class FailingCamera:
    """A camera that raises after n frames, like a webcam unplugged during the cycle."""

    def __init__(self, camera, n: int):
        self.camera, self.n = camera, n

    def read(self):
        self.n -= 1
        if self.n < 0:
            raise OSError("camera unplugged")
        return self.camera.read()


class WobblingCamera:
    """A camera whose every frame finds the marker 4 mm to one side or the other (a hand still on it)."""

    def __init__(self, camera, twin, marker: int, xy):
        self.camera, self.twin, self.marker, self.xy, self.k = camera, twin, marker, xy, 0

    def read(self):
        self.k += 1
        self.twin.move_marker(self.marker, (self.xy[0], self.xy[1] + 0.004 * (-1) ** self.k))
        return self.camera.read()


SCENE_MARKERS = {
    "one marker": [(0.14, 0.06)],
    "two markers": [(0.12, 0.05), (0.15, -0.06)],
    "a marker out of reach": [(0.26, 0.07)],
    "a marker moved": [(0.12, -0.05)],
    "an unsteady marker": [(0.13, 0.04)],
    "a camera that fails above the marker": [(0.12, 0.04)],
    "a speck beside the marker": [(0.13, 0.03)],
}  # where the markers lie (m, base frame)


def set_scene(rig: Rig, scene: str):
    """Empty the twin's table, put the arm home, lay out `scene`: (camera, on_transition) for its cycle."""
    twin, camera, places = rig.twin, rig.camera, SCENE_MARKERS.get(scene, [])
    for marker in list(twin.markers):
        twin.remove_marker(marker)
    twin.reset(twin.model.home)
    twin.trajectory.clear()
    markers = [twin.add_marker(xy) for xy in places]
    if scene == "a speck beside the marker":
        twin.add_marker((0.17, -0.04), radius=0.0035)
    if scene == "an unsteady marker":
        camera = WobblingCamera(camera, twin, markers[0], places[0])
    if scene == "a camera that fails above the marker":
        camera = FailingCamera(camera, ControllerConfig().early_frames)  # the clean acquisition's frames
    if scene != "a marker moved":
        return camera, None

    def someone_moves_it(state):
        if state is State.APPROACH:
            twin.move_marker(markers[0], (0.16, 0.02))

    return camera, someone_moves_it


def guarded(fn, errors: list):
    """fn as a seam of the controller: the checker's own exceptions (a stub, the student's error, a wrong
    answer) are kept in errors, to be raised once the cycle is over, before the controller handles them."""

    def plugged(*args):
        try:
            return fn(*args)
        except (NotYet, StudentError, Wrong) as exc:
            errors.append(exc)
            raise

    return plugged


@contextlib.contextmanager
def controller_log_off():
    """Keep the controller's log (and the tracebacks of the failures a scene provokes) out of the lesson."""
    logger = logging.getLogger("arpa.controller")
    logger.disabled = True
    try:
        yield
    finally:
        logger.disabled = False


def run_cycle_in(scene: str, **seams) -> Outcome:
    """One cycle of the real controller in `scene`, with the given seams (none: the tested package's). An
    error of the student's function inside it is raised here, once the arm is home again."""
    rig, errors = twin_rig(), []
    camera, on_transition = set_scene(rig, scene)
    controller = Controller(
        rig.twin,
        camera,
        rig.calibration,
        on_transition=on_transition,
        **{name: guarded(fn, errors) for name, fn in seams.items()},
    )
    controller.ready()
    with controller_log_off():
        result = controller.run_cycle(timeout=1)
    if errors:
        raise errors[0]
    states = tuple(message[3:] for _, _, _, message in result.events if message.startswith("-> "))
    at_home = bool(np.allclose(rig.twin.positions(), rig.twin.model.home, atol=1e-3))
    endless = "did not end within" in result.reason
    return Outcome(states, bool(result.ok), bool(result.moved), at_home, endless)


@functools.cache
def twin_frames() -> tuple[tuple[str, tuple[Marker, ...]], ...]:
    """The blobs the detector finds in the twin camera's frame of four scenes (rendered once per kernel)."""
    from arpa.vision import detect_markers

    rig, out = twin_rig(), []
    for scene in ("no marker", "one marker", "a speck beside the marker", "two markers"):
        camera, _ = set_scene(rig, scene)
        out.append((scene, tuple(detect_markers(camera.read()))))
    return tuple(out)
