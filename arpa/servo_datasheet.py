"""Servo datasheets in an arm file: the ``[servo_datasheet."<model>"]`` tables the servo model reads.

One table per servo model named by the joints' ``servo.model``, with the figures as datasheets print them
at the supply voltage the servo runs on in that arm (converted to SI on load):

    supply_v             volts the figures below hold at
    stall_torque_kgf_cm  stall torque (kgf cm; 1 kgf cm = 0.0980665 N m)
    no_load_s_per_60deg  no-load speed as seconds per 60 degrees
    band_deg             proportional band: the position error (deg) at which the drive is at full torque;
                         not a datasheet figure (2-5 deg is usual); it sets the stiffness and the lag
    source               where the figures come from (text)

``parse_servo_datasheets`` checks every field (``ArmFileError`` naming it) and returns ``ServoSpec``s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from arpa.bounds import in_range
from arpa.model import ArmFileError

KGF_CM = 0.0980665  # N m
DATASHEET_RANGES = {  # field: (lowest, highest) in the file's units
    "supply_v": (3.0, 12.0),
    "stall_torque_kgf_cm": (0.1, 200.0),
    "no_load_s_per_60deg": (0.02, 2.0),
    "band_deg": (0.1, 30.0),
}


@dataclass(frozen=True)
class ServoSpec:
    """One servo model's figures in SI: stall torque (N m), no-load speed (rad/s), proportional band (rad).

    The drive's torque grows linearly with the position error up to the stall torque at the band's edge;
    at a duty u in -1..1 the motor runs on the line omega = no_load_speed * (u - load / stall_torque)."""

    model: str
    supply_v: float
    stall_torque_nm: float
    no_load_speed_rad_s: float
    band_rad: float
    source: str

    @property
    def stiffness_nm_per_rad(self) -> float:
        """Holding stiffness k = stall torque / band: a static load tau sags the shaft by tau / k."""
        return self.stall_torque_nm / self.band_rad

    @property
    def lag_s(self) -> float:
        """Time constant (s) of the first-order lag inside the band: band / no-load speed."""
        return self.band_rad / self.no_load_speed_rad_s


def parse_servo_datasheets(tables, where: str) -> dict[str, ServoSpec]:
    """The ``servo_datasheet`` tables of an arm file (a dict by servo model) as ServoSpecs by model."""
    if not isinstance(tables, dict):
        raise ArmFileError(f"{where}: 'servo_datasheet' must be tables [servo_datasheet.\"<model>\"]")
    specs = {}
    for model, table in tables.items():
        w = f'{where}: [servo_datasheet."{model}"]'
        if not isinstance(table, dict):
            raise ArmFileError(f"{w} must be a table of {', '.join(DATASHEET_RANGES)} and source")
        values = {key: _figure(table, key, w) for key in DATASHEET_RANGES}
        source = table.get("source")
        if not (isinstance(source, str) and source.strip()):
            raise ArmFileError(f"{w}: 'source' must say where the figures come from (text)")
        specs[model] = ServoSpec(
            model=model,
            supply_v=values["supply_v"],
            stall_torque_nm=values["stall_torque_kgf_cm"] * KGF_CM,
            no_load_speed_rad_s=(math.pi / 3) / values["no_load_s_per_60deg"],
            band_rad=math.radians(values["band_deg"]),
            source=source,
        )
    return specs


def _figure(table: dict, key: str, where: str) -> float:
    """table[key] as a float if it is a finite number in DATASHEET_RANGES[key]; else ArmFileError."""
    lo, hi = DATASHEET_RANGES[key]
    value = table.get(key)
    if not in_range(value, lo, hi):
        raise ArmFileError(f"{where}: '{key}' must be a finite number in {lo}..{hi}, got {value!r}")
    return float(value)
