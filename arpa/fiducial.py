"""The pointer's fiducial: a green ball on a short stalk fixed to the pointer, and finding it in an image.

The ball's centre sits at ``FIDUCIAL_OFFSET`` in the tool frame (x along the pointer, z the last pitch axis,
metres): 5 mm back from the tip and 60 mm along the pitch axes, i.e. beside the arm's vertical plane. There a
camera above the table sees it wherever the arm reaches (on a stalk in the arm's plane, +-y, the arm hides it
over a quarter of the table), and the tip-to-ball vector lies along the pitch axes, so the pitch joints do
not turn it: the ball is off by what the tip is off, plus 60 mm times the base's angle error.
On a real arm: a 12 mm green bead on a stiff wire glued to the pointer, its offset measured with a ruler.

``detect_fiducial(image, expected_radius_px)`` thresholds the ball's hue (OpenCV HSV) and returns the
largest green blob's centroid (pixels, OpenCV (u, v)), or None when the ball is not seen whole (a ball
partly hidden by the arm has its centroid off by pixels, so it is not used).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from arpa.camera import check_image
from arpa.kinematics import forward
from arpa.model import ArmModel

FIDUCIAL_OFFSET = (-0.005, 0.0, 0.06)  # metres, tool frame
FIDUCIAL_RADIUS = 0.006  # metres
FIDUCIAL_RGB = (0.1, 0.8, 0.2)  # green: neither the red marker, the grey table nor the dark servos
FIDUCIAL_HSV = ((45, 120, 80), (75, 255, 255))  # OpenCV HSV bounds of the ball's colour


@dataclass(frozen=True)
class FiducialSighting:
    """Where the ball was seen: centroid (u, v) pixels, blob area and the area expected (pixels)."""

    center: tuple[float, float]
    area: float
    expected_area: float


class FiducialBall:
    """The ball in a pybullet scene (the twin's): a visual-only sphere kept on a link of `robot`."""

    def __init__(self, client, robot: int, link: int, offset=None, radius=None, rgb=None):
        """client: a BulletClient; link: the pybullet link index of the tool frame; offset (3,) m in it."""
        self.client, self.robot, self.link = client, robot, link
        self.offset = np.asarray(FIDUCIAL_OFFSET if offset is None else offset, dtype=float)
        shape = client.createVisualShape(
            client.GEOM_SPHERE,
            radius=FIDUCIAL_RADIUS if radius is None else float(radius),
            rgbaColor=[*map(float, FIDUCIAL_RGB if rgb is None else rgb), 1.0],
            specularColor=[0, 0, 0],
        )
        self.body = client.createMultiBody(baseMass=0, baseVisualShapeIndex=shape)
        self.place()

    def position(self) -> np.ndarray:
        """The ball's centre (3,) metres in the base frame, from the link's pose in pybullet."""
        state = self.client.getLinkState(self.robot, self.link, computeForwardKinematics=True)
        R = np.reshape(self.client.getMatrixFromQuaternion(state[5]), (3, 3))
        return R @ self.offset + np.array(state[4])

    def place(self) -> None:
        """Move the ball to where its link is now."""
        self.client.resetBasePositionAndOrientation(self.body, self.position().tolist(), [0, 0, 0, 1])


def fiducial_position(model: ArmModel, q, offset=FIDUCIAL_OFFSET) -> np.ndarray:
    """Base-frame position(s) (..., 3) metres of the fiducial's centre at joint angles q (..., n) radians."""
    T = forward(model, q)
    return T[..., :3, :3] @ np.asarray(offset, dtype=float) + T[..., :3, 3]


def expected_radius_px(calibration, position) -> float:
    """Apparent radius (pixels) of the ball at base-frame `position` (3,) m, from the table calibration."""
    xy, z = np.asarray(position[:2], float), float(position[2])
    ends = calibration.to_pixels(np.array([xy, xy + [FIDUCIAL_RADIUS, 0.0]]), height=z)
    return float(np.linalg.norm(ends[1] - ends[0]))


def detect_fiducial(image_bgr, expected_radius: float, min_fill: float = 0.7) -> FiducialSighting | None:
    """The fiducial's centroid in a BGR image, or None when it is not seen whole.

    The largest green blob counts when it fills ``min_fill`` of its smallest enclosing circle (a ball
    partly hidden by the arm is cut off by a straight edge and fills less, and its centroid would be off)
    and its area is between 0.5 and 2 times the disc of ``expected_radius`` pixels (not a speck, not a
    green object on the table)."""
    if not (math.isfinite(expected_radius) and expected_radius > 0):
        raise ValueError(f"expected_radius must be a positive number of pixels, got {expected_radius!r}")
    hsv = cv2.cvtColor(check_image(image_bgr), cv2.COLOR_BGR2HSV)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(cv2.inRange(hsv, *FIDUCIAL_HSV))
    if count < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area, expected = float(stats[best, cv2.CC_STAT_AREA]), math.pi * expected_radius**2
    points = np.argwhere(labels == best)[:, ::-1].astype(np.float32)
    _, enclosing = cv2.minEnclosingCircle(points)
    fill = area / (math.pi * (enclosing + 0.5) ** 2)
    if fill < min_fill or not 0.5 * expected <= area <= 2.0 * expected:
        return None
    return FiducialSighting((float(centroids[best][0]), float(centroids[best][1])), area, expected)
