"""The arm calibration in an arm file: a copy of the file named for the unit, its servos' center_us and
us_per_rad fitted, and an ``[arm_calibration]`` section with what the fit measured.

The section (checked by ``parse_arm_calibration``, which ``arpa.model.parse_arm`` calls)::

    [arm_calibration]
    date = "2026-12-14T20:41:00Z"   # when the fit was made (UTC)
    rms_px = 0.23                    # RMS pixel residual of the fit
    poses = 24                       # poses measured
    arm_clock_s = 28.6               # the arm's clock the procedure took
    offset_deg = [..]                # per joint, the centre offset found (already in center_us)
    offset_sigma_deg = [..]          # its 1-sigma uncertainty
    scale = [..]                     # per joint, the scale found (already in us_per_rad)
    scale_sigma = [..]
    play_deg = [..]                  # per joint, the play found (optional; the planner adds it, arpa.sag)
    play_sigma_deg = [..]

The copy is written by editing the original's text (comments and layout kept), then read back: a copy
whose servos are not the fitted ones is refused and removed.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np

from arpa.bounds import in_range
from arpa.model import ArmFileError, ArmModel, check_arm_name, load_arm
from arpa.paths import data_dir, write_atomically
from arpa.servo_range import clipped_limits_deg, with_limits_deg

SECTION = "arm_calibration"
LISTS = {
    "offset_deg": (-45.0, 45.0),
    "offset_sigma_deg": (0.0, 45.0),
    "scale": (0.5, 2.0),
    "scale_sigma": (0.0, 1.0),
}
OPTIONAL_LISTS = {"play_deg": (0.0, 10.0), "play_sigma_deg": (0.0, 45.0)}  # older files have none
NUMBERS = {"rms_px": (0.0, 1000.0), "poses": (1, 10000), "arm_clock_s": (0.0, 1e5)}


def parse_arm_calibration(data: dict, n_joints: int, where: str) -> dict:
    """The checked ``[arm_calibration]`` table of an arm file ({} when there is none); ArmFileError
    naming the field that is missing or out of range."""
    table = data.get(SECTION)
    if table is None:
        return {}
    w = f"{where}: [{SECTION}]"
    if not isinstance(table, dict):
        raise ArmFileError(f"{w} must be a table")
    if not isinstance(table.get("date"), str):
        raise ArmFileError(f"{w}: 'date' must be a string (UTC time of the fit)")
    out = {"date": table["date"]}
    for key, (lo, hi) in NUMBERS.items():
        out[key] = _checked(table.get(key), lo, hi, f"{w}: '{key}'")
    for key, (lo, hi) in [*LISTS.items(), *OPTIONAL_LISTS.items()]:
        values = table.get(key)
        if key in OPTIONAL_LISTS and values is None:
            continue
        if not (isinstance(values, list) and len(values) == n_joints):
            raise ArmFileError(f"{w}: '{key}' must list {n_joints} numbers, got {values!r}")
        out[key] = [_checked(v, lo, hi, f"{w}: '{key}'") for v in values]
    return out


def _checked(value, lo: float, hi: float, what: str) -> float:
    if not in_range(value, lo, hi):
        raise ArmFileError(f"{what} must be a finite number in {lo}..{hi}, got {value!r}")
    return float(value)


def section_text(result, now: float | None = None) -> str:
    """The ``[arm_calibration]`` section of a fit (``arpa.arm_calibration.ArmCalibration``) as TOML."""
    date = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(now))
    values = {
        "offset_deg": np.degrees(result.offset),
        "offset_sigma_deg": np.degrees(result.offset_sigma),
        "scale": result.scale,
        "scale_sigma": result.scale_sigma,
    }
    if result.play is not None:
        values.update(play_deg=np.degrees(result.play), play_sigma_deg=np.degrees(result.play_sigma))
    lines = [f"\n[{SECTION}]", f'date = "{date}"', f"rms_px = {result.rms_px:.4f}"]
    lines += [f"poses = {len(result.q)}", f"arm_clock_s = {result.seconds:.2f}"]
    lines += [f"{k} = [{', '.join(f'{float(x):.6f}' for x in v)}]" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def calibrated_text(text: str, model: ArmModel, name: str, section: str) -> str:
    """The arm file's `text` with its name, each joint's servo center_us / us_per_rad (from `model`), its
    limits_deg narrowed to the servo's pulse range where the new calibration maps them past it, and
    the calibration section replaced; ArmFileError when a field cannot be found where expected."""
    text = re.sub(rf"(?ms)^\[{SECTION}\].*?(?=^\[|\Z)", "", text).rstrip() + "\n"
    # the new calibration maps the joint limits to other pulses: keep them inside the servo's range
    text = with_limits_deg(text, clipped_limits_deg(model, model.servo_range_us))
    head, *blocks = re.split(r"(?m)^(?=\[\[joints\]\])", text)
    head, count = re.subn(r'(?m)^name\s*=\s*"[^"]*"', f'name = "{name}"', head, count=1)
    if count == 0:
        head = f'name = "{name}"\n' + head
    if len(blocks) != model.n_joints:
        raise ArmFileError(
            f"found {len(blocks)} [[joints]] tables in the arm file, expected {model.n_joints}"
        )
    for k, servo in enumerate(model.servos):
        for key, value in (("center_us", servo.center_us), ("us_per_rad", servo.us_per_rad)):
            blocks[k], count = re.subn(
                rf"\b{key}\s*=\s*[-+0-9.eE]+", f"{key} = {value:.4f}", blocks[k], count=1
            )
            if count != 1:
                raise ArmFileError(f"joint {k + 1}: no '{key} = <number>' in the arm file to update")
    return head + "".join(blocks).rstrip() + "\n" + section


def write_unit_arm_file(model: ArmModel, calibrated: ArmModel, result, unit: str, path=None) -> Path:
    """Write the copy of `model`'s arm file for `unit` with `calibrated`'s servos and the fit's section;
    default path ``<data folder>/arms/<arm>_<unit>.toml``. Returns the path; the file is read back and
    refused (ArmFileError, file removed) if its servos are not the calibrated ones."""
    if model.source is None:
        raise ArmFileError(f"arm {model.name!r} was not read from a file: there is no file to copy")
    name = check_arm_name(f"{model.name}_{unit}"[:40])
    path = data_dir() / "arms" / f"{name}.toml" if path is None else Path(path)
    text = calibrated_text(model.source.read_text(encoding="utf-8"), calibrated, name, section_text(result))
    write_atomically(path, text)
    back = load_arm(path)
    for mine, theirs in zip(calibrated.servos, back.servos):
        if not (
            math.isclose(mine.center_us, theirs.center_us, abs_tol=1e-3)
            and math.isclose(mine.us_per_rad, theirs.us_per_rad, abs_tol=1e-3)
        ):
            path.unlink()
            raise ArmFileError(f"{path}: the servos read back are not the fitted ones; nothing kept")
    return path


def calibrate_unit(twin, camera, table, unit: str, out="stdout"):
    """Calibrate the twin's arm with its camera (``arpa.arm_calibration.calibrate_arm``), write the unit's
    arm file (``write_unit_arm_file``, default path) and drive the twin through it from now on: its commands
    become the new file's pulses and its limits the new file's (as a real arm's firmware would be configured
    from it), while the servos, and so the twin's servo model, stay what they are. (fit, path)."""
    from arpa.arm_calibration import calibrate_arm, calibrated_model  # it imports arpa.model, as we do

    fit = calibrate_arm(twin, camera, table, out=out)
    path = write_unit_arm_file(twin.model, calibrated_model(twin.model, fit), fit, unit)
    twin.model = load_arm(path)
    return fit, path
