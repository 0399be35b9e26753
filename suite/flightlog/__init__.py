"""Flight logs: one schema for real and simulated flights, strict loaders, quality checks.

Quick use::

    from suite import flightlog
    log = flightlog.load("assets/data/nanobench/B2_circle_slow_rep2.parquet")
    log.flight_id                  # 'B2_circle_slow_rep2'
    log.position_m                 # (n, 3) Vicon truth, world frame (m)
    log.estimate_position_m        # (n, 3) onboard EKF (m), or None
    log.valid                      # bool mask: samples no quality check rejected
    log.exclusion_counts()         # {'onboard_extrapolated': 910, ..., 'total': 915}
    logs = flightlog.load_many(["assets/data/nanobench"])   # a folder: every flight in it

:func:`load` recognises a NanoBench flight by its columns and imports it
(:mod:`suite.flightlog.nanobench`); anything else must be in the canonical schema
(:mod:`suite.flightlog.schema`). Every error is a :class:`FlightLogError` naming the file and
the column. The Bitcraze thrust-stand data are not flights: :mod:`suite.flightlog.thrust_stand`.
"""

from __future__ import annotations

from pathlib import Path

from suite.flightlog import nanobench, quality, schema, thrust_stand
from suite.flightlog.files import find_logs, read, write
from suite.flightlog.log import FlightLog, FlightLogError, make
from suite.flightlog.quality import QualityConfig

__all__ = [
    "FlightLog",
    "FlightLogError",
    "QualityConfig",
    "find_logs",
    "load",
    "load_many",
    "make",
    "nanobench",
    "quality",
    "read",
    "schema",
    "thrust_stand",
    "write",
]


def _columns_of(path: Path) -> list[str]:
    if path.suffix.lower() == ".csv":
        return nanobench.csv_columns(path)
    if path.suffix.lower() != ".parquet":
        return []
    try:
        import pyarrow.parquet as pq

        return list(pq.read_schema(path).names)
    except Exception:  # noqa: BLE001 - read() reports the real problem with the file's name
        return []


def load(path: str | Path, *, config: QualityConfig = quality.DEFAULT) -> FlightLog:
    """Load one flight log (canonical Parquet/CSV, or a NanoBench flight)."""
    path = Path(path)
    if path.exists() and nanobench.is_nanobench(_columns_of(path)):
        return nanobench.read(path, config=config)
    return read(path, config=config)


def load_many(paths, *, config: QualityConfig = quality.DEFAULT) -> list[FlightLog]:
    """Load files and every log in folders (sorted); flight ids must be unique."""
    logs = [load(p, config=config) for p in find_logs(paths)]
    seen: dict[str, str] = {}
    for log in logs:
        if log.flight_id in seen:
            raise FlightLogError(
                f"flight id {log.flight_id!r} appears twice ("
                f"{seen[log.flight_id]} and {log.meta.get('source')})"
            )
        seen[log.flight_id] = str(log.meta.get("source"))
    return logs
