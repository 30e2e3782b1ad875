"""Camera-to-table calibration: pixel (x right, y down) <-> table (x, y) in metres, in the arm's base frame.

Two models of the same map, both held by ``TableCalibration`` as a 3x3 matrix ``H`` (pixel -> table):

- ``fit_homography(pixels, table_xy)``: a plane-to-plane homography from >= 4 points (RANSAC when there
  are more). Exact for a pinhole camera at any tilt and yaw; only lens distortion and points off the
  table plane break it.
- ``arpa.aruco.fit_aruco(image, layout, side_m)``: the same homography from the corners of printed ArUco
  markers in one frame (``arpa.aruco.rig_sheet`` draws a printable A4 page with them).
- ``arpa.three_point.fit_three_point(origin_px, xmax_px, ymax_px)``: the 2018 method. Each table axis
  is a linear function of one image axis (x from the pixel column, y from the pixel row). It is right
  only when the camera looks straight down and the table axes are parallel to the image borders.

Height correction: a point h metres above the table (a marker on the pointer, a thick marker) is seen
along the same camera ray as a table point further out (parallax). With the camera matrix ``K`` the
plane's pose follows from the homography (H ~ K [r1 r2 t]); ``to_table(pixels, height=h)`` then
intersects the pixel's ray with the plane z = h. Table frame: x, y on the table, z up, right-handed.

Lens: with measured intrinsics (``arpa.lens.Intrinsics``, from ``arpa.intrinsics`` and a ChArUco board) every
map first undistorts the detected pixels (``cv2.undistortPoints``: a few points, not the whole frame), so
``H`` maps ideal pinhole pixels and stays exact between the reference points.

``apply_homography(H, points)`` is the map itself (multiply, then divide by the third component);
``TableCalibration.rms_error_mm(pixels, table_xy)`` measures a calibration on points it was not fitted to.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from arpa.calibration_file import VERSION, CalibrationFileError, check_file_dict, checksum, read_file_dict
from arpa.lens import Intrinsics, LensError, check_camera_matrix, distort_pixels, undistort_pixels
from arpa.paths import data_dir, write_atomically

FILE_FORMAT = "arpa-table-calibration"


class CalibrationError(ValueError):
    """Calibration input or result that cannot be used (too few, collinear or non-finite points, ...)."""


def default_calibration_path() -> Path:
    """Where a calibration is saved and loaded by default: the user data folder's calibration/ folder."""
    return data_dir() / "calibration" / "table_calibration.json"


def as_points(name: str, p, min_count: int = 1) -> np.ndarray:
    """Validate an (N, 2) array of finite floats (one point (2,) becomes (1, 2)); raises CalibrationError."""
    try:
        a = np.asarray(p, dtype=float)
    except (TypeError, ValueError) as e:
        raise CalibrationError(f"{name} must be numbers of shape (N, 2): {e}") from None
    if a.ndim == 1 and a.shape == (2,):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 2:
        raise CalibrationError(f"{name} must have shape (N, 2), got {a.shape}")
    if len(a) < min_count:
        raise CalibrationError(
            f"{name}: need at least {min_count} points, got {len(a)} (a homography has 8 unknowns, each "
            "point gives 2 equations)"
        )
    if not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()
        raise CalibrationError(f"{name} contains NaN or infinity at rows {bad} (a marker not found?)")
    return a


def _check_spread(name: str, p: np.ndarray, scale_name: str):
    """Refuse point sets that cannot fix a homography: all on one line, or (for 4) three on one line."""
    span = np.ptp(p, axis=0).max()
    if span <= 0:
        raise CalibrationError(f"{name}: all points are the same")
    q = (p - p.mean(axis=0)) / span
    sv = np.linalg.svd(q, compute_uv=False)
    if sv[1] < 1e-3 * max(sv[0], 1e-300) * np.sqrt(len(p)):
        raise CalibrationError(f"{name}: the points are collinear (on one line); spread them over the table")
    if len(p) == 4:
        for i, j, k in itertools.combinations(range(4), 3):
            a, b, c = q[i], q[j], q[k]
            area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
            if area2 < 1e-3:
                raise CalibrationError(
                    f"{name}: points {i}, {j} and {k} are (nearly) collinear or repeated, so four points do "
                    f"not fix the homography; use the corners of a rectangle ({scale_name})"
                )


def _undistort(pixels, K, dist) -> np.ndarray:
    """Pixels (N, 2) undistorted by (K, dist) (``arpa.lens``); unchanged when dist is None."""
    p = np.asarray(pixels, float).reshape(-1, 2)
    if dist is None:
        return p
    if K is None:
        raise CalibrationError("lens distortion coefficients (dist) need the camera matrix K")
    try:
        return undistort_pixels(K, dist, p)
    except LensError as e:
        raise CalibrationError(str(e)) from None


def apply_homography(H, points) -> np.ndarray:
    """Points (N, 2) mapped by a 3x3 homography H: [x', y', w] = H [x, y, 1], then (x' / w, y' / w).

    Pixel -> table with a calibration's ``H`` (pixels in, metres out), table -> pixel with its inverse.
    """
    p = as_points("points", points)
    q = np.c_[p, np.ones(len(p))] @ np.asarray(H, dtype=float).T
    return q[:, :2] / q[:, 2:3]


@dataclass
class TableCalibration:
    """A pixel -> table map (``H``, 3x3, table in metres) and the points it was fitted to.

    ``K`` (3x3 camera matrix, pixels), when given, enables ``to_table(pixels, height=h)`` for h != 0.
    ``dist`` (OpenCV distortion coefficients k1, k2, p1, p2[, k3], with K from ``cv2.calibrateCamera``)
    makes every map undistort pixels first; ``H`` then maps undistorted pixels. Without it the lens is
    taken as ideal (about 1-2 mm of error over the table for a typical webcam, anchors.md 4.2).
    ``intrinsics`` (``arpa.lens.Intrinsics``), when measured, supplies K and dist and is saved with them.
    """

    H: np.ndarray
    pixels: np.ndarray  # (N, 2) fitted pixel points
    table_xy: np.ndarray  # (N, 2) metres
    method: str = "homography"  # or "three_point"
    K: np.ndarray | None = None
    dist: np.ndarray | None = None
    inliers: np.ndarray | None = None  # (N,) bool, from RANSAC
    meta: dict = field(default_factory=dict)
    intrinsics: Intrinsics | None = None

    def __post_init__(self):
        if self.intrinsics is not None:
            self._take_intrinsics()
        self.H = np.asarray(self.H, dtype=float)
        if self.H.shape != (3, 3) or not np.all(np.isfinite(self.H)) or abs(np.linalg.det(self.H)) < 1e-300:
            raise CalibrationError(f"H must be a finite invertible 3x3 matrix, got {self.H!r}")
        self.H = self.H / self.H[2, 2] if abs(self.H[2, 2]) > 1e-12 else self.H
        self.pixels = as_points("pixels", self.pixels)
        self.table_xy = as_points("table_xy", self.table_xy)
        if self.inliers is None:
            self.inliers = np.ones(len(self.pixels), bool)
        self.inliers = np.asarray(self.inliers, bool)
        if self.K is not None:
            try:
                self.K = check_camera_matrix(self.K)
            except LensError as e:
                raise CalibrationError(str(e)) from None
        if self.dist is not None:
            self.dist = np.asarray(self.dist, dtype=float).ravel()
            _undistort(self.pixels[:1], self.K, self.dist)  # checks K and dist

    def _take_intrinsics(self) -> None:
        """K and dist from the measured intrinsics; CalibrationError if others were given as well."""
        i = self.intrinsics
        for name, given, measured in (("K", self.K, i.K), ("dist", self.dist, i.dist)):
            if given is not None and not np.array_equal(np.asarray(given, float).ravel(), measured.ravel()):
                raise CalibrationError(f"{name} differs from the intrinsics' {name}: pass one or the other")
        self.K, self.dist = i.K, i.dist

    # --- the map -------------------------------------------------------------------------------------
    def to_table(self, pixels, height: float = 0.0) -> np.ndarray:
        """Pixels (M, 2) -> table (M, 2) metres of the points seen there at ``height`` m above the table."""
        p = as_points("pixels", pixels)
        return apply_homography(self._H_at(height), self.undistort(p))

    def to_pixels(self, table_xy, height: float = 0.0) -> np.ndarray:
        """Table points (M, 2) metres, ``height`` m above the table -> pixels (M, 2)."""
        p = as_points("table_xy", table_xy)
        return self.distort(apply_homography(np.linalg.inv(self._H_at(height)), p))

    def points_to_pixels(self, points_xyz) -> np.ndarray:
        """Points (M, 3) metres, table frame (z = height above the table), each at its own height -> pixels
        (M, 2): ``to_pixels`` point by point."""
        points = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
        return np.array([self.to_pixels(p[None, :2], height=p[2])[0] for p in points]).reshape(-1, 2)

    def undistort(self, pixels) -> np.ndarray:
        """Measured pixels (M, 2) -> where an ideal pinhole camera with the same K would see them."""
        return _undistort(pixels, self.K, self.dist)

    def distort(self, pixels) -> np.ndarray:
        """Ideal pinhole pixels (M, 2) -> where the real lens puts them (inverse of ``undistort``)."""
        p = np.asarray(pixels, float).reshape(-1, 2)
        return p if self.dist is None else distort_pixels(self.K, self.dist, p)

    def _H_at(self, height: float) -> np.ndarray:
        """Pixel -> table homography for the plane z = height."""
        number = isinstance(height, (int, float, np.number)) and not isinstance(height, bool)
        if not (number and np.isfinite(height)):
            raise CalibrationError(
                f"height must be one finite number of metres, got {height!r}: for points at several heights "
                "use points_to_pixels(points_xyz)"
            )
        if height == 0.0:
            return self.H
        if self.K is None or self.method != "homography":
            raise CalibrationError(
                "a height correction needs the camera matrix K and a homography calibration: pass K to "
                "fit_homography (TwinCamera.K, or arpa.pinhole.camera_matrix(width, height, hfov_deg) "
                "for a webcam)"
            )
        camera_z = self.camera_position()[2]
        if height >= camera_z:
            raise CalibrationError(
                f"height {height} m is not below the camera ({camera_z:.3f} m above the table)"
            )
        G, r3 = self._plane_homography()
        # A point (x, y, h) projects to G [x, y, 1] + h K r3, so the plane z = h has G_h = G + h K r3 e3^T.
        G_h = G.copy()
        G_h[:, 2] += height * (self.K @ r3)
        return np.linalg.inv(G_h)

    def _plane_homography(self):
        """(G, r3): the table -> pixel homography scaled to K [r1 r2 t]; the table's z axis in the camera."""
        G = np.linalg.inv(self.H)
        M = np.linalg.solve(self.K, G)
        scale = 2.0 / (np.linalg.norm(M[:, 0]) + np.linalg.norm(M[:, 1]))
        if M[2, 2] * scale < 0:  # the table must lie in front of the camera (t_z > 0)
            scale = -scale
        M = M * scale
        r3 = np.cross(M[:, 0], M[:, 1])
        return G * scale, r3 / np.linalg.norm(r3)

    def plane_pose(self) -> np.ndarray:
        """T_camera_table (4x4): the table frame in the camera frame (OpenCV: x right, y down, z forward)."""
        if self.K is None:
            raise CalibrationError("plane_pose needs the camera matrix K (pass K to fit_homography)")
        G, r3 = self._plane_homography()
        M = np.linalg.solve(self.K, G)
        U, _, Vt = np.linalg.svd(np.c_[M[:, 0], M[:, 1], r3])
        T = np.eye(4)
        T[:3, :3] = U @ Vt  # nearest rotation
        T[:3, 3] = M[:, 2]
        return T

    def camera_position(self) -> np.ndarray:
        """Camera centre in the table frame (3,) metres."""
        T = self.plane_pose()
        return -T[:3, :3].T @ T[:3, 3]

    # --- quality -------------------------------------------------------------------------------------
    def errors_mm(self, pixels, table_xy) -> np.ndarray:
        """(M,) distances in mm from where each pixel (M, 2) maps on the table to its true point (M, 2) m."""
        p, xy = as_points("pixels", pixels), as_points("table_xy", table_xy)
        if len(p) != len(xy):
            raise CalibrationError(f"pixels and table_xy differ in length: {len(p)} and {len(xy)}")
        return 1000.0 * np.linalg.norm(self.to_table(p) - xy, axis=1)

    def rms_error_mm(self, pixels, table_xy) -> float:
        """RMS of ``errors_mm`` in mm; on points not used in the fit it is the honest accuracy of the map."""
        return float(np.sqrt(np.mean(self.errors_mm(pixels, table_xy) ** 2)))

    def residuals_mm(self) -> np.ndarray:
        """(N,) distance in mm between each fitted table point and where its pixel maps to."""
        return self.errors_mm(self.pixels, self.table_xy)

    @property
    def reprojection_error_mm(self) -> float:
        """RMS table error over the inlier fit points, mm (0 for an exact 4-point fit: verify elsewhere)."""
        return self.rms_error_mm(self.pixels[self.inliers], self.table_xy[self.inliers])

    @property
    def reprojection_error_px(self) -> float:
        """RMS image error over the inlier fit points, in pixels."""
        d = self.to_pixels(self.table_xy) - self.pixels
        return float(np.sqrt(np.mean(np.sum(d[self.inliers] ** 2, axis=1))))

    # --- files ---------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = {
            "format": FILE_FORMAT,
            "version": VERSION,
            "method": self.method,
            "H_pixel_to_table": self.H.tolist(),
            "pixels": self.pixels.tolist(),
            "table_xy_m": self.table_xy.tolist(),
            "inliers": self.inliers.tolist(),
            "reprojection_error_mm": self.reprojection_error_mm,
            "meta": self.meta,
        }
        if self.K is not None:
            d["K"] = self.K.tolist()
        if self.dist is not None:
            d["dist"] = self.dist.tolist()
        if self.intrinsics is not None:
            i = self.intrinsics
            d["intrinsics"] = {"image_size": list(i.image_size), "rms_px": i.rms_px, "views": i.views}
        d["checksum"] = checksum(d)
        return d

    def save(self, path=None) -> Path:
        """Write a small JSON file, whole or not at all; returns its path.

        The default path is ``default_calibration_path()``.
        """
        path = default_calibration_path() if path is None else Path(path)
        return write_atomically(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path=None) -> TableCalibration:
        """Read a file written by ``save`` (default ``default_calibration_path()``), refusing one that fails
        the schema (``arpa.calibration_file``), its checksum, or whose stored error is not the error
        recomputed from its own points."""
        path = default_calibration_path() if path is None else Path(path)
        try:
            d = read_file_dict(path)
            check_file_dict(d, str(path), FILE_FORMAT)
        except FileNotFoundError:
            raise CalibrationError(
                f"no calibration file at {path}: run the calibration procedure first"
            ) from None
        except OSError as e:
            raise CalibrationError(f"cannot read the calibration file {path}: {e}") from None
        except CalibrationFileError as e:
            raise CalibrationError(str(e)) from None
        measured = d.get("intrinsics")
        cal = cls(
            H=d["H_pixel_to_table"],
            pixels=d["pixels"],
            table_xy=d["table_xy_m"],
            method=d["method"],
            K=d.get("K"),
            dist=d.get("dist"),
            inliers=d["inliers"],
            meta=d.get("meta", {}),
            intrinsics=None if measured is None else Intrinsics(d["K"], d["dist"], **measured),
        )
        stored, actual = d["reprojection_error_mm"], cal.reprojection_error_mm
        if not math.isclose(stored, actual, rel_tol=1e-6, abs_tol=1e-6):
            raise CalibrationError(
                f"{path}: it claims {stored:.3f} mm of error but its own points give "
                f"{actual:.3f} mm: the map was changed; run the calibration again"
            )
        return cal


def fit_homography(
    pixels, table_xy, K=None, ransac_px: float = 3.0, dist=None, intrinsics: Intrinsics | None = None
) -> TableCalibration:
    """Homography from N >= 4 pixel points (N, 2) to table points (N, 2) in metres.

    N = 4 is an exact fit (no check left: verify with a fifth point). N > 4: RANSAC with an inlier
    threshold of ``ransac_px`` pixels, then a least-squares refinement on the inliers. ``K`` (3x3)
    enables the height correction; ``dist`` (with K) corrects lens distortion; ``intrinsics`` (measured)
    gives both.
    """
    px = as_points("pixels", pixels, min_count=4)
    xy = as_points("table_xy", table_xy, min_count=4)
    if len(px) != len(xy):
        raise CalibrationError(f"pixels and table_xy differ in length: {len(px)} and {len(xy)}")
    _check_spread("table_xy", xy, "in metres")
    _check_spread("pixels", px, "in the image")
    if intrinsics is not None:
        K, dist = intrinsics.K, intrinsics.dist
    ideal = _undistort(px, K, dist)
    if len(px) == 4:
        G, inl = cv2.findHomography(xy, ideal, 0)
        inliers = np.ones(4, bool)
    else:
        G, inl = cv2.findHomography(xy, ideal, cv2.RANSAC, ransac_px, maxIters=2000, confidence=0.999)
        inliers = None if inl is None else inl.ravel().astype(bool)
    if G is None or not np.all(np.isfinite(G)) or inliers is None or inliers.sum() < 4:
        raise CalibrationError(
            "no homography fits these points (are pixels and table points in the same order?)"
        )
    return TableCalibration(np.linalg.inv(G), px, xy, "homography", K, dist, inliers, intrinsics=intrinsics)
