"""Importer for the Bitcraze (2021) Crazyflie 2.1 load-cell data (IMRCLab/crazyflie-system-id).

Each row is one load-cell sample with all four motors at the same PWM command while the
battery drains. These are not flights, so they are not a :class:`FlightLog`: :func:`read`
returns a :class:`ThrustStandData` with SI columns. ``weight[g]`` is the total thrust of the
four motors in grams-force, converted with standard gravity (9.80665 m/s^2).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suite.flightlog.log import FlightLogError

G0_M_S2 = 9.80665  # standard gravity: grams-force to newtons
COLUMNS = ("weight[g]", "pwm", "vbat[V]", "rpm1", "rpm2", "rpm3", "rpm4", "v[V]", "i[A]", "p[W]")


@dataclass
class ThrustStandData:
    """One thrust-stand recording (arrays of equal length, one entry per sample)."""

    name: str
    source: str
    thrust_n: np.ndarray  # total of the four rotors (N)
    pwm: np.ndarray  # common motor command, 0-65535
    vbat_v: np.ndarray  # battery voltage as the Crazyflie measures it (V)
    rpm: np.ndarray  # (n, 4) rotor speeds (rev/min)
    supply_v: np.ndarray  # at the measurement deck (V)
    current_a: np.ndarray
    power_w: np.ndarray
    flags: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.pwm.size)

    @property
    def valid(self) -> np.ndarray:
        out = np.ones(len(self), dtype=bool)
        for m in self.flags.values():
            out &= ~m
        return out

    @property
    def spinning(self) -> np.ndarray:
        """Samples with every rotor turning (the thrust map is fitted on these)."""
        return self.valid & (self.pwm > 0) & (self.rpm > 0).all(axis=1)

    def exclusion_counts(self) -> dict[str, int]:
        out = {k: int(v.sum()) for k, v in self.flags.items() if v.any()}
        out["total"] = int((~self.valid).sum())
        return out


def read(path: str | Path) -> ThrustStandData:
    """Read one Bitcraze thrust-stand CSV; every column of :data:`COLUMNS` is required."""
    path = Path(path)
    if not path.exists():
        raise FlightLogError(f"{path}: no such thrust-stand file")
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise FlightLogError(f"{path}: cannot read: {e}") from None
    if not rows:
        raise FlightLogError(f"{path}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise FlightLogError(f"{path}: missing column(s) {', '.join(repr(m) for m in missing)}")
    idx = {c: header.index(c) for c in COLUMNS}
    data = {c: [] for c in COLUMNS}
    for lineno, r in enumerate(rows[1:], 2):
        if not r or not any(x.strip() for x in r):
            continue
        for c, j in idx.items():
            try:
                data[c].append(float(r[j]))
            except (ValueError, IndexError):
                raise FlightLogError(
                    f"{path}: row {lineno}, column {c!r}: "
                    f"{r[j] if j < len(r) else '(missing)'!r} is not a "
                    "number"
                ) from None
    a = {c: np.asarray(v, dtype=float) for c, v in data.items()}
    out = ThrustStandData(
        name=path.stem,
        source=str(path),
        thrust_n=a["weight[g]"] * 1e-3 * G0_M_S2,
        pwm=a["pwm"],
        vbat_v=a["vbat[V]"],
        rpm=np.stack([a[f"rpm{i}"] for i in range(1, 5)], axis=1),
        supply_v=a["v[V]"],
        current_a=a["i[A]"],
        power_w=a["p[W]"],
    )
    finite = np.isfinite(np.column_stack([out.thrust_n, out.pwm, out.vbat_v, out.rpm]))
    out.flags = {
        "nonfinite": ~finite.all(axis=1),
        "pwm_out_of_range": (out.pwm < 0) | (out.pwm > 65535),
        "vbat_out_of_range": (out.vbat_v < 2.5) | (out.vbat_v > 4.5),
    }
    return out


def read_folder(folder: str | Path) -> list[ThrustStandData]:
    folder = Path(folder)
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise FlightLogError(f"{folder}: no thrust-stand CSV files in this folder")
    return [read(p) for p in files]
