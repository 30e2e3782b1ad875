"""The intrinsic calibration a student runs: hold the ChArUco board as told, view by view, then fit.

``run_intrinsics(source, show=...)`` goes through ``arpa.intrinsics.SUGGESTED_VIEWS``: ``show(view)`` gets
the board there (with ``show=None`` the student is told where to hold it and presses Enter), one frame is
read and its corners detected; a view with too few corners is reported and left out. Then
``calibrate_intrinsics`` fits K and the distortion, or refuses the set saying which views to add.

``TwinBoard(camera)`` is the twin's stand-in: a frame source that draws the printed board, held as the
current view says, through the twin camera's lens (``SimCamera.render_plane``), with sensor noise.
"""

from __future__ import annotations

import numpy as np

from arpa.camera import FrameSource, SensorNoise
from arpa.intrinsics import (
    SUGGESTED_VIEWS,
    View,
    board_image,
    board_size_m,
    calibrate_intrinsics,
    charuco_board,
    detect_charuco,
    view_pose,
)
from arpa.lens import Intrinsics


class TwinBoard(FrameSource):
    """Frames of the ChArUco board held in front of a twin camera (``arpa.sim_camera.SimCamera``).

    ``show(view)`` moves the board; ``read()`` renders it with Gaussian noise of ``noise`` grey levels.
    """

    def __init__(self, camera, board=None, noise: float = 2.0, seed: int = 0):
        self.camera, self.board, self.noise = camera, board or charuco_board(), SensorNoise(noise, seed)
        self.K = camera.K
        self._texture = board_image(self.board)
        self.show(SUGGESTED_VIEWS[0])

    def show(self, view: View) -> None:
        """Hold the board as ``view`` says."""
        self._pose = view_pose(view, self.K, (self.camera.width, self.camera.height), self.board)

    def read(self) -> np.ndarray:
        return self.noise.add(self.camera.render_plane(self._texture, board_size_m(self.board), self._pose))


def ask_student(view: View) -> None:
    """The default ``show``: tell the student where to hold the board and wait for Enter.

    Raises RuntimeError when nobody can answer (no terminal or notebook input: a test, a pipe).
    """
    try:
        input(f"Hold the board {view.say} ({view.name}); keep it still, press Enter: ")
    except (EOFError, OSError, NotImplementedError) as exc:
        raise RuntimeError(
            f"run_intrinsics asks a person to hold the board (show=None), but no one can answer here "
            f"({type(exc).__name__}: {exc}); pass show=... (e.g. TwinBoard(twin.camera).show)"
        ) from exc


def run_intrinsics(source, show=None, views=SUGGESTED_VIEWS, board=None, out=print, **options) -> Intrinsics:
    """Take one frame per view from ``source`` (``read()``), detect the board, calibrate; returns Intrinsics.

    ``show(view)`` gets the board into place (None: ask the student). ``out(line)`` reports each view (None:
    silent). Extra options go to ``calibrate_intrinsics``; its IntrinsicsError says what to add.
    """
    board = board or charuco_board()
    show = show or ask_student
    taken, size = [], None
    for k, view in enumerate(views):
        show(view)
        frame = source.read()
        size = (frame.shape[1], frame.shape[0])
        pixels, points = detect_charuco(frame, board)
        taken.append((pixels, points))
        if out is not None:
            out(f"view {k + 1:2d}/{len(views)} {view.name:>12}: {len(pixels):3d} corners")
    intrinsics = calibrate_intrinsics(taken, size, **options)
    if out is not None:
        out(f"intrinsics from {intrinsics.views} views: RMS {intrinsics.rms_px:.3f} px")
    return intrinsics
