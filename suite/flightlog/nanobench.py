"""Importer for the NanoBench real Crazyflie 2.1 flights (Ullah & Baca, arXiv:2603.09908).

Each flight is ``<name>.parquet`` (Vicon truth and the onboard log on one 100 Hz grid) with
``<name>_metadata.yaml`` beside it. :func:`read` maps it onto the canonical schema:

=========================================  ===============================================
NanoBench column                           canonical
=========================================  ===============================================
``t`` (Unix s)                             ``t`` (from 0; the start in ``meta.t0_unix_s``)
``px, py, pz`` (Vicon, m)                  ``px, py, pz``
``qx, qy, qz, qw`` (Vicon, scalar last)    ``qw, qx, qy, qz``
``vx, vy, vz`` (Vicon, m/s)                ``vx, vy, vz``
``imu_acc_x..z`` (g)                       ``acc_x..acc_z`` (m/s^2, times 9.81)
``imu_gyro_x..z`` (rad/s)                  ``wx, wy, wz``
``motor_motor_m1..m4`` (0-65535)           ``pwm1..pwm4`` (M1..M4)
``pwr_pm_vbat`` (V)                        ``vbat``
``est_stateEstimate_x, _y, _z`` (EKF, m)   ``ex, ey, ez``
``est_stateEstimate_vx, _vy, _vz`` (m/s)   ``evx, evy, evz``
``att_stateEstimate_qx..qw``               ``eqw, eqx, eqy, eqz``
``sp_ctrltarget_x, _y, _z`` (m)            ``spx, spy, spz``
=========================================  ===============================================

Every other column is kept as an extra under its own name, and the EKF Euler angles are added
converted: ``eroll, epitch, eyaw`` (rad; the firmware logs degrees and its legacy pitch sign,
so ``epitch = -radians(att_stateEstimate_pitch)``, which matches Vicon's ``pitch``). The
Vicon Euler angles ``roll, pitch, yaw`` are radians (the upstream README says degrees; the
values are not) and stay extras.

The importer changes no sample: corrupt samples stay in and are flagged by the quality
checks (:mod:`suite.flightlog.quality`), for example the extrapolated tails of
``B2_circle_medium_rep3`` or ``B6_linear_ramp_rep4`` where PWM runs past 65535 (or below 0)
and the EKF drifts metres away from Vicon.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from suite.flightlog import quality
from suite.flightlog.files import parquet_table
from suite.flightlog.log import FlightLog, FlightLogError, make

#: Standard gravity used by the Crazyflie firmware to scale the accelerometer
#: (crazyflie-firmware, src/modules/interface/physicalConstants.h: GRAVITY_MAGNITUDE 9.81).
G_M_S2 = 9.81

#: Marker height of Vicon's origin above the floor when the drone sits on the floor (m),
#: measured in these files: pz is 0.052-0.063 m at rest before take-off.
FLOOR_MARKER_HEIGHT_M = 0.054

PARAMS = "cf2x_pybullet"  # the parameter set describing the airframe (Crazyflie 2.x)

RENAME = {
    "px": "px",
    "py": "py",
    "pz": "pz",
    "qw": "qw",
    "qx": "qx",
    "qy": "qy",
    "qz": "qz",
    "vx": "vx",
    "vy": "vy",
    "vz": "vz",
    "imu_gyro_x": "wx",
    "imu_gyro_y": "wy",
    "imu_gyro_z": "wz",
    "motor_motor_m1": "pwm1",
    "motor_motor_m2": "pwm2",
    "motor_motor_m3": "pwm3",
    "motor_motor_m4": "pwm4",
    "pwr_pm_vbat": "vbat",
    "est_stateEstimate_x": "ex",
    "est_stateEstimate_y": "ey",
    "est_stateEstimate_z": "ez",
    "est_stateEstimate_vx": "evx",
    "est_stateEstimate_vy": "evy",
    "est_stateEstimate_vz": "evz",
    "att_stateEstimate_qw": "eqw",
    "att_stateEstimate_qx": "eqx",
    "att_stateEstimate_qy": "eqy",
    "att_stateEstimate_qz": "eqz",
    "sp_ctrltarget_x": "spx",
    "sp_ctrltarget_y": "spy",
    "sp_ctrltarget_z": "spz",
}
ACCEL_G = {"imu_acc_x": "acc_x", "imu_acc_y": "acc_y", "imu_acc_z": "acc_z"}
REQUIRED_SOURCE = (
    "t",
    "px",
    "py",
    "pz",
    "qx",
    "qy",
    "qz",
    "qw",
    "motor_motor_m1",
    "motor_motor_m2",
    "motor_motor_m3",
    "motor_motor_m4",
    "pwr_pm_vbat",
)


def is_nanobench(column_names) -> bool:
    """Whether a table's columns look like a NanoBench flight."""
    return "motor_motor_m1" in column_names and "est_stateEstimate_x" in column_names


def metadata_path(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.stem + "_metadata.yaml")


_LINE = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z0-9_]+):(?: (?P<value>.*))?$")
_ITEM = re.compile(r"^(?P<indent> *)- (?P<value>.*)$")


def parse_metadata(text: str, where: str = "<metadata>") -> dict[str, Any]:
    """Parse the small YAML subset of NanoBench's metadata files.

    Nested maps of scalars, and lists of scalars written one ``- item`` per line.
    """
    root: dict[str, Any] = {}
    stack: list[tuple[int, dict[str, Any]]] = [(-1, root)]
    last: tuple[dict[str, Any], str] | None = None  # the last key opened with no value
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        item = _ITEM.match(line.rstrip())
        if item is not None:
            if last is None:
                raise FlightLogError(f"{where}: line {lineno}: a list item outside a list")
            parent, key = last
            if not isinstance(parent[key], list):
                if parent[key]:  # already a map
                    raise FlightLogError(f"{where}: line {lineno}: a list item inside a map")
                parent[key] = []
                stack.pop()  # the placeholder map pushed for this key
            parent[key].append(_scalar(item["value"]))
            continue
        m = _LINE.match(line.rstrip())
        if m is None:
            raise FlightLogError(f"{where}: line {lineno}: not a 'key: value' line: {line!r}")
        indent = len(m["indent"])
        while indent <= stack[-1][0]:
            stack.pop()
        parent = stack[-1][1]
        value = m["value"]
        if value is None or value == "":
            child: dict[str, Any] = {}
            parent[m["key"]] = child
            stack.append((indent, child))
            last = (parent, m["key"])
        else:
            parent[m["key"]] = _scalar(value)
            last = None
    return root


def _scalar(text: str) -> Any:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    if text in ("true", "false"):
        return text == "true"
    if text in ("null", "~"):
        return None
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def _vehicle(params_name: str) -> dict[str, Any]:
    from suite import params as params_lib

    p = params_lib.load(params_name)
    return {
        "mass_kg": None,  # not in the files (the paper says 27 g); identify it
        "arm_m": p.arm_m,
        "rotor_positions_m": [list(r) for r in p.rotor_positions_m],
        "rotor_order": "M1..M4: front-right, back-right, back-left, front-left",
        "params": params_name,
    }


def read(
    path: str | Path, *, config: quality.QualityConfig = quality.DEFAULT, params: str = PARAMS
) -> FlightLog:
    """Read one NanoBench flight (``<name>.parquet``, metadata YAML beside it if present)."""
    path = Path(path)
    if not path.exists():
        raise FlightLogError(f"{path}: no such NanoBench flight file")
    table = csv_table(path) if path.suffix.lower() == ".csv" else parquet_table(path)
    names = table.column_names
    missing = [c for c in REQUIRED_SOURCE if c not in names]
    if missing:
        raise FlightLogError(
            f"{path}: not a complete NanoBench flight: missing column(s) "
            f"{', '.join(repr(m) for m in missing)}"
        )
    raw = {n: table.column(n).to_numpy().astype(np.float64) for n in names}

    cols: dict[str, np.ndarray] = {"t": raw["t"]}
    for src, dst in RENAME.items():
        if src in raw:
            cols[dst] = raw[src]
    if all(c in raw for c in ACCEL_G):
        for src, dst in ACCEL_G.items():
            cols[dst] = raw[src] * G_M_S2
    used = {"t", *RENAME, *ACCEL_G}
    extras = {n: v for n, v in raw.items() if n not in used}
    if all(f"att_stateEstimate_{a}" in raw for a in ("roll", "pitch", "yaw")):
        extras["eroll"] = np.radians(raw["att_stateEstimate_roll"])
        extras["epitch"] = -np.radians(raw["att_stateEstimate_pitch"])
        extras["eyaw"] = np.radians(raw["att_stateEstimate_yaw"])

    info: dict[str, Any] = {}
    mpath = metadata_path(path)
    if mpath.exists():
        info = parse_metadata(mpath.read_text(), where=str(mpath))
    meta = {
        "flight_id": path.stem,
        "origin": "real",
        "source": f"NanoBench {path.name}",
        "dataset": "nanobench",
        "vehicle": _vehicle(params),
        "nanobench": info,
        "floor_marker_height_m": FLOOR_MARKER_HEIGHT_M,
    }
    return make(cols, meta, where=str(path), extras=extras, config=config)


def csv_table(path: Path):
    """A NanoBench flight as the dataset publishes it (``<name>.csv``, a header row, then
    numbers) as a pyarrow table, every column float64.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    try:
        table = pacsv.read_csv(path)
    except (OSError, pa.ArrowInvalid) as e:
        raise FlightLogError(f"{path}: cannot read the NanoBench CSV file: {e}") from None
    try:
        return table.cast(pa.schema([(n, pa.float64()) for n in table.column_names]))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as e:
        raise FlightLogError(f"{path}: a column is not numbers: {e}") from None


def csv_columns(path: Path) -> list[str]:
    """The header of a CSV file (empty when it cannot be read)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return [c.strip().strip('"') for c in f.readline().split(",")]
    except OSError:
        return []


def find_flights(folder: str | Path) -> list[Path]:
    """The flight files of a NanoBench folder, sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FlightLogError(f"{folder}: no such NanoBench folder")
    files = sorted(folder.glob("*.parquet"))
    if not files:
        raise FlightLogError(f"{folder}: no NanoBench flights (*.parquet) in this folder")
    return files


def read_folder(folder: str | Path, **kwargs) -> list[FlightLog]:
    """Every flight of a NanoBench folder, sorted by name."""
    return [read(p, **kwargs) for p in find_flights(folder)]
