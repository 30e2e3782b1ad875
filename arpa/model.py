"""The arm as data: a modified (Craig) D-H table, joint limits, home pose and servo calibration.

Each parameter set is a TOML file. The package ships some in ``arpa/arms/`` (``available_arms()``), read
through ``importlib.resources`` so that they load from any installation; ``load_arm(name)`` reads one by
name, ``load_arm(path)`` reads a student's own file. Lengths are metres and angles radians once loaded (the
files use degrees for readability). A student adds a measured arm by copying ``arpa/arms/arpa2018.toml``
(``python -m arpa arms --copy arpa2018 my_arm.toml``) anywhere, editing it, and passing its path;
``ARPA_ARM`` (a name or a path) makes every lesson use it. An arm name is 1 to 40 letters, digits, ``_`` or
``-``: nothing else ever becomes part of a file name.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

import numpy as np

from arpa.bounds import in_range
from arpa.motion_limits import DEFAULT_ACCEL_DEG_S2, parse_motion

DEFAULT_ARM = "arpa2018"
ARM_NAME = re.compile(r"[A-Za-z0-9_-]{1,40}")
ARM_NAME_RULE = "1 to 40 letters, digits, '_' or '-'"
N_JOINTS = 5


class ArmFileError(ValueError):
    """A parameter file is missing, unreadable or malformed."""


@dataclass(frozen=True)
class Servo:
    """Hobby-servo calibration of one joint: pulse width (us) = center_us + direction * us_per_rad * q."""

    pin: int
    center_us: float
    us_per_rad: float
    direction: int
    speed_deg_s: float
    model: str = ""

    def to_us(self, q):
        """Joint angle(s) in radians -> pulse width(s) in microseconds (float)."""
        return self.center_us + self.direction * self.us_per_rad * np.asarray(q, dtype=float)

    def to_rad(self, us):
        """Pulse width(s) in microseconds -> joint angle(s) in radians."""
        return (np.asarray(us, dtype=float) - self.center_us) / (self.direction * self.us_per_rad)

    @property
    def speed_us_s(self) -> float:
        """Default speed limit in microseconds of pulse width per second."""
        return math.radians(self.speed_deg_s) * self.us_per_rad


@dataclass(frozen=True)
class ArmModel:
    """One parameter set. D-H arrays have 6 rows: the five joints, then the fixed tool (pointer tip).

    Row i gives T_{i-1,i} = Rx(alpha[i]) Tx(a[i]) Rz(q_i + theta_offset[i]) Tz(d[i]) (q = 0 for the tool).
    """

    name: str
    description: str
    joint_names: tuple[str, ...]
    alpha: np.ndarray  # (6,) rad
    a: np.ndarray  # (6,) m
    d: np.ndarray  # (6,) m
    theta_offset: np.ndarray  # (6,) rad
    joint_limits: np.ndarray  # (n, 2) rad, [lower, upper]
    home: np.ndarray  # (n,) rad
    servos: tuple[Servo, ...]
    body: dict = field(default_factory=dict)
    # (n, 2) pulses (us) each servo follows, [min, max] (arpa.servo_range); the joint limits lie inside
    servo_range_us: np.ndarray = field(default_factory=lambda: np.tile([500.0, 2500.0], (N_JOINTS, 1)))
    servo_datasheets: dict = field(default_factory=dict)  # ServoSpec by servo model (arpa.servo_datasheet)
    arm_calibration: dict = field(
        default_factory=dict
    )  # what the camera fit measured (arpa.arm_calibration_file)
    source: Traversable | None = None  # the file it was read from (a Path, or a file inside the package)
    accel_deg_s2: tuple[float, ...] = (DEFAULT_ACCEL_DEG_S2,) * N_JOINTS  # [motion] (arpa.motion_limits)

    @property
    def n_joints(self) -> int:
        """Number of joints (the tool row of the D-H table is not a joint)."""
        return len(self.joint_names)

    @cached_property
    def planar(self):
        """This arm as a base yaw plus a planar chain (``arpa.ik.planar.PlanarArm``), or None when its joints
        are not a yaw followed by parallel pitch joints (``arpa.ik.planar.why_not_planar`` says why)."""
        from arpa.ik.planar import PlanarArm  # here, not at the top: arpa.ik imports this module

        return PlanarArm.of(self)

    @cached_property
    def pose_sample(self) -> tuple[np.ndarray, np.ndarray]:
        """256 seeded in-limit configurations (rad) and their tip positions (m, base frame): the numerical
        IK's first starts are those whose tips lie nearest its target."""
        from arpa.kinematics import tip_position  # here, not at the top: arpa.kinematics imports this module

        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        q = np.random.default_rng(12345).uniform(lo, hi, (256, self.n_joints))
        return q, tip_position(self, q)

    @property
    def reach(self) -> float:
        """Sum of the link lengths from the shoulder axis to the tip, in metres."""
        return float(np.sum(self.a[2:]))

    @cached_property
    def dh_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C0, Cc, Cs), each (n + 1, 4, 4): T_{i-1,i} = C0 + cos(theta_i) Cc + sin(theta_i) Cs for
        Rx(alpha) Tx(a) Rz(theta) Tz(d), row i of the D-H table. Computed once per model."""
        ca, sa = np.cos(self.alpha), np.sin(self.alpha)
        const, cos_part, sin_part = (np.zeros((len(self.alpha), 4, 4)) for _ in range(3))
        const[:, 0, 3] = self.a
        const[:, 1, 2], const[:, 1, 3] = -sa, -sa * self.d
        const[:, 2, 2], const[:, 2, 3] = ca, ca * self.d
        const[:, 3, 3] = 1.0
        cos_part[:, 0, 0], cos_part[:, 1, 1], cos_part[:, 2, 1] = 1.0, ca, sa
        sin_part[:, 0, 1], sin_part[:, 1, 0], sin_part[:, 2, 0] = -1.0, ca, sa
        return const, cos_part, sin_part

    def pulse_limits_us(self) -> np.ndarray:
        """(n, 2) pulse-width limits in microseconds, [low, high], from the joint limits."""
        ends = np.array([s.to_us(lim) for s, lim in zip(self.servos, self.joint_limits)])
        return np.sort(ends, axis=1)

    def within_limits(self, q, tol: float = 1e-12) -> np.ndarray:
        """True where every joint of q (..., n) lies inside its limits (with a tolerance in radians)."""
        q = np.asarray(q, dtype=float)
        lo, hi = self.joint_limits[:, 0] - tol, self.joint_limits[:, 1] + tol
        if q.ndim == 0 or q.shape[-1] != len(lo):
            raise ValueError(
                f"q must have {len(lo)} joint angles (radians) in its last axis, got shape {q.shape}"
            )
        ok = (q[..., 0] >= lo[0]) & (q[..., 0] <= hi[0])
        for j in range(1, q.shape[-1]):  # joint by joint: numpy is slow at reducing a short last axis
            ok &= (q[..., j] >= lo[j]) & (q[..., j] <= hi[j])
        return ok


def check_arm_name(name) -> str:
    """Return name if it is an arm name (ARM_NAME_RULE), else raise ArmFileError."""
    if not (isinstance(name, str) and ARM_NAME.fullmatch(name)):
        raise ArmFileError(f"{name!r} is not an arm name: use {ARM_NAME_RULE} (e.g. my_arm)")
    return name


def shipped_arm_files() -> dict[str, Traversable]:
    """The parameter files shipped in the package (``arpa/arms/<name>.toml``), by arm name."""
    folder = resources.files("arpa") / "arms"
    return {f.name.removesuffix(".toml"): f for f in folder.iterdir() if f.name.endswith(".toml")}


def available_arms() -> list[str]:
    """Names of the parameter sets shipped in the package, sorted."""
    return sorted(shipped_arm_files())


def arm_file(name_or_path: str | os.PathLike) -> Traversable:
    """The file of an arm: a shipped arm's name, or a path (os.PathLike, or a string ending in .toml).

    Raises ArmFileError for an unknown name or a string that is neither a name nor a .toml path.
    """
    if isinstance(name_or_path, os.PathLike) or str(name_or_path).endswith(".toml"):
        return Path(name_or_path).expanduser()
    try:
        name = check_arm_name(name_or_path)
    except ArmFileError:
        raise ArmFileError(
            f"{name_or_path!r} is neither an arm name ({ARM_NAME_RULE}) nor a path to a .toml file. "
            f"Shipped arms: {', '.join(available_arms())}"
        ) from None
    shipped = shipped_arm_files()
    if name not in shipped:
        raise ArmFileError(
            f"unknown arm {name!r}. Shipped arms: {', '.join(sorted(shipped))}; for your own arm give the "
            "path to its .toml file"
        )
    return shipped[name]


def load_arm(name: str | os.PathLike | None = None) -> ArmModel:
    """Load a parameter set by name (a shipped arm) or by path to a TOML file.

    With no name, ``$ARPA_ARM`` (a name or a path) or ``"arpa2018"``.
    """
    if name is None:
        name = os.environ.get("ARPA_ARM") or DEFAULT_ARM
    source = arm_file(name)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise ArmFileError(f"cannot read the arm file {source}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ArmFileError(f"{source}: not a UTF-8 text file ({exc.reason})") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ArmFileError(f"{source}: not valid TOML ({exc})") from exc
    return parse_arm(data, source=source)


ARM_RANGES = {  # field of an arm file: (lowest, highest, whole number?) in the file's units
    "alpha": (-360.0, 360.0, False),
    "theta_offset": (-360.0, 360.0, False),  # degrees
    "a": (-2.0, 2.0, False),
    "d": (-2.0, 2.0, False),  # metres
    "limits_deg": (-360.0, 360.0, False),
    "home_deg": (-360.0, 360.0, False),
    "pin": (0, 69, True),
    "direction": (-1, 1, True),  # a Mega pin; +1 or -1
    "center_us": (400.0, 2600.0, False),
    "us_per_rad": (1.0, 5000.0, False),
    "speed_deg_s": (1.0, 1500.0, False),  # the fastest hobby servos: about 0.04 s per 60 deg
}


def _number(table: dict, key: str, where: str, field: str | None = None) -> float:
    """table[key] as a float, if it is a finite number in ARM_RANGES[field or key]; else ArmFileError."""
    if key not in table:
        raise ArmFileError(f"{where}: missing '{key}'")
    value, (lo, hi, whole) = table[key], ARM_RANGES[field or key]
    if not in_range(value, lo, hi, whole):
        what = "a whole number" if whole else "a finite number"
        raise ArmFileError(f"{where}: '{field or key}' must be {what} in {lo}..{hi}, got {value!r}")
    return float(value)


def _arm_name(data: dict, source: Traversable | None, where: str) -> str:
    """The file's ``name``, else its file name without .toml; checked by check_arm_name."""
    name = data.get("name", source.name.removesuffix(".toml") if source else "arm")
    try:
        return check_arm_name(name)
    except ArmFileError as exc:
        raise ArmFileError(f'{where}: {exc}; set it with a line name = "my_arm" at the top') from None


def parse_arm(data: dict, source: Traversable | None = None) -> ArmModel:
    """Build an ArmModel from the parsed contents of a parameter file, checking every field."""
    from arpa.arm_calibration_file import parse_arm_calibration  # their own modules: the sections
    from arpa.servo_datasheet import parse_servo_datasheets

    where = str(source or "arm data")
    joints = data.get("joints")
    if not isinstance(joints, list) or len(joints) != N_JOINTS:
        got = len(joints) if isinstance(joints, list) else "none"
        raise ArmFileError(f"{where}: needs exactly {N_JOINTS} [[joints]] tables, got {got}")
    tool = data.get("tool")
    if not isinstance(tool, dict):
        raise ArmFileError(f"{where}: missing the [tool] table (the pointer tip's D-H row)")
    rows, limits, servos, names = [], [], [], []
    for i, joint in enumerate(joints):
        w = f"{where}: joint {i + 1}"
        rows.append([_number(joint, k, w) for k in ("alpha", "a", "d", "theta_offset")])
        lim = joint.get("limits_deg")
        if not (isinstance(lim, list) and len(lim) == 2):
            raise ArmFileError(f"{w}: 'limits_deg' must be [lower, upper] in degrees")
        lo, hi = (_number({"v": v}, "v", f"{w} limits_deg", "limits_deg") for v in lim)
        if not lo < hi:
            raise ArmFileError(f"{w}: lower limit {lo} must be below upper limit {hi}")
        limits.append([math.radians(lo), math.radians(hi)])
        s = joint.get("servo")
        if not isinstance(s, dict):
            raise ArmFileError(f"{w}: missing its 'servo' table")
        direction = int(_number(s, "direction", f"{w} servo"))
        if direction not in (1, -1):
            raise ArmFileError(f"{w} servo: 'direction' must be 1 or -1, got {direction}")
        servo = Servo(
            pin=int(_number(s, "pin", f"{w} servo")),
            center_us=_number(s, "center_us", f"{w} servo"),
            us_per_rad=_number(s, "us_per_rad", f"{w} servo"),
            direction=direction,
            speed_deg_s=_number(s, "speed_deg_s", f"{w} servo"),
            model=str(s.get("model", "")),
        )
        servos.append(servo)
        names.append(str(joint.get("name", f"joint{i + 1}")))
    rows.append([_number(tool, k, f"{where}: tool") for k in ("alpha", "a", "d", "theta_offset")])
    dh = np.array(rows)
    home_deg = data.get("home_deg", [0.0] * N_JOINTS)
    if not (isinstance(home_deg, list) and len(home_deg) == N_JOINTS):
        raise ArmFileError(f"{where}: 'home_deg' must list {N_JOINTS} angles")
    home = np.radians([_number({"v": v}, "v", f"{where}: home_deg", "home_deg") for v in home_deg])
    joint_limits = np.array(limits)
    from arpa.servo_range import parse_servo_range  # here, not at the top: arpa.servo_range imports this

    servo_range = parse_servo_range(data.get("servo_range"), servos, joint_limits, names, where)
    if not np.all((home >= joint_limits[:, 0]) & (home <= joint_limits[:, 1])):
        raise ArmFileError(f"{where}: the home pose lies outside the joint limits")
    return ArmModel(
        name=_arm_name(data, source, where),
        description=str(data.get("description", "")),
        joint_names=tuple(names),
        alpha=np.radians(dh[:, 0]),
        a=dh[:, 1],
        d=dh[:, 2],
        theta_offset=np.radians(dh[:, 3]),
        joint_limits=joint_limits,
        home=home,
        servos=tuple(servos),
        servo_range_us=servo_range,
        body=dict(data.get("body", {})),
        servo_datasheets=parse_servo_datasheets(data.get("servo_datasheet", {}), where),
        arm_calibration=parse_arm_calibration(data, N_JOINTS, where),
        source=source,
        accel_deg_s2=parse_motion(data.get("motion"), N_JOINTS, where, ArmFileError),
    )


def check_joint_vector(q, name: str = "q") -> np.ndarray:
    """Return q as a float array of shape (..., 5), or raise ValueError saying what is wrong."""
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numbers (radians), got {q!r}") from exc
    if arr.ndim == 0 or arr.shape[-1] != N_JOINTS:
        raise ValueError(
            f"{name} must have {N_JOINTS} joint angles (radians) in its last axis, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values: {arr}")
    return arr
