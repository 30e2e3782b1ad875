"""Calibrating the arm with its own camera: each joint's centre offset and scale from where the camera sees
the pointer's fiducial (``arpa.fiducial``) in a set of commanded poses.

Model (``shaft_angles``). A joint commanded to angle q (what the arm file's servo calibration says the
pulse means) turns to offset + scale * q, less the sag of its servo under the arm's weight (holding torque
over the datasheet's stiffness). The fiducial is then at ``fiducial_position`` of those angles (base frame,
metres), and the camera sees it at ``calibration.to_pixels(xy, height=z)`` (the table calibration with K,
lesson 06). ``fit_joint_errors`` finds the 5 offsets and 5 scales that best explain the pixels measured
(``scipy.optimize.least_squares``), with each one's 1-sigma uncertainty from the fit's covariance
sigma^2 (J^T J)^-1, sigma^2 the residual variance. A servo's deadband under a load that always pulls the
same way shifts the shaft by a constant half-band, which the fit cannot tell from a centre offset: the
offset found is the effective one, which is what touching needs. Each pose is approached from above and
from below on every joint (``measure_pose``), and the shaft stops short by the joint's play p on the side
it came from (gear backlash, and the deadband where no load pulls): shaft - came * p, came = +1 after a
move up, -1 after a move down. The two sightings differ by 2 p seen through the pose, so the fit finds the
5 plays too; the planner adds them in the direction of each move (``arpa.sag``).

Poses (``calibration_poses``): seeded random joint vectors that keep every joint 40 mm above the table
and the fiducial 30-220 mm high, in view, with no joint over it; from those, greedily the ones that add
the most information (largest det J^T J of the pixel Jacobian, "D-optimal"): each joint is moved over its
range, the fiducial spreads over the image and its height varies, so no two unknowns have the same effect
on the pixels. ``observability`` gives the Jacobian's singular values, with or without the link lengths.

``calibrate_arm`` is the procedure: move, let the servos settle, look, fit, check (``ArmCalibrationError``
when too few poses were seen or the residual is too large), back home.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from arpa.calibration_procedure import progress_bar
from arpa.fiducial import detect_fiducial, expected_radius_px, fiducial_position
from arpa.kinematics import joint_frames
from arpa.model import ArmModel
from arpa.servo_model import servo_specs
from arpa.statics import gravity_torques
from arpa.touch_plan import clearance

POSE_CLEARANCE = 0.04  # m: joints stay this far above the table in and between calibration poses
MAX_RMS_PX = 1.0  # a fit whose RMS pixel residual is above this is refused
MAX_FIDUCIAL_HEIGHT = 0.22  # m: near the table, where the table calibration's height model is accurate
OCCLUDER_RADIUS = 0.045  # m: a joint (its servo) this near the fiducial, horizontally, and higher hides it
HYSTERESIS_STEP = np.radians(3.0)  # rad: each pose is approached from this far above and below
LENGTH_ROWS = slice(2, 6)  # D-H rows of the link lengths a (elbow, wrist, pointer links and the tool)


class ArmCalibrationError(RuntimeError):
    """The arm calibration cannot be trusted; the message says why and what to do."""


@dataclass
class ArmCalibration:
    """A fit: per joint offset (rad) and scale, their 1-sigma uncertainties, the RMS pixel residual, the
    poses (commanded, rad) and pixels it used, and the arm's clock it took (s)."""

    offset: np.ndarray
    scale: np.ndarray
    offset_sigma: np.ndarray
    scale_sigma: np.ndarray
    rms_px: float
    q: np.ndarray
    pixels: np.ndarray
    seconds: float = float("nan")
    skipped: list[int] = field(default_factory=list)
    play: np.ndarray | None = None  # (n,) rad, with pixels seen from both sides (``measure_pose``)
    play_sigma: np.ndarray | None = None

    def __str__(self) -> str:
        rows = [f"{'joint':>6} {'offset deg':>16} {'scale':>18} {'play deg':>15}"]
        n = len(self.offset)
        play = np.full((2, n), np.nan) if self.play is None else np.degrees([self.play, self.play_sigma])
        for j in range(n):
            rows.append(
                f"{j:>6} {np.degrees(self.offset[j]):+8.3f} +- {np.degrees(self.offset_sigma[j]):.3f} "
                f"{self.scale[j]:10.4f} +- {self.scale_sigma[j]:.4f} {play[0][j]:7.3f} +- {play[1][j]:.3f}"
            )
        rows.append(f"RMS residual {self.rms_px:.3f} px over {len(self.q)} poses, {self.seconds:.1f} s")
        return "\n".join(rows)


def shaft_angles(model: ArmModel, params, q, came=0.0) -> np.ndarray:
    """Where the joints (..., n) rad are for commands q (..., n) rad: the servos turn to r = offset +
    scale * q (params = [offsets (rad), scales, optionally plays (rad)]), sag by tau / k holding the arm's
    weight tau(r) (``arpa.statics``; k each servo's stiffness from the arm file's datasheets), and stop
    short by their play on the side they came from: came (..., n) +1 after a move up, -1 down, 0 unknown."""
    n, params = np.shape(q)[-1], np.asarray(params, dtype=float)
    r = params[:n] + params[n : 2 * n] * np.asarray(q, dtype=float)
    stiffness = np.array([spec.stiffness_nm_per_rad for spec in servo_specs(model)])
    play = params[2 * n : 3 * n] if len(params) > 2 * n else np.zeros(n)
    return r - gravity_torques(model, r) / stiffness - np.asarray(came, dtype=float) * play


def predict_pixels(model: ArmModel, calibration, params, q, came=0.0) -> np.ndarray:
    """Pixels (N, 2) where the camera sees the fiducial for commands q (N, n) rad under params."""
    points = fiducial_position(model, shaft_angles(model, params, q, came))
    return calibration.points_to_pixels(points)


def residuals(params, model: ArmModel, calibration, q, pixels) -> np.ndarray:
    """Predicted minus measured pixels, flattened: what the least-squares fit drives to zero. pixels (N, 2)
    for offsets and scales; (N, 2, 2), each pose seen coming down then coming up, for the plays too."""
    pixels = np.asarray(pixels, dtype=float)
    if pixels.ndim == 2:
        return (predict_pixels(model, calibration, params, q) - pixels).ravel()
    sides = [predict_pixels(model, calibration, params, q, came) for came in (-1.0, 1.0)]
    return (np.stack(sides, axis=1) - pixels).ravel()


def identity_params(n: int) -> np.ndarray:
    """No error: offsets 0, scales 1."""
    return np.r_[np.zeros(n), np.ones(n)]


def model_params(model: ArmModel) -> np.ndarray:
    """What the host believes of its servos: no offset or scale error (the arm file's servo calibration
    holds them) and the plays its arm calibration measured (none without one)."""
    play = model.arm_calibration.get("play_deg", [0.0] * model.n_joints)
    return np.r_[identity_params(model.n_joints), np.radians(play)]


def pixel_jacobian(model: ArmModel, calibration, q, step: float = 1e-6) -> np.ndarray:
    """(N, 2, 2n) derivative of each pose's pixel by the offsets and scales, at no error (central
    differences)."""
    p0 = identity_params(model.n_joints)
    cols = []
    for k in range(len(p0)):
        dp = np.zeros_like(p0)
        dp[k] = step
        plus, minus = (
            predict_pixels(model, calibration, p0 + dp, q),
            predict_pixels(model, calibration, p0 - dp, q),
        )
        cols.append((plus - minus) / (2 * step))
    return np.stack(cols, axis=-1)


def observability(model: ArmModel, calibration, q, with_lengths: bool = False, step: float = 1e-6):
    """Singular values of the stacked pixel Jacobian (px per unit of each parameter: rad, scale, m) of the
    poses q (N, n), for offsets and scales, and with ``with_lengths`` the link lengths a[2:6] too."""
    J = pixel_jacobian(model, calibration, q, step).reshape(-1, 2 * model.n_joints)
    if with_lengths:
        cols = []
        for row in range(LENGTH_ROWS.start, LENGTH_ROWS.stop):
            a = [model.a.copy(), model.a.copy()]
            a[0][row] += step
            a[1][row] -= step
            unit = identity_params(model.n_joints)
            plus, minus = (predict_pixels(replace(model, a=v), calibration, unit, q) for v in a)
            cols.append(((plus - minus) / (2 * step)).ravel())
        J = np.c_[J, np.array(cols).T]
    return np.linalg.svd(J, compute_uv=False)


def candidate_poses(model: ArmModel, calibration, image_size, count: int = 1500, seed: int = 0):
    """Seeded random commands (M, n) rad, 10 deg inside the limits, whose joints stay POSE_CLEARANCE
    above the table, whose fiducial is 30..220 mm high with no joint (servo) within 45 mm of it
    horizontally and above it, and lands 40 px inside the image."""
    lo, hi = model.joint_limits[:, 0] + np.radians(10), model.joint_limits[:, 1] - np.radians(10)
    q = np.random.default_rng(seed).uniform(lo, hi, (count, model.n_joints))
    joints = joint_frames(model, q)[:, 1:, :3, 3]  # shoulder .. tip origins
    fid = fiducial_position(model, q)
    near = np.linalg.norm(joints[..., :2] - fid[:, None, :2], axis=-1) < OCCLUDER_RADIUS
    covered = np.any(near & (joints[..., 2] > fid[:, None, 2] - 0.01), axis=1)
    low = (fid[:, 2] >= 0.03) & (fid[:, 2] <= MAX_FIDUCIAL_HEIGHT)
    ok = (joints[:, 1:, 2].min(axis=1) >= POSE_CLEARANCE) & low & ~covered
    q, fid = q[ok], fid[ok]
    px = calibration.points_to_pixels(fid)
    inside = np.all((px >= 40) & (px <= np.asarray(image_size, float) - 40), axis=1)
    return q[inside]


def calibration_poses(model: ArmModel, calibration, image_size, n: int = 24, seed: int = 0) -> np.ndarray:
    """n commands (n, joints) rad chosen greedily from ``candidate_poses`` for the most information
    (log det of J^T J, the pixel Jacobian's normal matrix), in an order that keeps every move clear."""
    q = candidate_poses(model, calibration, image_size, seed=seed)
    if len(q) < n:
        raise ArmCalibrationError(
            f"only {len(q)} poses keep the fiducial in view and the arm clear of the table (need {n}): "
            "is the camera looking at the table in front of the arm?"
        )
    J = pixel_jacobian(model, calibration, q)
    info, chosen = 1e-6 * np.eye(J.shape[-1]), []
    for _ in range(n):
        gains = [
            np.linalg.slogdet(info + Jk.T @ Jk)[1] if k not in chosen else -np.inf for k, Jk in enumerate(J)
        ]
        chosen.append(int(np.argmax(gains)))
        info = info + J[chosen[-1]].T @ J[chosen[-1]]
    return travel_order(model, q[chosen])


def travel_order(model: ArmModel, q) -> np.ndarray:
    """The poses ordered nearest-first from home, each move from the one before clear of the table (a pose
    that cannot be reached clear from the last one is reached from home)."""
    left, path, at = list(range(len(q))), [], np.asarray(model.home, float)
    while left:
        k = min(left, key=lambda i: np.abs(q[i] - at).max())
        left.remove(k)
        if clearance(model, at, q[k])[0] < POSE_CLEARANCE:
            path.append(np.asarray(model.home, float))
        path.append(q[k])
        at = q[k]
    return np.array(path)


def fit_joint_errors(model: ArmModel, calibration, q, pixels) -> ArmCalibration:
    """Least-squares offsets and scales from commands q (N, n) rad and fiducial pixels: (N, 2), or
    (N, 2, 2) seen coming down and coming up, and then each joint's play (>= 0) too."""
    q, pixels = np.asarray(q, float), np.asarray(pixels, float)
    n, sides = model.n_joints, pixels.ndim == 3
    if len(q) * 2 < 2 * n + 2:
        raise ArmCalibrationError(f"{len(q)} poses cannot fix {2 * n} unknowns: measure at least {n + 1}")
    start = np.r_[identity_params(n), np.full(n, 0.005)] if sides else identity_params(n)
    low = np.r_[np.full(2 * n, -np.inf), np.zeros(n)] if sides else -np.inf
    args = (model, calibration, q, pixels)
    fit = least_squares(residuals, start, args=args, x_scale=0.1, bounds=(low, np.inf))
    variance = 2 * fit.cost / max(fit.fun.size - len(start), 1)
    sigma = np.sqrt(np.diag(variance * np.linalg.pinv(fit.jac.T @ fit.jac)))
    rms = float(np.sqrt(np.mean(fit.fun**2) * 2))
    mean = pixels.mean(axis=1) if sides else pixels
    result = ArmCalibration(fit.x[:n], fit.x[n : 2 * n], sigma[:n], sigma[n : 2 * n], rms, q, mean)
    if sides:
        result.play, result.play_sigma = fit.x[2 * n :], sigma[2 * n :]
    return result


def calibrated_model(model: ArmModel, result: ArmCalibration, name: str | None = None) -> ArmModel:
    """The arm file's model with each servo's center_us and us_per_rad fitted: the pulse that turned the
    joint to offset + scale * q now means that angle (k' = k / scale, c' = c - direction k' offset)."""
    servos = []
    for s, offset, scale in zip(model.servos, result.offset, result.scale):
        k = s.us_per_rad / scale
        servos.append(
            replace(s, center_us=float(s.center_us - s.direction * k * offset), us_per_rad=float(k))
        )
    found = dict(model.arm_calibration)
    if result.play is not None:
        found["play_deg"] = [float(v) for v in np.degrees(result.play)]
    return replace(model, name=name or model.name, servos=tuple(servos), arm_calibration=found)


def measure_pose(arm, camera, calibration, q, frames: int = 1, settle_s: float = 0.3):
    """The fiducial's pixels (2, 2) at command q (rad), seen coming down and coming up, or None when the
    ball was not seen whole.

    The pose is reached twice, from HYSTERESIS_STEP above and from below on every joint: a servo's
    deadband and gear backlash leave the shaft short of the setpoint on the side it came from, and the
    two sightings' difference shows by how much. Each sighting averages `frames` frames taken settle_s
    after the move."""
    q = np.asarray(q, dtype=float)
    radius = expected_radius_px(calibration, fiducial_position(arm.model, q))
    seen = []
    for side in (1.0, -1.0):
        for target in (q + side * HYSTERESIS_STEP, q):
            arm.move_to(target)
            arm.wait_until_still(15.0)
        arm.sleep(settle_s)
        seen += [detect_fiducial(camera.read(), radius) for _ in range(frames)]
    if any(s is None for s in seen):
        return None
    return np.array([s.center for s in seen]).reshape(2, frames, 2).mean(axis=1)


def calibrate_arm(
    arm, camera, calibration, poses=None, frames: int = 1, max_rms_px: float = MAX_RMS_PX, out="stdout"
) -> ArmCalibration:
    """The procedure: measure the fiducial at each pose (default ``calibration_poses``), fit, check, go
    home. ``out``: where the progress bar goes (a stream, "stdout", or None for none).

    Raises ArmCalibrationError when fewer than 8 poses showed the fiducial or the RMS residual is over
    max_rms_px."""
    t0, model = arm.now(), arm.model
    if poses is None:
        height, width = camera.read().shape[:2]  # the image the ball must stay inside
        poses = calibration_poses(model, calibration, (width, height))
    kept, pixels, skipped = [], [], []
    for k, q in enumerate(poses):
        if out is not None:
            progress_bar(k, len(poses), "arm poses", out)
        if np.allclose(q, model.home):
            arm.move_to(q)
            arm.wait_until_still(15.0)
            continue
        px = measure_pose(arm, camera, calibration, q, frames)
        if px is None:
            skipped.append(k)
        else:
            kept.append(q)
            pixels.append(px)
    if out is not None:
        progress_bar(len(poses), len(poses), "arm poses", out)
    arm.move_to(model.home)
    arm.wait_until_still(15.0)
    return checked_fit(model, calibration, kept, pixels, skipped, max_rms_px, arm.now() - t0)


def checked_fit(model, calibration, q, pixels, skipped, max_rms_px, seconds) -> ArmCalibration:
    """fit_joint_errors, refused (ArmCalibrationError) with fewer than 8 poses or a residual over max."""
    if len(q) < 8:
        raise ArmCalibrationError(
            f"the fiducial was seen whole in only {len(q)} poses (need 8): is the green ball on the pointer, "
            "lit, in view, and nothing green on the table?"
        )
    result = fit_joint_errors(model, calibration, np.array(q), np.array(pixels))
    result.seconds, result.skipped = float(seconds), skipped
    if not result.rms_px <= max_rms_px:
        raise ArmCalibrationError(
            f"the fit leaves {result.rms_px:.2f} px RMS (at most {max_rms_px}): the camera moved, the table "
            "calibration is stale, or the fiducial's offset is wrong. Redo the table calibration (lesson "
            "06), check the ball sits where arpa.fiducial.FIDUCIAL_OFFSET says, then run this again"
        )
    return result
