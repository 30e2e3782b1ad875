"""The pinhole camera model shared by the twin's camera and the calibration: K, a look-at pose, projection.

Camera frame: OpenCV's (x right, y down, z forward, metres). Pixels: (u, v) = (column, row), the centre of
the top-left pixel is (0, 0).
"""

from __future__ import annotations

import numpy as np


def camera_matrix(width: int, height: int, hfov_deg: float = 60.0) -> np.ndarray:
    """A pinhole K for an undistorted image with the given horizontal field of view, principal point centred.

    A first guess for a webcam (most have 55..70 deg); measure it with cv2.calibrateCamera for better.
    """
    if width <= 0 or height <= 0 or not 1.0 <= hfov_deg <= 170.0:
        raise ValueError(f"need width, height > 0 and 1 <= hfov_deg <= 170 (horizontal, degrees), got "
                         f"{width}, {height}, {hfov_deg}")
    f = 0.5 * width / np.tan(np.radians(hfov_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def look_at_pose(target, distance: float, tilt_deg: float, yaw_deg: float = 0.0) -> np.ndarray:
    """T_table_camera (4x4) of a camera ``distance`` m from ``target`` (x, y, z), tilted ``tilt_deg`` from
    straight down, its image x axis turned ``yaw_deg`` from the table x axis. OpenCV camera axes."""
    tilt, yaw = np.radians(tilt_deg), np.radians(yaw_deg)
    # Straight down: camera x = table x, camera y = -table y, camera z = -table z; then yaw about the
    # table z axis and tilt about the camera's x axis (the camera moves towards -y and looks at the target).
    down = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    c, s = np.cos(tilt), np.sin(tilt)
    Rx = np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])
    R = Rz @ down @ Rx
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(target, float) - distance * R[:, 2]
    return T


def project(K, T_frame_camera, points_xyz) -> np.ndarray:
    """Pixels (N, 2) [u, v] of points (N, 3) metres given in the frame the camera pose is given in.

    No lens distortion; NaN for points behind the camera.
    """
    p = np.atleast_2d(np.asarray(points_xyz, dtype=float))
    if p.shape[-1] != 3:
        raise ValueError(f"points must have shape (N, 3) in metres, got {p.shape}")
    T = np.linalg.inv(T_frame_camera)
    c = p.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (c @ np.asarray(K, dtype=float).T)[:, :2] / c[:, 2:3]
    uv[c[:, 2] <= 0] = np.nan
    return uv
