"""Reading and writing flight logs: Parquet (preferred) and CSV, with the JSON metadata.

:func:`read` is strict: a missing file, an unreadable table, a missing required column or a
non-numeric value is a :class:`~suite.flightlog.log.FlightLogError` that names the file and
the column. :func:`write` writes atomically (temporary file, then rename); Parquet keeps the
metadata inside the file, CSV beside it (``<stem>.json``).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from suite.flightlog import quality, schema
from suite.flightlog.log import FlightLog, FlightLogError, check_vehicle, make

SUFFIXES = (".parquet", ".csv")


def sidecar_path(path: str | Path) -> Path:
    path = Path(path)
    return path.with_suffix(".json")


def _read_sidecar(path: Path) -> dict[str, Any]:
    side = sidecar_path(path)
    if not side.exists():
        return {}
    try:
        meta = json.loads(side.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FlightLogError(f"{side}: cannot read the metadata sidecar: {e}") from None
    except RecursionError:
        raise FlightLogError(f"{side}: the metadata sidecar is nested too deeply") from None
    if not isinstance(meta, dict):
        raise FlightLogError(f"{side}: the metadata sidecar must be a JSON object")
    check_vehicle(meta, str(side))
    return meta


def parquet_table(path: Path):
    """The pyarrow Table of a Parquet file; errors name the file."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - pyarrow is in the 'data' extra
        raise FlightLogError(
            f"{path}: reading Parquet needs pyarrow (pip install 'crazyland[data]')"
        ) from None
    try:
        return pq.read_table(path)
    except (OSError, pa.ArrowException) as e:
        raise FlightLogError(f"{path}: not a readable Parquet file: {e}") from None


def _read_parquet(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    table = parquet_table(path)
    cols: dict[str, np.ndarray] = {}
    for name in table.column_names:
        arr = table.column(name).to_numpy()
        cols[name] = arr
    kv = table.schema.metadata or {}
    meta: dict[str, Any] = {}
    raw = kv.get(schema.METADATA_KEY.encode())
    if raw is not None:
        try:
            meta = json.loads(raw)
        except RecursionError:
            raise FlightLogError(
                f"{path}: metadata '{schema.METADATA_KEY}' is nested too deeply"
            ) from None
        except json.JSONDecodeError as e:
            raise FlightLogError(
                f"{path}: metadata '{schema.METADATA_KEY}' is not JSON: {e}"
            ) from None
    return cols, meta


def _read_csv(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    try:
        text = path.read_text()
    except UnicodeDecodeError as e:
        raise FlightLogError(f"{path}: not a text CSV file: {e}") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise FlightLogError(f"{path}: empty CSV file (no header row)")
    header = [h.strip() for h in rows[0]]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise FlightLogError(f"{path}: duplicate column(s) {', '.join(dup)}")
    body = [r for r in rows[1:] if r and any(x.strip() for x in r)]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise FlightLogError(
                f"{path}: row {i + 2} has {len(r)} fields, the header has {len(header)}"
            )
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        raw = [r[j].strip() for r in body]
        try:
            cols[name] = np.array([float(x) if x else np.nan for x in raw])
        except ValueError:
            if name in schema.COLUMNS:
                bad = next(i for i, x in enumerate(raw) if not _is_float(x))
                raise FlightLogError(
                    f"{path}: column {name!r} row {bad + 2}: {raw[bad]!r} is not a number"
                ) from None
            cols[name] = np.array(raw, dtype=object)
    return cols, {}


def _is_float(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return False
    return True


def read(
    path: str | Path,
    *,
    config: quality.QualityConfig = quality.DEFAULT,
    flight_id: str | None = None,
) -> FlightLog:
    """Read a canonical flight log (.parquet or .csv) and run the quality checks."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise FlightLogError(
            f"{path}: unknown flight-log format {path.suffix!r}; expected {' or '.join(SUFFIXES)}"
        )
    if not path.exists():
        raise FlightLogError(f"{path}: no such flight-log file")
    if path.is_dir():
        raise FlightLogError(f"{path}: is a folder, not a flight-log file")
    if path.suffix.lower() == ".parquet":
        cols, meta = _read_parquet(path)
    else:
        cols, meta = _read_csv(path)
    meta = {**meta, **_read_sidecar(path)}
    version = meta.get("schema_version", schema.SCHEMA_VERSION)
    if version != schema.SCHEMA_VERSION:
        raise FlightLogError(
            f"{path}: schema_version {version!r} is not supported (this "
            f"crazyland reads version {schema.SCHEMA_VERSION})"
        )
    meta.setdefault("flight_id", flight_id or path.stem)
    if flight_id is not None:
        meta["flight_id"] = flight_id
    meta.setdefault("source", str(path))
    return make(cols, meta, where=str(path), config=config)


def _table_columns(log: FlightLog) -> dict[str, np.ndarray]:
    cols = {n: log.columns[n] for n in schema.CANONICAL if n in log.columns}
    for k, v in log.extras.items():
        if k not in cols:
            cols[k] = v
    return cols


def write(log: FlightLog, path: str | Path) -> Path:
    """Write ``log`` (canonical columns first, then extras) atomically; returns the path."""
    from suite.io import atomic_write_bytes, write_json

    path = Path(path)
    cols = _table_columns(log)
    meta = {**log.meta, "schema_version": schema.SCHEMA_VERSION}
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:  # pragma: no cover
            raise FlightLogError(
                f"{path}: writing Parquet needs pyarrow (pip install 'crazyland[data]')"
            ) from None
        table = pa.table({k: np.asarray(v) for k, v in cols.items()})
        table = table.replace_schema_metadata(
            {schema.METADATA_KEY: json.dumps(meta, sort_keys=True)}
        )
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        return atomic_write_bytes(path, sink.getvalue().to_pybytes())
    if path.suffix.lower() == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(list(cols))
        arrays = list(cols.values())
        for i in range(len(log)):
            w.writerow(
                [
                    repr(float(a[i]))
                    if np.issubdtype(np.asarray(a).dtype, np.number)
                    else str(a[i])
                    for a in arrays
                ]
            )
        from suite.io import atomic_write_text

        atomic_write_text(path, buf.getvalue())
        write_json(sidecar_path(path), meta)
        return path
    raise FlightLogError(
        f"{path}: unknown flight-log format {path.suffix!r}; expected {' or '.join(SUFFIXES)}"
    )


def find_logs(paths) -> list[Path]:
    """Expand files and folders into a sorted list of flight-log files (.parquet, .csv)."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in SUFFIXES)
            if not found:
                raise FlightLogError(f"{p}: folder has no .parquet or .csv flight logs")
            out.extend(found)
        elif p.exists():
            out.append(p)
        else:
            raise FlightLogError(f"{p}: no such flight-log file or folder")
    return out
