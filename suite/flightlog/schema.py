"""The canonical flight-log schema: column names, units, frames, and the sidecar metadata.

One format for real and simulated flights, so that both go through one pipeline. A flight log
is a table (Parquet, or CSV) with one row per sample and these columns:

================  =========  ==================================================================
column            unit       meaning
================  =========  ==================================================================
``t``             s          time from the start of the log (increasing)
``px, py, pz``    m          true position (motion capture or simulator), world frame, z up
``qw, qx, qy, qz`` -         true attitude, unit quaternion, body to world (scalar first)
``rpm1..rpm4``    rev/min    rotor speeds, in the rotor order of the parameter set  (inputs, or)
``pwm1..pwm4``    0-65535    motor commands, same order, together with ``vbat``    (inputs)
``vbat``          V          battery voltage
``vx, vy, vz``    m/s        true velocity, world frame                             (optional)
``acc_x..acc_z``  m/s^2      accelerometer specific force, body frame               (optional)
``wx, wy, wz``    rad/s      body rates (gyroscope or simulator), body frame        (optional)
``ex, ey, ez``    m          onboard position estimate, world frame                 (optional)
``evx..evz``      m/s        onboard velocity estimate, world frame                 (optional)
``eqw..eqz``      -          onboard attitude estimate, body to world               (optional)
``spx..spz``      m          position setpoint, world frame                         (optional)
================  =========  ==================================================================

Rotor order: rotor i is row i of ``rotor.positions_m`` of the parameter set. For the Crazyflie
sets shipped here that is the firmware's M1..M4 (front-right, back-right, back-left,
front-left, with x forward and y left).

Other columns are kept as *extras* under their own names (they travel with the log but no tool
relies on them). The metadata (the vehicle: mass if known, arm, rotor layout, parameter set
name; the flight id; where it came from) is a JSON object: in a Parquet file under the
key ``crazyland.flightlog`` of the file's key-value metadata, beside a CSV file as
``<stem>.json`` (a sidecar; also read beside a Parquet file when present).
"""

from __future__ import annotations

from dataclasses import dataclass

SCHEMA_VERSION = 1
METADATA_KEY = "crazyland.flightlog"


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    meaning: str


def _cols(names: str, unit: str, meaning: str) -> tuple[Column, ...]:
    return tuple(Column(n, unit, meaning) for n in names.split())


TIME = Column("t", "s", "time from the start of the log")
POSITION = _cols("px py pz", "m", "true position, world frame, z up")
QUATERNION = _cols("qw qx qy qz", "1", "true attitude quaternion, body to world")
RPM = tuple(Column(f"rpm{i}", "rev/min", f"rotor {i} speed") for i in range(1, 5))
PWM = tuple(Column(f"pwm{i}", "0-65535", f"motor {i} command") for i in range(1, 5))
VBAT = Column("vbat", "V", "battery voltage")
VELOCITY = _cols("vx vy vz", "m/s", "true velocity, world frame")
ACCEL = _cols("acc_x acc_y acc_z", "m/s^2", "accelerometer specific force, body frame")
RATES = _cols("wx wy wz", "rad/s", "body rates, body frame")
ESTIMATE_POSITION = _cols("ex ey ez", "m", "onboard position estimate, world frame")
ESTIMATE_VELOCITY = _cols("evx evy evz", "m/s", "onboard velocity estimate, world frame")
ESTIMATE_QUATERNION = _cols("eqw eqx eqy eqz", "1", "onboard attitude estimate, body to world")
SETPOINT = _cols("spx spy spz", "m", "position setpoint, world frame")

#: Columns every log must have.
REQUIRED = (TIME, *POSITION, *QUATERNION)
#: The inputs: one of these groups must be complete.
INPUT_GROUPS = {"rpm": RPM, "pwm": (*PWM, VBAT)}
OPTIONAL = (
    VBAT,
    *VELOCITY,
    *ACCEL,
    *RATES,
    *ESTIMATE_POSITION,
    *ESTIMATE_VELOCITY,
    *ESTIMATE_QUATERNION,
    *SETPOINT,
)

COLUMNS: dict[str, Column] = {c.name: c for c in (*REQUIRED, *RPM, *PWM, *OPTIONAL)}
CANONICAL = tuple(COLUMNS)

#: Groups that are only meaningful whole (a log with ``ex`` but not ``ey`` is malformed).
GROUPS = {
    "position": POSITION,
    "quaternion": QUATERNION,
    "rpm": RPM,
    "pwm": PWM,
    "velocity": VELOCITY,
    "accelerometer": ACCEL,
    "rates": RATES,
    "estimate_position": ESTIMATE_POSITION,
    "estimate_velocity": ESTIMATE_VELOCITY,
    "estimate_quaternion": ESTIMATE_QUATERNION,
    "setpoint": SETPOINT,
}

PWM_MAX = 65535.0


def names(cols) -> tuple[str, ...]:
    return tuple(c.name for c in cols)


def default_metadata(flight_id: str) -> dict:
    """The metadata fields a log carries; ``None`` where unknown."""
    return {
        "schema_version": SCHEMA_VERSION,
        "flight_id": flight_id,
        "origin": None,  # "real" | "simulated"
        "source": None,  # where the samples came from (a file, a dataset, a simulator run)
        "t0_unix_s": None,  # absolute time of t = 0, when known
        "vehicle": {
            "mass_kg": None,
            "arm_m": None,
            "rotor_positions_m": None,  # body frame, rows in the log's rotor order
            "params": None,  # the parameter set that describes the vehicle
        },
    }
