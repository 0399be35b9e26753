"""FlightLog: one flight's samples in the canonical schema, with its exclusion mask.

A :class:`FlightLog` holds the canonical columns (float64 numpy arrays, see
:mod:`suite.flightlog.schema`), the extras, the metadata, and what the quality checks found:
``flags`` ({reason: mask}), ``gaps`` and ``unit_flags``. ``excluded`` is the union of the
flags of the reasons in ``exclude_reasons`` (all of them by default); ``valid`` is its
complement. Nothing is deleted: tools choose the samples they use through these masks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from suite.flightlog import quality, schema


class FlightLogError(ValueError):
    """A flight log is missing, malformed or lacks a column; the message names file and column."""


@dataclass
class FlightLog:
    columns: dict[str, np.ndarray]
    meta: dict[str, Any]
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    flags: dict[str, np.ndarray] = field(default_factory=dict)
    gaps: list[quality.Gap] = field(default_factory=list)
    unit_flags: list[quality.UnitFlag] = field(default_factory=list)
    exclude_reasons: tuple[str, ...] = quality.REASONS

    # ---- identity and size ----
    @property
    def flight_id(self) -> str:
        return str(self.meta["flight_id"])

    def __len__(self) -> int:
        return int(self.columns["t"].size)

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.columns:
            return self.columns[name]
        if name in self.extras:
            return self.extras[name]
        raise FlightLogError(
            f"flight {self.flight_id!r}: no column {name!r} (has: "
            f"{', '.join([*self.columns, *self.extras])})"
        )

    def stack(self, *names: str) -> np.ndarray:
        """(n, len(names)) array of the named columns."""
        return np.stack([self[n] for n in names], axis=1)

    # ---- grouped views (world frame unless said) ----
    @property
    def position_m(self) -> np.ndarray:
        return self.stack("px", "py", "pz")

    @property
    def quaternion(self) -> np.ndarray:
        """(n, 4) w, x, y, z, body to world."""
        return self.stack("qw", "qx", "qy", "qz")

    @property
    def velocity_m_s(self) -> np.ndarray | None:
        return self.stack("vx", "vy", "vz") if self.has("vx", "vy", "vz") else None

    @property
    def estimate_position_m(self) -> np.ndarray | None:
        return self.stack("ex", "ey", "ez") if self.has("ex", "ey", "ez") else None

    @property
    def estimate_velocity_m_s(self) -> np.ndarray | None:
        return self.stack("evx", "evy", "evz") if self.has("evx", "evy", "evz") else None

    @property
    def estimate_quaternion(self) -> np.ndarray | None:
        names = ("eqw", "eqx", "eqy", "eqz")
        return self.stack(*names) if self.has(*names) else None

    @property
    def input_kind(self) -> str:
        """'rpm' when the log has rotor speeds, else 'pwm' (commands with vbat)."""
        return "rpm" if self.has(*schema.names(schema.RPM)) else "pwm"

    @property
    def rpm(self) -> np.ndarray | None:
        names = schema.names(schema.RPM)
        return self.stack(*names) if self.has(*names) else None

    @property
    def pwm(self) -> np.ndarray | None:
        names = schema.names(schema.PWM)
        return self.stack(*names) if self.has(*names) else None

    # ---- exclusion ----
    @property
    def excluded(self) -> np.ndarray:
        out = np.zeros(len(self), dtype=bool)
        for r in self.exclude_reasons:
            if r in self.flags:
                out |= self.flags[r]
        return out

    @property
    def valid(self) -> np.ndarray:
        return ~self.excluded

    def exclusion_counts(self) -> dict[str, int]:
        """Samples flagged per reason (a sample may have several) and the total excluded."""
        counts = {
            r: int(m.sum()) for r, m in self.flags.items() if r in self.exclude_reasons and m.any()
        }
        counts["total"] = int(self.excluded.sum())
        return counts

    def quality_report(self) -> dict[str, Any]:
        """What the checks found, as plain data (for reports and JSON)."""
        return {
            "flight_id": self.flight_id,
            "samples": len(self),
            "excluded": self.exclusion_counts(),
            "gaps": {
                "count": len(self.gaps),
                "longest_s": max((g.duration_s for g in self.gaps), default=0.0),
            },
            "unit_flags": [str(u) for u in self.unit_flags],
        }

    def check(
        self,
        config: quality.QualityConfig = quality.DEFAULT,
        onboard: Mapping[str, np.ndarray] | None = None,
    ) -> FlightLog:
        """(Re-)run the quality checks; returns self."""
        if self.meta.get("origin") == "simulated":
            # no logging dropouts in a simulator, and its noise-free signals may well run
            # along straight lines (a constant torque ramps the body rates exactly)
            config = dataclasses.replace(config, ramp_min_samples=0)
        self.flags, self.gaps = quality.detect(self.columns, config, onboard=onboard)
        numeric = {
            k: v for k, v in self.extras.items() if np.issubdtype(np.asarray(v).dtype, np.number)
        }
        self.unit_flags = quality.unit_flags({**numeric, **self.columns}, valid=self.valid)
        return self

    def excluding(self, reasons: Iterable[str]) -> FlightLog:
        """The same log with only ``reasons`` counted as exclusions."""
        reasons = tuple(reasons)
        unknown = [r for r in reasons if r not in quality.REASONS]
        if unknown:
            raise FlightLogError(
                f"unknown exclusion reason(s) {unknown}; known: {', '.join(quality.REASONS)}"
            )
        return FlightLog(
            self.columns, self.meta, self.extras, self.flags, self.gaps, self.unit_flags, reasons
        )


def validate_columns(columns: Mapping[str, Any], where: str) -> dict[str, np.ndarray]:
    """Check the canonical columns are present, numeric and consistent; return float64 arrays.

    Raises :class:`FlightLogError` naming ``where`` (the file) and the first column at fault.
    """
    missing = [n for n in schema.names(schema.REQUIRED) if n not in columns]
    if missing:
        raise FlightLogError(
            f"{where}: missing required column(s) {', '.join(repr(m) for m in missing)}"
        )
    have_rpm = [n for n in schema.names(schema.RPM) if n in columns]
    have_pwm = [n for n in schema.names(schema.PWM) if n in columns]
    if len(have_rpm) < 4:
        pwm_group = schema.names(schema.INPUT_GROUPS["pwm"])
        lacking = [n for n in pwm_group if n not in columns]
        if lacking:
            if have_rpm:
                detail = "missing " + ", ".join(
                    repr(n) for n in schema.names(schema.RPM) if n not in columns
                )
            elif have_pwm:
                detail = "missing " + ", ".join(repr(n) for n in lacking)
            else:
                detail = "no 'rpm1'..'rpm4' and no 'pwm1'..'pwm4' with 'vbat'"
            raise FlightLogError(
                f"{where}: input columns incomplete: {detail} (a log needs "
                "rotor speeds rpm1..rpm4, or motor commands pwm1..pwm4 "
                "with vbat)"
            )
    for gname, group in schema.GROUPS.items():
        present = [c.name for c in group if c.name in columns]
        if present and len(present) < len(group):
            lacking = [c.name for c in group if c.name not in columns]
            raise FlightLogError(
                f"{where}: column group {gname} is incomplete: has "
                f"{', '.join(present)} but not {', '.join(lacking)}"
            )
    out: dict[str, np.ndarray] = {}
    n = None
    for name, values in columns.items():
        if name not in schema.COLUMNS:
            continue
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise FlightLogError(f"{where}: column {name!r} is not numeric") from None
        if arr.ndim != 1:
            raise FlightLogError(f"{where}: column {name!r} must be one-dimensional")
        if n is None:
            n = arr.size
        elif arr.size != n:
            raise FlightLogError(f"{where}: column {name!r} has {arr.size} rows, 't' has {n}")
        out[name] = arr
    t = out["t"]
    if t.size < 2:
        raise FlightLogError(f"{where}: needs at least 2 samples, has {t.size}")
    if not np.all(np.isfinite(t)):
        raise FlightLogError(
            f"{where}: column 't' has non-finite values (row "
            f"{int(np.flatnonzero(~np.isfinite(t))[0])})"
        )
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise FlightLogError(
            f"{where}: column 't' must increase; row {int(bad[0]) + 1} "
            f"(t = {t[bad[0] + 1]!r}) is not after row {int(bad[0])} "
            f"(t = {t[bad[0]]!r})"
        )
    return out


def check_vehicle(meta: dict[str, Any], where: str) -> None:
    """Raises FlightLogError naming ``where`` and the field when the metadata's ``vehicle``
    is not an object or its numbers are not numbers.
    """
    veh = meta.get("vehicle")
    if veh is None:
        return
    if not isinstance(veh, dict):
        raise FlightLogError(
            f"{where}: metadata field 'vehicle' must be an object (JSON table), got "
            f"{type(veh).__name__} {veh!r:.40}"
        )
    for key in ("mass_kg", "arm_m"):
        v = veh.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float) or v <= 0):
            raise FlightLogError(
                f"{where}: metadata field 'vehicle.{key}' must be a positive number or null, "
                f"got {v!r:.40}"
            )


def make(
    columns: Mapping[str, Any],
    meta: Mapping[str, Any] | None = None,
    *,
    where: str = "<columns>",
    extras: Mapping[str, Any] | None = None,
    config: quality.QualityConfig = quality.DEFAULT,
    onboard: Mapping[str, np.ndarray] | None = None,
) -> FlightLog:
    """Build a checked FlightLog from canonical columns (and extras); the loaders' last step.

    ``t`` is shifted to start at 0; the shift is kept in ``meta['t0_unix_s']`` when the first
    time looks like Unix time (after 2001), else in ``meta['t_offset_s']``.
    """
    cols = validate_columns(columns, where)
    check_vehicle(dict(meta or {}), where)
    full_meta = schema.default_metadata(str((meta or {}).get("flight_id", where)))
    for k, v in (meta or {}).items():
        if k == "vehicle":
            full_meta["vehicle"].update(v or {})
        else:
            full_meta[k] = v
    t0 = float(cols["t"][0])
    if t0 != 0.0:
        cols["t"] = cols["t"] - t0
        if t0 > 1e9 and full_meta.get("t0_unix_s") is None:
            full_meta["t0_unix_s"] = t0
        elif t0 <= 1e9:
            full_meta["t_offset_s"] = t0
    n = cols["t"].size
    ex: dict[str, np.ndarray] = {}
    for name, values in {
        **{k: v for k, v in columns.items() if k not in schema.COLUMNS},
        **(extras or {}),
    }.items():
        arr = np.asarray(values)
        if arr.shape[:1] != (n,):
            raise FlightLogError(
                f"{where}: extra column {name!r} has {arr.shape[:1]} rows, 't' has {n}"
            )
        ex[name] = arr
    log = FlightLog(cols, full_meta, ex)
    return log.check(config, onboard=onboard)
