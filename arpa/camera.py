"""Frame sources with one interface: ``read() -> BGR uint8 (H, W, 3)`` and ``close()``.

- ``Webcam(source)``: a USB camera (a device index) or a video stream (a URL, e.g. an MJPEG stream over
  HTTP, or a video file) through ``cv2.VideoCapture``; ``read()`` returns the freshest frame (the driver
  keeps a queue of old frames, often 4, so it drains them first). After warming up it locks exposure and
  white balance where the camera allows it (``lock_settings``) and keeps what it read back in
  ``settings``: automatic exposure and white balance change the colours from frame to frame.
- ``ReplayCamera(paths_or_folder)``: image files in turn (PNG/JPEG), for tests and lessons.
- ``TwinCamera(twin)``: the simulated camera of ``arpa.sim.Twin``.

Each is a context manager (``with Webcam(0) as cam: img = cam.read()``) and has ``K``, the 3x3 camera
matrix in pixels when known (None otherwise). ``check_image`` says what a frame is; ``frame_rate(source)``
times a source. What is in a frame (markers) is ``arpa.vision``'s business.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
# CAP_PROP_AUTO_EXPOSURE's "manual" differs by backend: V4L2 1 (auto: 3), DirectShow and others 0.25 (0.75).
MANUAL_EXPOSURE_VALUES = (1.0, 0.25)


def check_image(image) -> np.ndarray:
    """Return ``image`` if it is a BGR uint8 array of shape (H, W, 3); else raise ValueError or TypeError."""
    if not isinstance(image, np.ndarray):
        raise TypeError(f"expected a numpy image (H, W, 3) uint8 in BGR order, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise TypeError(
            f"expected a uint8 BGR image, got dtype {image.dtype}; convert a float image in 0..1 with "
            "(img * 255).round().astype(np.uint8)"
        )
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(
            f"expected a colour BGR image of shape (H, W, 3), got shape {image.shape}; a grayscale image "
            "has no colour to find red in (convert BGRA with cv2.cvtColor(img, cv2.COLOR_BGRA2BGR))"
        )
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f"the image is empty (shape {image.shape}): did the camera deliver a frame?")
    return image


class CameraError(RuntimeError):
    """A camera could not be opened or delivered no frame."""


@dataclass(frozen=True)
class Setting:
    """A camera property the program asked for and what the backend reads back afterwards."""

    name: str
    asked: float
    read_back: float

    @property
    def honoured(self) -> bool:
        """True if the camera reads back the value asked for (within 1 %)."""
        return math.isclose(self.asked, self.read_back, rel_tol=0.01, abs_tol=1e-6)

    def __str__(self) -> str:
        if self.honoured:
            return f"{self.name}: {self.read_back:g} (locked)"
        return (
            f"{self.name}: asked {self.asked:g}, the camera reads back {self.read_back:g}: the backend "
            "ignores it, so colours may drift with the light (lock it in the camera's own tool if it has one)"
        )


def set_property(cap, name: str, prop: int, values) -> Setting:
    """Set ``prop`` to the first of ``values`` the capture reads back; a Setting of the last try otherwise."""
    for value in values:
        cap.set(prop, float(value))
        setting = Setting(name, float(value), float(cap.get(prop)))
        if setting.honoured:
            break
    return setting


def lock_settings(cap, exposure: float | None = None, white_balance_k: float | None = None) -> list[Setting]:
    """Turn off automatic exposure and white balance on a ``cv2.VideoCapture``-like ``cap``, keeping the
    values the automatics settled on (or ``exposure``, in the backend's units, and ``white_balance_k``,
    kelvin); returns what each property reads back, so a caller can say which were ignored."""
    exposure = cap.get(cv2.CAP_PROP_EXPOSURE) if exposure is None else exposure
    white_balance_k = cap.get(cv2.CAP_PROP_WB_TEMPERATURE) if white_balance_k is None else white_balance_k
    return [
        set_property(cap, "auto exposure (manual mode)", cv2.CAP_PROP_AUTO_EXPOSURE, MANUAL_EXPOSURE_VALUES),
        set_property(cap, "exposure", cv2.CAP_PROP_EXPOSURE, [exposure]),
        set_property(cap, "auto white balance (off)", cv2.CAP_PROP_AUTO_WB, [0.0]),
        set_property(cap, "white balance (K)", cv2.CAP_PROP_WB_TEMPERATURE, [white_balance_k]),
    ]


class FrameSource:
    """Base of all frame sources."""

    K: np.ndarray | None = None
    settings: tuple[Setting, ...] = ()  # camera properties locked, with what the device read back

    def read(self) -> np.ndarray:
        """The next (freshest) frame, BGR uint8 (H, W, 3)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the device or files; reading afterwards raises CameraError."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Webcam(FrameSource):
    """A camera on ``cv2.VideoCapture(source)``: a device index (0 = the first webcam) or a stream's URL
    (``http://host:port/stream.mjpg``) or a video file's path. ``read()`` drains the queue for a fresh frame.

    Draining: ``grab()`` returns at once while old frames are queued and waits for the sensor when the
    queue is empty, so frames are grabbed until one grab takes longer than ``fresh_wait_s`` (or
    ``max_drain`` grabs), and that last frame is decoded. On opening, frames are read and dropped for
    ``warmup_s`` seconds while automatic exposure and focus settle; then, with ``lock=True``, exposure and
    white balance are locked (``lock_settings``: at ``exposure`` and ``white_balance_k`` when given).
    """

    def __init__(
        self,
        source: int | str = 0,
        width: int | None = None,
        height: int | None = None,
        max_drain: int = 8,
        fresh_wait_s: float = 0.005,
        warmup_s: float = 1.0,
        K=None,
        lock: bool = True,
        exposure: float | None = None,
        white_balance_k: float | None = None,
    ):
        if isinstance(source, bool) or not isinstance(source, (int, str)):
            raise TypeError(f"Webcam takes a device index (0, 1, ...) or a stream URL, got {source!r}")
        self.source = source
        self.max_drain = max_drain
        self.fresh_wait_s = fresh_wait_s
        self.K = None if K is None else np.asarray(K, float)
        self._cap = cv2.VideoCapture(source)
        if not self._cap.isOpened():
            self._cap.release()
            self._cap = None
            if isinstance(source, str):
                raise CameraError(f"the video stream or file {source!r} could not be opened: is it running?")
            raise CameraError(
                f"no camera could be opened at index {source}. Is it plugged in and not used by another "
                "program (another notebook, a video call)? Try Webcam(1) for a second camera; on Linux "
                "`ls /dev/video*` lists them. Without a camera, use TwinCamera(twin) or ReplayCamera(folder)."
            )
        self._cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # honoured by some backends only, hence the draining
        if width:
            self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height:
            self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        t_end = time.monotonic() + warmup_s
        while time.monotonic() < t_end:
            self.read()
        if lock:
            self.settings = tuple(lock_settings(self._cap, exposure, white_balance_k))

    def read(self) -> np.ndarray:
        if self._cap is None:
            raise CameraError("this Webcam is closed")
        for _ in range(self.max_drain):
            t0 = time.perf_counter()
            if not self._cap.grab():
                raise CameraError(f"camera {self.source} stopped delivering frames (unplugged?)")
            if time.perf_counter() - t0 > self.fresh_wait_s:
                break  # this grab waited for the sensor: the queue was empty, the frame is new
        ok, frame = self._cap.retrieve()
        if not ok or frame is None:
            raise CameraError(f"camera {self.source} delivered no image")
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        return check_image(frame)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class ReplayCamera(FrameSource):
    """Frames from image files: a folder (sorted by name) or a list of paths. ``loop`` restarts at the end."""

    def __init__(self, paths, loop: bool = False, K=None):
        if isinstance(paths, (str, Path)) and Path(paths).is_dir():
            files = sorted(p for p in Path(paths).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        elif isinstance(paths, (str, Path)):
            files = [Path(paths)]
        else:
            files = [Path(p) for p in paths]
        if not files:
            raise CameraError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {paths}")
        missing = [str(p) for p in files if not p.is_file()]
        if missing:
            raise CameraError(f"image files not found: {missing[:3]}")
        self.paths = files
        self.loop = loop
        self.position = 0  # index of the next file
        self.K = None if K is None else np.asarray(K, float)
        self._closed = False

    def read(self) -> np.ndarray:
        if self._closed:
            raise CameraError("this ReplayCamera is closed")
        if self.position >= len(self.paths):
            if not self.loop:
                raise CameraError(f"end of the {len(self.paths)} replay images (use loop=True to restart)")
            self.position = 0
        path = self.paths[self.position]
        self.position += 1
        frame = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if frame is None:
            raise CameraError(f"{path} is not a readable image")
        return frame

    def close(self) -> None:
        self._closed = True


class SensorNoise:
    """A sensor's Gaussian noise: ``add(frame)`` -> the frame plus noise of standard deviation ``sigma`` grey
    levels (seeded), rounded and clipped to uint8; sigma 0 returns the frame as uint8."""

    def __init__(self, sigma: float, seed: int = 0):
        if not sigma >= 0:
            raise ValueError(f"noise must be >= 0 grey levels, got {sigma}")
        self.sigma, self._rng = float(sigma), np.random.default_rng(seed)

    def add(self, frame) -> np.ndarray:
        if self.sigma == 0:
            return np.asarray(frame).astype(np.uint8)
        noisy = np.asarray(frame, float) + self._rng.normal(0.0, self.sigma, np.shape(frame))
        return np.clip(noisy, 0, 255).round().astype(np.uint8)


class TwinCamera(FrameSource):
    """The simulated camera of a twin (``arpa.sim.Twin``): each ``read()`` renders the current scene.

    ``noise`` adds Gaussian sensor noise (standard deviation in grey levels, seeded) so that averaging
    frames means something. ``frame_period_s`` is the time a real webcam takes per frame (1/30 s at 30 fps):
    each ``read()`` advances the twin's simulated clock by it, so cycle times count the looking as well as
    the moving (a twin on the wall clock, ``realtime=True``, pays the render's own time instead).
    ``close()`` does not close the twin, whose owner closes it.
    """

    def __init__(self, twin, noise: float = 0.0, seed: int = 0, frame_period_s: float = 1 / 30):
        if not (math.isfinite(frame_period_s) and frame_period_s >= 0):
            raise ValueError(f"frame_period_s must be >= 0 seconds, got {frame_period_s}")
        self.twin = twin
        self.noise = SensorNoise(noise, seed)
        self.frame_period_s = float(frame_period_s)
        self._due_s = 0.0  # frame time not yet waited: the twin's clock counts whole ms, 33 or 34 for 1/30 s
        self.K = np.asarray(twin.camera.K, float)
        self._closed = False

    def read(self) -> np.ndarray:
        if self._closed:
            raise CameraError("this TwinCamera is closed")
        if self.frame_period_s > 0 and not self.twin.realtime:
            self._due_s += self.frame_period_s  # waiting for the next frame, as a webcam does
            wait = round(self._due_s, 3)
            self.twin.sleep(wait)
            self._due_s -= wait
        return self.noise.add(check_image(self.twin.camera.render()))

    def close(self) -> None:
        self._closed = True


def frame_rate(source: FrameSource, frames: int = 60) -> tuple[float, tuple[int, ...]]:
    """Read `frames` frames from `source`; returns (frames per second of wall time, last frame's shape)."""
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    t0 = time.perf_counter()
    for _ in range(frames):
        shape = source.read().shape
    return frames / (time.perf_counter() - t0), shape


def main(argv: list[str] | None = None) -> int:
    """``python -m arpa.camera ...``: the same as ``python -m arpa camera ...``."""
    import sys

    from arpa.cli import main as cli_main

    return cli_main(["camera", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
