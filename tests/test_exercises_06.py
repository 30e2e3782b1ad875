"""Lesson 06's checks accept the right answers and reject plausible wrong ones, naming the mistake and never
printing an expected value."""

import cv2
import numpy as np
import pytest

from arpa.calibration import fit_homography
from arpa.exercises import lesson06 as check
from arpa.exercises.core import rng_for

# --- 6.1 the 2018 three-point map ------------------------------------------------------------------------


def three_point_map(pixels, origin_px, xmax_px, ymax_px, rig, span_bug=False, always_columns=False):
    """The 2018 map: x from the image axis x-max moved along, y from the other; span_bug: 2018's formula."""
    x_min, x_max, y_min, y_max = rig
    ix = 0 if always_columns or abs(xmax_px[0] - origin_px[0]) >= abs(xmax_px[1] - origin_px[1]) else 1
    iy = 1 - ix
    sx = (x_max if span_bug else x_max - x_min) / (xmax_px[ix] - origin_px[ix])
    sy = (y_max if span_bug else y_max - y_min) / (ymax_px[iy] - origin_px[iy])
    return np.c_[x_min + sx * (pixels[:, ix] - origin_px[ix]), y_min + sy * (pixels[:, iy] - origin_px[iy])]


def affine_map(pixels, origin_px, xmax_px, ymax_px, rig):
    x_min, x_max, y_min, y_max = rig
    A = np.linalg.solve(
        np.c_[[origin_px, xmax_px, ymax_px], np.ones(3)], [[x_min, y_min], [x_max, y_min], [x_min, y_max]]
    )
    return np.c_[pixels, np.ones(len(pixels))] @ A


def three_point_leaks():
    rng = rng_for("06", "three_point_map")
    return [float(v) for v in check.three_point_want(check.three_point_case(rng, True, False))[0]]


def test_three_point_map_accepts_the_fixed_2018_map(judge):
    assert judge(check.three_point_map, three_point_map)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda *a: three_point_map(*a, span_bug=True), "2018 bug"),
        (lambda *a: three_point_map(*a, always_columns=True), "along the rows"),
        (affine_map, "affine map through the three points"),
        (lambda *a: three_point_map(*a)[:, ::-1], "wrong at every test case"),
        (lambda *a: three_point_map(*a)[:1], "shape"),
    ],
)
def test_three_point_map_rejects_wrong_maps(judge, wrong, kind):
    passed, printed = judge(check.three_point_map, wrong, leaks=three_point_leaks())
    assert not passed and kind in printed


# --- 6.2 applying a homography ---------------------------------------------------------------------------


def apply_homography(H, pixels):
    q = np.c_[pixels, np.ones(len(pixels))] @ H.T
    return q[:, :2] / q[:, 2:]


def homography_leaks():
    H, p = check.homography_cases(rng_for("06", "apply_homography"))[0]
    return [float(v) for v in apply_homography(H, p)[0]]


def test_apply_homography_accepts_the_projective_divide(judge):
    assert judge(check.apply_homography, apply_homography)[0]

    def one_at_a_time(H, pixels):
        return [(H @ [u, v, 1])[:2] / (H @ [u, v, 1])[2] for u, v in pixels]

    assert judge(check.apply_homography, one_at_a_time)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda H, p: (np.c_[p, np.ones(len(p))] @ H.T)[:, :2], "divide by the third component"),
        (lambda H, p: (np.c_[p, np.ones(len(p))] @ H.T)[:, :2] / H[2, 2], "not by a constant"),
        (lambda H, p: apply_homography(H.T, p), "H transposed"),
        (lambda H, p: apply_homography(H, p[:, ::-1]), "put u first"),
        (lambda H, p: np.c_[p, np.ones(len(p))] @ H.T, "shape"),
    ],
)
def test_apply_homography_rejects_wrong_maps(judge, wrong, kind):
    passed, printed = judge(check.apply_homography, wrong, leaks=homography_leaks())
    assert not passed and kind in printed


# --- 6.3 parallax ----------------------------------------------------------------------------------------


def parallax_offset(camera_height, marker_height, distance):
    return distance * marker_height / (camera_height - marker_height)


def test_parallax_offset_accepts_similar_triangles(judge):
    assert judge(check.parallax_offset, parallax_offset)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda H, h, d: 1000 * parallax_offset(H, h, d), "millimetres"),
        (lambda H, h, d: d * h / H, "H - h tall"),
        (lambda H, h, d: d * H / (H - h), "where the marker lands"),
        (lambda H, h, d: -parallax_offset(H, h, d), "positive"),
        (lambda H, h, d: h * (H - h) / max(d, 1e-3), "offset: right at"),
        (lambda H, h, d: [parallax_offset(H, h, d)], "shape"),
    ],
)
def test_parallax_offset_rejects_wrong_offsets(judge, wrong, kind):
    leaks = [check.parallax_want(*c) for c in check.parallax_cases(rng_for("06", "parallax_offset"))[:3]]
    passed, printed = judge(check.parallax_offset, wrong, leaks=leaks + [10.53, 0.01053])
    assert not passed and kind in printed


# --- 6.4 the RMS error on held-out points ----------------------------------------------------------------


def holdout_errors_mm(pixels, table_xy, fit, fit_on_all=False):
    rest = [i for i in range(len(pixels)) if i not in fit]
    cal = fit_homography(pixels if fit_on_all else pixels[fit], table_xy if fit_on_all else table_xy[fit])
    return 1000 * np.linalg.norm(cal.to_table(pixels[rest]) - table_xy[rest], axis=1)


def holdout_rms_mm(pixels, table_xy, fit):
    return float(np.sqrt(np.mean(holdout_errors_mm(pixels, table_xy, fit) ** 2)))


def all_points_rms(pixels, table_xy, fit):
    cal = fit_homography(pixels[fit], table_xy[fit])
    return float(np.sqrt(np.mean(np.sum((1000 * (cal.to_table(pixels) - table_xy)) ** 2, axis=1))))


def test_holdout_rms_accepts_the_root_mean_square(judge):
    assert judge(check.holdout_rms_mm, holdout_rms_mm)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda p, xy, fit: holdout_rms_mm(p, xy, fit) / 1000, "metres"),
        (lambda p, xy, fit: holdout_errors_mm(p, xy, fit).mean(), "mean distance"),
        (
            lambda p, xy, fit: np.sqrt(np.mean((holdout_errors_mm(p, xy, fit) / np.sqrt(2)) ** 2)),
            "separately",
        ),
        (lambda p, xy, fit: np.mean(holdout_errors_mm(p, xy, fit) ** 2), "without the square root"),
        (lambda p, xy, fit: holdout_errors_mm(p, xy, fit).max(), "largest"),
        (all_points_rms, "includes the points the homography was fitted to"),
        (
            lambda p, xy, fit: np.sqrt(np.mean(holdout_errors_mm(p, xy, fit, fit_on_all=True) ** 2)),
            "fit only",
        ),
    ],
)
def test_holdout_rms_rejects_wrong_errors(judge, wrong, kind):
    leaks = [check.holdout_want(*check.holdout_case(rng_for("06", "holdout_rms_mm"), 20))]
    passed, printed = judge(check.holdout_rms_mm, wrong, leaks=leaks)
    assert not passed and kind in printed


# --- 6.5 the lens distortion model -----------------------------------------------------------------------


def distort(K, dist, pixels, tangential=True, swap=False, squared=True, normalised=True):
    """The student's model: normalise, radial factor and tangential terms, back to pixels."""
    k1, k2, p1, p2 = dist[:4]
    if swap:
        p1, p2 = p2, p1
    fx, fy = (K[0, 0], K[1, 1]) if normalised else (1.0, 1.0)
    x, y = (pixels[:, 0] - K[0, 2]) / fx, (pixels[:, 1] - K[1, 2]) / fy
    r2 = x**2 + y**2 if squared else np.hypot(x, y)
    t = 1.0 if tangential else 0.0
    xd = x * (1 + k1 * r2 + k2 * r2**2) + t * (2 * p1 * x * y + p2 * (r2 + 2 * x**2))
    yd = y * (1 + k1 * r2 + k2 * r2**2) + t * (p1 * (r2 + 2 * y**2) + 2 * p2 * x * y)
    return np.c_[fx * xd + K[0, 2], fy * yd + K[1, 2]]


def distort_leaks():
    K, d, p = check.lens_cases(rng_for("06", "distort"))[0]
    return [float(v) for v in distort(K, d, p)[0]]


def test_distort_accepts_the_model_written_out(judge):
    assert judge(check.distort, distort)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda K, d, p: distort(K, d, p, tangential=False), "tangential terms"),
        (lambda K, d, p: distort(K, d, p, swap=True), "p1 and p2 are swapped"),
        (lambda K, d, p: distort(K, d, p, squared=False), "r squared"),
        (lambda K, d, p: distort(K, d, p, normalised=False), "normalise first"),
        (lambda K, d, p: cv2.undistortPoints(p.reshape(-1, 1, 2), K, d, P=K).reshape(-1, 2), "the inverse"),
        (lambda K, d, p: distort(K, d, p)[:, ::-1], "wrong at every test case"),
    ],
)
def test_distort_rejects_wrong_models(judge, wrong, kind):
    passed, printed = judge(check.distort, wrong, leaks=distort_leaks())
    assert not passed and kind in printed


# --- 6.6 do the views cover the image? -------------------------------------------------------------------


def coverage(pixels, image_size, grid, how=np.floor, keep_outside=False, as_bool=False):
    cols, rows = grid
    counts = np.zeros((rows, cols), int)
    for u, v in pixels:
        c, r = int(how(u / image_size[0] * cols)), int(how(v / image_size[1] * rows))
        if keep_outside:
            c, r = min(max(c, 0), cols - 1), min(max(r, 0), rows - 1)
        if 0 <= c < cols and 0 <= r < rows:
            counts[r, c] += 1
    return counts > 0 if as_bool else counts


def coverage_leaks():
    p, size, grid = check.coverage_cases(rng_for("06", "coverage"))[0]
    return [str(coverage(p, size, grid).tolist())]


def test_coverage_accepts_counts_by_floor(judge):
    assert judge(check.coverage, coverage)[0]


@pytest.mark.parametrize(
    "wrong, kind",
    [
        (lambda p, s, g: coverage(p, s, g, keep_outside=True), "outside the image are counted"),
        (lambda p, s, g: coverage(p, s, g, as_bool=True), "count the corners in each cell"),
        (lambda p, s, g: coverage(p, s, g, how=np.round), "take the floor"),
        (lambda p, s, g: coverage(p, s, g).T, "shape"),
    ],
)
def test_coverage_rejects_wrong_counts(judge, wrong, kind):
    passed, printed = judge(check.coverage, wrong, leaks=coverage_leaks())
    assert not passed and kind in printed
