"""Camera-to-table calibration: homography, the 2018 three-point method, height correction.

Also calibration files and bad input.
"""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from arpa.aruco import aruco_marker_image, detect_aruco, fit_aruco, rig_sheet
from arpa.calibration import (
    CalibrationError,
    TableCalibration,
    apply_homography,
    fit_homography,
)
from arpa.pinhole import camera_matrix, look_at_pose, project
from arpa.three_point import fit_three_point, map_coordinate_2018
from arpa.vision import detect_markers

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
K = camera_matrix(640, 480, 60.0)
RIG = np.array([[0.0, 0.0], [0.19, 0.0], [0.0, 0.26], [0.19, 0.26]])
GX, GY = np.meshgrid(np.linspace(0, 0.19, 11), np.linspace(0, 0.26, 14))
GRID = np.c_[GX.ravel(), GY.ravel()]


def view(tilt, yaw=3.0, distance=0.6):
    """The camera over the rig, `yaw` deg from square: at yaw 0 the image x axis runs along the rig's x."""
    return look_at_pose((0.095, 0.13, 0.0), distance, tilt, 90.0 + yaw)


def px_of(T, xy, z=0.0):
    xy = np.asarray(xy, float).reshape(-1, 2)
    return project(K, T, np.c_[xy, np.full(len(xy), z)])


def rms_mm(cal, T, xy=GRID, z=0.0, height=0.0):
    err = cal.to_table(px_of(T, xy, z), height=height) - xy
    return float(1000 * np.sqrt(np.mean(np.sum(err**2, axis=1))))


@pytest.mark.parametrize("tilt", [0, 15, 30, 45])
def test_homography_is_exact_at_any_tilt_and_sub_mm_with_noise(tilt):
    T = view(tilt, yaw=20)
    cal = fit_homography(px_of(T, RIG), RIG)
    assert rms_mm(cal, T) < 1e-3
    rng = np.random.default_rng(tilt)
    noisy = fit_homography(px_of(T, RIG) + rng.normal(0, 0.2, (4, 2)), RIG)
    assert rms_mm(noisy, T) < 1.0
    back = cal.to_pixels(cal.to_table(px_of(T, GRID)))
    assert np.allclose(back, px_of(T, GRID), atol=1e-6)


def test_ransac_drops_a_misplaced_point():
    T = view(25)
    pts = np.array(
        [[0, 0], [0.19, 0], [0, 0.26], [0.19, 0.26], [0.095, 0], [0.095, 0.26], [0, 0.13], [0.19, 0.13]]
    )
    px = px_of(T, pts) + np.random.default_rng(1).normal(0, 0.2, (8, 2))
    px[5] += (25.0, -10.0)  # the marker was not on that point
    cal = fit_homography(px, pts)
    assert cal.inliers.tolist() == [True] * 5 + [False] + [True] * 2
    assert cal.reprojection_error_mm < 0.5 and cal.reprojection_error_px < 0.5
    assert rms_mm(cal, T) < 1.0
    assert cal.residuals_mm()[5] > 10


def test_height_correction_removes_parallax():
    T = view(30, yaw=10)
    cal = fit_homography(px_of(T, RIG), RIG, K=K)
    for h in (0.01, 0.03, 0.15):
        seen = px_of(T, GRID, z=h)
        uncorrected = 1000 * np.linalg.norm(cal.to_table(seen) - GRID, axis=1)
        assert uncorrected.mean() > 100 * h  # parallax: millimetres per centimetre of height
        assert rms_mm(cal, T, z=h, height=h) < 1e-4
        assert np.allclose(cal.to_pixels(GRID, height=h), seen, atol=1e-6)
    # the table's pose and the camera position come out of H and K
    assert np.allclose(cal.plane_pose(), np.linalg.inv(T), atol=1e-6)
    assert np.allclose(cal.camera_position(), T[:3, 3], atol=1e-6)


def test_height_needs_K_and_a_homography():
    T = view(0)
    cal = fit_homography(px_of(T, RIG), RIG)
    with pytest.raises(CalibrationError, match="camera matrix K"):
        cal.to_table([[320, 240]], height=0.02)
    with pytest.raises(CalibrationError, match="needs the camera matrix"):
        cal.plane_pose()
    three = fit_three_point(*px_of(T, RIG[:3]))
    with pytest.raises(CalibrationError):
        three.to_table([[320, 240]], height=0.02)
    with pytest.raises(CalibrationError, match="finite"):
        fit_homography(px_of(T, RIG), RIG, K=K).to_table([[320, 240]], height=float("nan"))
    with pytest.raises(CalibrationError, match="not below the camera"):
        fit_homography(px_of(T, RIG), RIG, K=K).to_table([[320, 240]], height=0.7)
    with_k = fit_homography(px_of(T, RIG), RIG, K=K)
    for bad in (np.array([0.01, 0.02]), "0.01", True, None):  # one height per call: points_to_pixels for more
        with pytest.raises(CalibrationError, match="one finite number of metres.*points_to_pixels"):
            with_k.to_pixels([[0.1, 0.0], [0.2, 0.0]], height=bad)
    heights = with_k.points_to_pixels([[0.1, 0.0, 0.01], [0.2, 0.0, 0.02]])
    assert np.allclose(heights[1], with_k.to_pixels([[0.2, 0.0]], height=0.02)[0])


def test_three_point_reproduces_2018_numbers_on_a_straight_down_camera():
    T = view(0.0, yaw=0.0)
    rng = np.random.default_rng(5)
    # 2018: 50-frame integer (Python 2) means of the marker centre at origin, x-max, y-max
    means = [np.floor(np.mean(px_of(T, p) + rng.normal(0, 0.3, (50, 2)), axis=0)) for p in RIG[:3]]
    (x1, y1), (x2, _), (_, y3) = means
    cal = fit_three_point(*means)
    targets = px_of(T, GRID) + rng.normal(0, 0.3, (len(GRID), 2))
    ours = cal.to_table(targets)
    theirs = np.array(
        [
            [map_coordinate_2018(u, x1, x2, 0, 0.19), map_coordinate_2018(v, y1, y3, 0, 0.26)]
            for u, v in targets
        ]
    )
    assert np.allclose(ours, theirs, atol=1e-12)
    # looking straight down with the rig square to the image, the method is good to a few mm (integer means)
    assert rms_mm(cal, T) < 3.0


def test_three_point_formula_bug_is_fixed():
    # a rig whose x runs from 0.05 to 0.24 m: 2018's real_min + scaled * real_max overshoots by real_min
    T = view(0, yaw=0)
    ref = np.array([[0.05, 0.0], [0.24, 0.0], [0.05, 0.26]])
    o, xm, ym = px_of(T, ref)
    cal = fit_three_point(o, xm, ym, x_min_m=0.05, x_max_m=0.24)
    u = px_of(T, [[0.24, 0.1]])[0, 0]
    assert cal.to_table(px_of(T, [[0.24, 0.1]]))[0] == pytest.approx([0.24, 0.1], abs=1e-9)
    assert map_coordinate_2018(u, o[0], xm[0], 0.05, 0.24) == pytest.approx(0.29, abs=1e-9)


def test_three_point_fails_under_tilt_and_yaw_where_the_homography_does_not():
    errors = {}
    for tilt in (0, 30):
        T = view(tilt, yaw=3.0)
        px = px_of(T, RIG)
        errors[tilt] = (rms_mm(fit_three_point(*px[:3]), T), rms_mm(fit_homography(px, RIG), T))
    assert errors[0][0] > 5 and errors[30][0] > 10  # 3 deg of yaw is already several mm; tilt makes it cm
    assert errors[0][1] < 1e-3 and errors[30][1] < 1e-3


def test_three_point_handles_a_camera_turned_90_degrees():
    # The twin's default camera: table x points up the image, table y to the left.
    T = look_at_pose((0.095, 0.13, 0.0), 0.6, tilt_deg=0.0, yaw_deg=0.0)
    cal = fit_three_point(*px_of(T, RIG[:3]))
    assert rms_mm(cal, T) < 1e-3


@pytest.mark.parametrize(
    "pixels, table, words",
    [
        (RIG[:3] * 1000, RIG[:3], "at least 4"),
        ([[0, 0], [1, 1], [2, 2], [3, 3]], [[0, 0], [1, 1], [2, 2], [3, 3]], "collinear"),
        ([[0, 0], [100, 0], [200, 0], [0, 100]], RIG, "collinear"),
        ([[0, 0], [100, 0], [0, 100], [0, 100]], RIG, "collinear or repeated"),
        ([[0, 0], [100, 0], [0, np.nan], [100, 100]], RIG, "NaN"),
        ([[0, 0], [100, 0], [0, 100], [100, 100], [50, 50]], RIG, "differ in length"),
        ([[0, 0, 1], [100, 0, 1], [0, 100, 1], [100, 100, 1]], RIG, "shape"),
        ([["a", 0], [1, 0], [0, 1], [1, 1]], RIG, "numbers"),
    ],
)
def test_bad_calibration_points_raise_clear_errors(pixels, table, words):
    with pytest.raises(CalibrationError, match=words):
        fit_homography(pixels, table)


def test_three_point_bad_input():
    with pytest.raises(CalibrationError, match="different image axes"):
        fit_three_point((100, 100), (100.5, 100), (100, 300))  # marker not moved for x-max
    with pytest.raises(CalibrationError, match="NaN"):
        fit_three_point((np.nan, 100), (300, 100), (100, 300))
    with pytest.raises(CalibrationError):
        TableCalibration.load(DATA / "no_such_file.json")


def test_save_and_load(tmp_path, monkeypatch):
    T = view(20)
    cal = fit_homography(px_of(T, GRID[::7]), GRID[::7], K=K)
    path = cal.save(tmp_path / "sub" / "table.json")
    assert path.stat().st_size < 20000
    back = TableCalibration.load(path)
    assert np.allclose(back.H, cal.H) and np.allclose(back.K, K) and back.method == "homography"
    assert np.allclose(back.to_table([[300, 200]], height=0.02), cal.to_table([[300, 200]], height=0.02))
    lens = fit_homography(px_of(T, GRID[::7]), GRID[::7], K=K, dist=[-0.1, 0.01, 0, 0, 0])
    assert np.allclose(TableCalibration.load(lens.save(tmp_path / "lens.json")).dist, lens.dist)
    monkeypatch.setenv("ARPA_DATA_DIR", str(tmp_path / "data"))  # the default: the user data folder
    assert cal.save() == tmp_path / "data" / "calibration" / "table_calibration.json"
    assert np.allclose(TableCalibration.load().H, cal.H)
    (tmp_path / "bad.json").write_text(json.dumps({"format": "something else"}))
    with pytest.raises(CalibrationError, match="not an ARPA table calibration"):
        TableCalibration.load(tmp_path / "bad.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(CalibrationError, match="not valid JSON"):
        TableCalibration.load(tmp_path / "broken.json")


def test_camera_helpers_agree_with_the_twin():
    from arpa.sim import CameraConfig, Twin

    config = CameraConfig.looking_at((0.15, 0.02), 0.65, tilt_deg=25, yaw_deg=15)
    with Twin(camera=config) as twin:
        assert np.allclose(twin.camera.K, camera_matrix(640, 480, 60.0))
        pts = np.array([[0.1, 0.05, 0.0], [0.25, -0.1, 0.03]])
        assert np.allclose(project(twin.camera.K, twin.camera.T_base_camera, pts), twin.camera.project(pts))
    with pytest.raises(ValueError, match="hfov_deg"):
        camera_matrix(640, 480, 0.5)


# --- the shipped calibration images -----------------------------------------------------------------------


def shipped_grids():
    truth = json.loads((DATA / "ground_truth.json").read_text())
    return [r for r in truth["images"] if r["set"] == "calibration"]


@pytest.mark.parametrize("rec", shipped_grids(), ids=lambda r: r["file"])
def test_homography_on_shipped_images_is_within_1_mm(rec):
    """Detect the grid of markers, fit on the 4 outer corners, check every grid point (tilt up to 35 deg)."""
    found = np.array([m.center for m in detect_markers(cv2.imread(str(DATA / rec["file"])))])
    truth_px = np.array([m["pixel"] for m in rec["markers"]])
    xy = np.array([m["xy"] for m in rec["markers"]])
    assert len(found) == len(truth_px)
    nearest = [int(np.argmin(np.linalg.norm(found - t, axis=1))) for t in truth_px]  # pair up by position
    px = found[nearest]
    corners = [
        int(np.argmin(np.linalg.norm(xy - c, axis=1)))
        for c in [(0.05, -0.15), (0.3, -0.15), (0.05, 0.15), (0.3, 0.15)]
    ]
    cal = fit_homography(px[corners], xy[corners], K=np.array(rec["K"]))
    err = 1000 * np.linalg.norm(cal.to_table(px) - xy, axis=1)
    assert np.sqrt(np.mean(err**2)) <= 1.0 and err.max() < 2.0
    everything = fit_homography(px, xy)
    assert everything.inliers.all() and everything.reprojection_error_mm <= 1.0
    # the camera the calibration implies is where the twin put it
    T = np.array(rec["T_base_camera"])
    assert np.linalg.norm(cal.camera_position() - T[:3, 3]) < 0.01


@pytest.mark.parametrize(
    "rec",
    [r for r in json.loads((DATA / "ground_truth.json").read_text())["images"] if r["set"] == "aruco"],
    ids=lambda r: r["file"],
)
def test_aruco_one_shot_calibration_on_shipped_images(rec):
    img = cv2.imread(str(DATA / rec["file"]))
    found = detect_aruco(img)
    for a in rec["aruco"]:
        if a["id"] in found:
            assert np.abs(found[a["id"]] - np.array(a["corners_px"])).max() < 0.6  # corners, sub-pixel
    assert len(found) >= 3  # the arm may hide one
    layout = {a["id"]: a["center_xy"] for a in rec["aruco"]}
    cal = fit_aruco(img, layout, side_m=rec["aruco"][0]["side_m"], K=np.array(rec["K"]))
    T = np.array(rec["T_base_camera"])
    gx, gy = np.meshgrid(np.linspace(0.03, 0.3, 10), np.linspace(-0.15, 0.15, 10))
    grid = np.c_[gx.ravel(), gy.ravel()]
    px = project(np.array(rec["K"]), T, np.c_[grid, np.zeros(len(grid))])
    err = 1000 * np.linalg.norm(cal.to_table(px) - grid, axis=1)
    assert np.sqrt(np.mean(err**2)) <= 1.0
    assert np.linalg.norm(cal.camera_position() - T[:3, 3]) < 0.005


def test_aruco_bad_input():
    blank = np.full((480, 640, 3), 200, np.uint8)
    with pytest.raises(CalibrationError, match="only ArUco markers"):
        fit_aruco(blank, {0: (0, 0), 1: (0.1, 0)}, side_m=0.05)
    with pytest.raises(CalibrationError, match="side_m"):
        fit_aruco(blank, {0: (0, 0)}, side_m=0)
    with pytest.raises(CalibrationError, match="unknown ArUco dictionary"):
        aruco_marker_image(0, dictionary="DICT_NOPE")
    sheet = np.full((300, 300), 255, np.uint8)
    sheet[50:250, 50:250] = aruco_marker_image(7, 200)
    assert list(detect_aruco(cv2.cvtColor(sheet, cv2.COLOR_GRAY2BGR))) == [7]
    with pytest.raises(CalibrationError, match=r"\[7\]"):  # the marker seen is not in the layout
        fit_aruco(cv2.cvtColor(sheet, cv2.COLOR_GRAY2BGR), {0: (0, 0), 1: (0.1, 0)}, side_m=0.05)


def test_printed_rig_sheet_calibrates_a_tilted_camera():
    refs = {"origin": (0.10, -0.07), "x-max": (0.25, -0.07), "y-max": (0.10, 0.07), "corner": (0.25, 0.07)}
    sheet, layout, sheet_to_table = rig_sheet(refs, dpi=150)
    assert sheet.shape == (1754, 1240) and sheet.dtype == np.uint8  # A4 at 150 dpi
    # the crosses are printed where the table points are: the centre of each cross's circle
    to_px = np.linalg.inv(sheet_to_table)
    for xy in refs.values():
        u, v = (to_px @ [xy[0], xy[1], 1.0])[:2]
        assert sheet[int(round(v)), int(round(u))] == 0  # the cross's centre is inked
    # photograph it lying on the table with a camera tilted 30 deg (exact plane warp, 4x supersampled)
    T = look_at_pose((0.17, 0.0, 0.0), 0.55, 30.0, 110.0)
    Tc = np.linalg.inv(T)
    G = K @ np.c_[Tc[:3, 0], Tc[:3, 1], Tc[:3, 3]]
    S = np.array([[4, 0, 1.5], [0, 4, 1.5], [0, 0, 1.0]])
    big = cv2.warpPerspective(
        sheet, S @ G @ sheet_to_table, (2560, 1920), flags=cv2.INTER_LINEAR, borderValue=120
    )
    photo = cv2.cvtColor(cv2.resize(big, (640, 480), interpolation=cv2.INTER_AREA), cv2.COLOR_GRAY2BGR)
    cal = fit_aruco(photo, layout, side_m=0.04, K=K)
    assert cal.meta["aruco_ids"] == [0, 1, 2, 3]
    assert rms_mm(cal, T) < 1.0
    with pytest.raises(CalibrationError, match="on an ArUco marker"):
        rig_sheet({"bad": layout[0]})
    with pytest.raises(CalibrationError, match="off the sheet"):
        rig_sheet({"bad": (0.5, 0.0)})


def test_lens_distortion_is_corrected_when_known():
    dist = np.array([-0.2, 0.05, 0.0, 0.0, 0.0])  # a typical webcam's barrel distortion
    T = view(25, yaw=10)
    Tc = np.linalg.inv(T)

    def seen_through_lens(xy):
        pts = np.c_[np.asarray(xy, float), np.zeros(len(xy))]
        out, _ = cv2.projectPoints(pts, cv2.Rodrigues(Tc[:3, :3])[0], Tc[:3, 3], K, dist)
        return out.reshape(-1, 2)

    wide = np.array(
        [[-0.1, -0.04], [0.29, -0.04], [-0.1, 0.3], [0.29, 0.3]]
    )  # a table most of the image wide
    gx, gy = np.meshgrid(np.linspace(-0.1, 0.29, 14), np.linspace(-0.04, 0.3, 12))
    grid = np.c_[gx.ravel(), gy.ravel()]
    plain = fit_homography(seen_through_lens(wide), wide)
    e_plain = 1000 * np.linalg.norm(plain.to_table(seen_through_lens(grid)) - grid, axis=1)
    corrected = fit_homography(seen_through_lens(wide), wide, K=K, dist=dist)
    e_corr = 1000 * np.linalg.norm(corrected.to_table(seen_through_lens(grid)) - grid, axis=1)
    assert e_plain.max() > 2.0 and e_corr.max() < 1e-3
    assert np.allclose(corrected.to_pixels(grid), seen_through_lens(grid), atol=1e-4)
    assert corrected.reprojection_error_px < 1e-4
    refs = wide
    with pytest.raises(CalibrationError, match="need the camera matrix K"):
        fit_homography(seen_through_lens(refs), refs, dist=dist)
    with pytest.raises(CalibrationError, match="distortion coefficients"):
        fit_homography(seen_through_lens(refs), refs, K=K, dist=[0.1, 0.2])


def test_apply_homography_divides_by_the_third_component():
    """A scale-and-shift H maps as x = 2u + 1, y = 3v - 2; a projective row makes w = 0.5u + 1 divide both."""
    H = np.array([[2.0, 0.0, 1.0], [0.0, 3.0, -2.0], [0.0, 0.0, 1.0]])
    assert np.allclose(apply_homography(H, [[1.0, 2.0], [0.0, 0.0]]), [[3.0, 4.0], [1.0, -2.0]])
    H[2] = (0.5, 0.0, 1.0)
    assert np.allclose(apply_homography(H, [[2.0, 1.0]]), [[5.0 / 2.0, 1.0 / 2.0]])
    assert np.allclose(apply_homography(-4.0 * H, [[2.0, 1.0]]), [[2.5, 0.5]])  # H is defined up to scale
    with pytest.raises(CalibrationError, match="shape"):
        apply_homography(H, [[1.0, 2.0, 3.0]])


def test_rms_error_on_held_out_points_is_the_root_mean_square_distance():
    T = view(25)
    cal = fit_homography(px_of(T, RIG), RIG)
    truth = np.array([[0.05, 0.05], [0.1, 0.2]])
    off = np.array([[0.003, 0.004], [0.0, 0.0]])  # the first point 5 mm off, the second exact
    assert np.allclose(cal.errors_mm(px_of(T, truth + off), truth), [5.0, 0.0], atol=1e-4)
    assert cal.rms_error_mm(px_of(T, truth + off), truth) == pytest.approx(np.sqrt(12.5), abs=1e-4)
    assert cal.reprojection_error_mm == pytest.approx(0.0, abs=1e-4)
    with pytest.raises(CalibrationError, match="differ in length"):
        cal.rms_error_mm(px_of(T, truth), truth[:1])
