"""Named, cited parameter sets: the one place physical constants come from.

A parameter set is a TOML file (``assets/crazyflie/params/<name>.toml``) with the units in
every field name and the source beside every number. :func:`load` reads one by name or path,
checks every field (unknown fields, wrong types and values outside a field's physical
plausibility bounds are errors that name the field, the file and the bound) and returns a
frozen :class:`ParameterSet` in SI units (rotor speeds in rad/s). :mod:`suite.model` writes it
into the MuJoCo model; nothing copies its numbers.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from suite.dynamics.ground_effect import SHAPES as GROUND_EFFECT_SHAPES

PARAMS_DIR = Path(__file__).resolve().parent.parent / "assets" / "crazyflie" / "params"
NOMINAL = "cf2x_pybullet"

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
#: the firmware's PWM command limits of a [motor_map] that states none (gym-pybullet-drones
#: DSLPIDControl's MIN_PWM and MAX_PWM)
DEFAULT_PWM_MIN = 20000.0
DEFAULT_PWM_MAX = 65535.0
#: the PWM-to-rpm line of a set without [motor_map] (gym-pybullet-drones DSLPIDControl's
#: PWM2RPM_CONST, rev/min, and PWM2RPM_SCALE, rev/min per PWM count)
DEFAULT_RPM_CONST = 4070.3
DEFAULT_RPM_PER_PWM = 0.2685
#: the battery voltage at which a motor map's thrust has no voltage term, when the map states
#: none (a 1S LiPo's nominal cell voltage, V)
DEFAULT_VBAT_REF_V = 3.7

#: Effects the simulator can apply; a parameter set declares which are on.
KNOWN_EFFECTS = (
    "rotor_thrust",
    "rotor_torque",
    "motor_lag",
    "drag",
    "wind",
    "ground_effect",
    "mujoco_fluid",
    "battery",
    "pybullet_damping",
)
#: Effects every parameter set must declare on (the rotors are the vehicle).
REQUIRED_EFFECTS = ("rotor_thrust", "rotor_torque")


class ParameterError(ValueError):
    """A parameter file is missing, malformed or out of range; the message names the field."""


# ---- field checks --------------------------------------------------------------------------


def _number(lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    def check(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise TypeError("expected a finite number")
        v = float(v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise ValueError(f"must be {'>' if lo_open else '>='} {lo}")
        if hi is not None and v > hi:
            raise ValueError(f"must be <= {hi}")
        return v

    return check


def _vector(n: int, item: Callable[[Any], float]):
    def check(v: Any) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != n:
            raise TypeError(f"expected a list of {n} numbers")
        return tuple(item(x) for x in v)

    return check


def _matrix(rows: int, cols: int, item: Callable[[Any], float]):
    row = _vector(cols, item)

    def check(v: Any) -> tuple[tuple[float, ...], ...]:
        if not isinstance(v, list) or len(v) != rows:
            raise TypeError(f"expected a list of {rows} rows of {cols} numbers")
        return tuple(row(r) for r in v)

    return check


def _sign(v: Any) -> float:
    if v not in (-1, 1) or isinstance(v, bool):
        raise ValueError("expected -1 or 1")
    return float(v)


def _string(v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise TypeError("expected a non-empty string")
    return v


def _boolean(v: Any) -> bool:
    if not isinstance(v, bool):
        raise TypeError("expected true or false")
    return v


def _choice(*options: str):
    def check(v: Any) -> str:
        if v not in options or not isinstance(v, str):
            raise ValueError(f"must be one of {', '.join(repr(o) for o in options)}")
        return v

    return check


def _integer(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise TypeError("expected a non-negative integer")
    return v


# section -> field -> (check, required). Every number has physical plausibility bounds, generous
# enough for any Crazyflie-class airframe (grams to a few kilograms, props of centimetres): a
# value outside them is a typo or a unit error, and the message states the bound.
_SCHEMA: dict[str, dict[str, tuple[Callable[[Any], Any], bool]]] = {
    "meta": {
        "name": (_string, True),
        "description": (_string, True),
        "version": (_integer, True),
        "fitted_from": (_string, False),
    },
    "effects": {name: (_boolean, name in REQUIRED_EFFECTS) for name in KNOWN_EFFECTS},
    "environment": {
        "gravity_m_s2": (_number(0.1, 100.0), True),
        "floor_height_m": (_number(-100.0, 100.0), True),
    },
    "body": {
        "mass_kg": (_number(1e-3, 10.0), True),
        "inertia_kg_m2": (_vector(3, _number(1e-8, 1.0)), True),
        "com_offset_m": (_vector(3, _number(-0.05, 0.05)), True),
        "arm_m": (_number(5e-3, 1.0), True),
    },
    "rotor": {
        "positions_m": (_matrix(4, 3, _number(-0.5, 0.5)), True),
        "yaw_torque_sign": (_vector(4, _sign), True),
        "kf_n_per_rpm2": (_number(1e-14, 1e-6), True),
        "km_nm_per_rpm2": (_number(1e-16, 1e-7), True),
        "thrust_scale": (_vector(4, _number(0.0, 2.0, lo_open=True)), True),
        "thrust_to_weight": (_number(1.0, 20.0, lo_open=True), True),
        "prop_radius_m": (_number(1e-3, 0.5), True),
        "motor_tau_s": (_number(0.0, 1.0), True),
    },
    "drag": {
        "k_xy_n_s_per_m_rad": (_number(0.0, 1e-3), True),
        "k_z_n_s_per_m_rad": (_number(0.0, 1e-3), True),
    },
    # The extra thrust's shape over height (suite.dynamics.ground_effect): "shi" (default,
    # Shi et al. 2019 as in gym-pybullet-drones) or "cheeseman" (Cheeseman & Bennett 1955).
    "ground_effect": {
        "coeff": (_number(0.0, 100.0), True),
        "h_clip_m": (_number(0.0, 1.0, lo_open=True), False),
        "max_tilt_rad": (_number(0.0, math.pi, lo_open=True), True),
        "shape": (_choice(*GROUND_EFFECT_SHAPES), False),
    },
    "wind": {"steady_m_s": (_vector(3, _number(-20.0, 20.0)), True)},
    "mujoco_fluid": {
        "density_kg_m3": (_number(0.0, 10.0), True),
        "viscosity_pa_s": (_number(0.0, 1e-3), True),
    },
    # How a motor command (PWM, 0-65535) and the battery voltage map to rotor speed and
    # thrust (suite.sysid.motor_map): rpm = rpm_const + rpm_per_pwm * pwm, thrust multiplied by
    # 1 + thrust_per_volt * (vbat - vbat_ref_v). Optional. When a set declares it, the firmware
    # (suite.dslpid) inverts this line with the set's PWM limits, and the simulator's rotor-speed
    # limit is the line at pwm_max; without it both keep gym-pybullet-drones' line and the
    # thrust-to-weight limit.
    "motor_map": {
        "rpm_const": (_number(-1e5, 1e5), True),
        "rpm_per_pwm": (_number(0.0, 10.0, lo_open=True), True),
        "thrust_per_volt": (_number(-2.0, 2.0), False),
        "vbat_ref_v": (_number(1.0, 10.0), False),
        "pwm_min": (_number(0.0, 65535.0), False),
        "pwm_max": (_number(1.0, 65535.0), False),
    },
    # A battery that sags over a flight (effect 'battery'): the voltage under load is
    # vbat = v_start_v - drain_v_per_s * t - sag_v_per_load * load, load = the rotors' thrust
    # as a fraction of their maximum; the thrust is multiplied by the motor map's
    # 1 + thrust_per_volt * (vbat - vbat_ref_v). Needs [motor_map] with thrust_per_volt.
    "battery": {
        "v_start_v": (_number(1.0, 10.0), True),
        "drain_v_per_s": (_number(0.0, 1.0), True),
        "sag_v_per_load": (_number(0.0, 5.0), True),
        "fitted_from": (_string, False),
    },
    # pybullet's default link damping as gym-pybullet-drones leaves it on (effect
    # 'pybullet_damping'): F = -m v (lin_per_s + quad_per_m |v|) on the ground velocity. Only
    # for a set that reproduces that simulator; a physical vehicle has no such force.
    "pybullet_damping": {
        "lin_per_s": (_number(0.0, 10.0), True),
        "quad_per_m": (_number(0.0, 10.0), True),
    },
}
_OPTIONAL_SECTIONS = {"mujoco_fluid", "fitted", "motor_map", "battery", "pybullet_damping"}


@dataclass(frozen=True)
class MotorMap:
    """A set's motor map: from a motor command (PWM, 0-65535) and the battery voltage to rotor
    speed, and the firmware's PWM limits.

    rpm(pwm) = rpm_const + rpm_per_pwm * pwm (0 for a command of 0 or below, a stopped motor);
    the battery multiplies the thrust kf rpm^2 by 1 + thrust_per_volt * (vbat - vbat_ref_v),
    which is the rotor speed times the square root of that gain. Built by
    :attr:`ParameterSet.motor` (from ``[motor_map]``, or gym-pybullet-drones' line).
    """

    rpm_const: float  # rev/min, the line at PWM 0
    rpm_per_pwm: float  # rev/min per PWM count
    thrust_per_volt: float = 0.0  # 1/V, fractional thrust change per volt of battery
    vbat_ref_v: float = DEFAULT_VBAT_REF_V  # V
    source: str = ""  # where the numbers come from
    pwm_min: float = DEFAULT_PWM_MIN  # the firmware's PWM command limits
    pwm_max: float = DEFAULT_PWM_MAX
    #: the simulator's rotor-speed limit (rad/s) when it is not the line at pwm_max (a set
    #: without [motor_map] keeps gym-pybullet-drones' thrust-to-weight limit)
    rotor_speed_limit_rad_s: float | None = None

    @property
    def max_rotor_speed_rad_s(self) -> float:
        """The simulator's rotor-speed limit (rad/s): the line at pwm_max unless overridden."""
        if self.rotor_speed_limit_rad_s is not None:
            return self.rotor_speed_limit_rad_s
        return (self.rpm_const + self.rpm_per_pwm * self.pwm_max) * RPM_TO_RAD_S

    def thrust_gain(self, vbat_v) -> np.ndarray:
        """Multiplier on kf omega^2 from the battery voltage (V; 1 at vbat_ref_v)."""
        return 1.0 + self.thrust_per_volt * (np.asarray(vbat_v, dtype=float) - self.vbat_ref_v)

    def rotor_speed_factor(self, vbat_v) -> np.ndarray:
        """Multiplier on the rotor speed from the battery voltage (V): sqrt(thrust_gain),
        0 where the gain is not positive.
        """
        return np.sqrt(np.maximum(self.thrust_gain(vbat_v), 0.0))

    def rotor_speed_rad_s(self, pwm, vbat_v=None) -> np.ndarray:
        """Rotor speed (rad/s) of PWM commands; with ``vbat_v`` (V) it carries the battery's
        voltage term (times sqrt(thrust_gain)), without it the thrust does (thrust_gain).
        """
        pwm = np.asarray(pwm, dtype=float)
        rpm = np.where(pwm > 0, self.rpm_const + self.rpm_per_pwm * np.clip(pwm, 0, 65535), 0.0)
        omega = np.maximum(rpm, 0.0) * RPM_TO_RAD_S
        if vbat_v is None:
            return omega
        return omega * self.rotor_speed_factor(vbat_v)

    def pwm(self, rpm) -> np.ndarray:
        """The PWM commands whose line gives ``rpm`` (rev/min; 0 for a stopped motor)."""
        rpm = np.asarray(rpm, dtype=float)
        return np.where(rpm > 0, (rpm - self.rpm_const) / self.rpm_per_pwm, 0.0)


@dataclass(frozen=True)
class ParameterSet:
    """One airframe's physical constants, SI units, rotor speeds in rad/s.

    Built by :func:`load`; frozen so that a running simulation cannot drift from its file.
    """

    name: str
    description: str
    version: int
    source: str  # the file it was read from (relative to the project for shipped sets)
    effects: frozenset[str]
    gravity_m_s2: float
    floor_height_m: float
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    com_offset_m: tuple[float, float, float]
    arm_m: float
    rotor_positions_m: tuple[tuple[float, float, float], ...]
    yaw_torque_sign: tuple[float, float, float, float]
    kf_n_per_rpm2: float
    km_nm_per_rpm2: float
    thrust_scale: tuple[float, float, float, float]
    thrust_to_weight: float
    prop_radius_m: float
    motor_tau_s: float
    drag_k_xy: float  # N per (m/s) per (rad/s)
    drag_k_z: float
    ge_coeff: float
    ge_h_clip_m: float
    ge_max_tilt_rad: float
    steady_wind_m_s: tuple[float, float, float]
    fluid_density_kg_m3: float = 0.0
    fluid_viscosity_pa_s: float = 0.0
    ge_shape: str = "shi"  # ground_effect.shape, one of GROUND_EFFECT_SHAPES
    fitted: dict[str, Any] = field(default_factory=dict, compare=False)
    motor_map: dict[str, float] | None = None  # [motor_map], when the set declares one
    battery: dict[str, Any] | None = None  # [battery], when the set declares one
    pybullet_damping: dict[str, float] | None = None  # [pybullet_damping], when declared
    sha256: str = ""  # of the file's bytes

    # ---- derived quantities (rad/s units) ----
    @property
    def kf_n_s2_per_rad2(self) -> tuple[float, ...]:
        """Per-rotor thrust coefficient, thrust = kf * omega^2 with omega in rad/s (N s^2)."""
        base = self.kf_n_per_rpm2 / RPM_TO_RAD_S**2
        return tuple(base * s for s in self.thrust_scale)

    @property
    def km_nm_s2_per_rad2(self) -> tuple[float, ...]:
        """Per-rotor torque coefficient, torque = km * omega^2 with omega in rad/s (N m s^2)."""
        base = self.km_nm_per_rpm2 / RPM_TO_RAD_S**2
        return tuple(base * s for s in self.thrust_scale)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        """Rotor speed at which the nominal rotors (scale 1) carry the weight."""
        return math.sqrt(self.weight_n / (4.0 * self.kf_n_per_rpm2)) * RPM_TO_RAD_S

    @cached_property
    def motor(self) -> MotorMap:
        """The set's motor map: ``[motor_map]`` (its PWM limits default to 20000, 65535), or,
        when the set declares none, gym-pybullet-drones' line (DSLPIDControl's PWM2RPM, no
        battery term) with the thrust-to-weight rotor-speed limit (gym-pybullet-drones MAX_RPM).
        """
        mm = self.motor_map
        if not mm:
            limit = math.sqrt(self.thrust_to_weight * self.weight_n / (4.0 * self.kf_n_per_rpm2))
            return MotorMap(
                DEFAULT_RPM_CONST,
                DEFAULT_RPM_PER_PWM,
                source="gym-pybullet-drones DSLPIDControl PWM2RPM (no battery term)",
                rotor_speed_limit_rad_s=limit * RPM_TO_RAD_S,
            )
        return MotorMap(
            mm["rpm_const"],
            mm["rpm_per_pwm"],
            mm.get("thrust_per_volt", 0.0),
            mm.get("vbat_ref_v", DEFAULT_VBAT_REF_V),
            f"{self.name} [motor_map]",
            mm.get("pwm_min", DEFAULT_PWM_MIN),
            mm.get("pwm_max", DEFAULT_PWM_MAX),
        )

    @property
    def pwm_limits(self) -> tuple[float, float] | None:
        """The firmware's PWM command limits from [motor_map] (defaults 20000, 65535), or None
        when the set declares no motor map.
        """
        if not self.motor_map:
            return None
        return (self.motor.pwm_min, self.motor.pwm_max)

    @property
    def max_rotor_speed_rad_s(self) -> float:
        """Rotor speed limit (rad/s): the motor map at its PWM maximum when the set declares a
        map, else from the thrust-to-weight ratio (gym-pybullet-drones MAX_RPM).
        """
        return self.motor.max_rotor_speed_rad_s

    @property
    def hover_margin(self) -> float:
        """Maximum thrust of the four rotors (at the battery's reference voltage) / weight."""
        return sum(self.kf_n_s2_per_rad2) * self.max_rotor_speed_rad_s**2 / self.weight_n

    def has(self, effect: str) -> bool:
        if effect not in KNOWN_EFFECTS:
            raise KeyError(f"unknown effect {effect!r}; known: {', '.join(KNOWN_EFFECTS)}")
        return effect in self.effects

    def summary(self) -> dict[str, Any]:
        """What a run records about the model it used."""
        return {
            "name": self.name,
            "version": self.version,
            "source": self.source,
            "sha256": self.sha256,
            "effects": sorted(self.effects),
        }


def available() -> list[str]:
    """Names of the parameter sets shipped in assets/crazyflie/params."""
    return sorted(p.stem for p in PARAMS_DIR.glob("*.toml"))


def resolve_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    candidate = PARAMS_DIR / f"{name_or_path}.toml"
    if not candidate.exists():
        raise ParameterError(
            f"unknown parameter set {str(name_or_path)!r}; available: {', '.join(available())}"
            " (or give a path to a .toml file)"
        )
    return candidate


#: sets already read, by (path as given, resolved path, mtime, size, inode)
_LOADED: dict[tuple, ParameterSet] = {}


def load(name_or_path: str | Path = NOMINAL) -> ParameterSet:
    """Read, validate and convert a parameter set (by name in the params folder, or by path).

    A file is read and checked once per process: loading it again while it is unchanged on
    disk (same modification time, size and inode) returns the same frozen object.
    """
    path = resolve_path(name_or_path)
    try:
        st = path.stat()
        key = (str(path), str(path.resolve()), st.st_mtime_ns, st.st_size, st.st_ino)
    except OSError:
        key = None
    if key in _LOADED:
        return _LOADED[key]
    try:
        text = path.read_text()
        raw = tomllib.loads(text)
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such parameter file") from None
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{path}: not valid TOML: {e}") from None
    except RecursionError:
        raise ParameterError(f"{path}: not valid TOML: nested too deeply") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(f"{path}: cannot read: {e}") from None
    try:
        shown = str(path.resolve().relative_to(PARAMS_DIR.parent.parent.parent))
    except ValueError:
        shown = str(path)
    p = from_dict(raw, source=shown, sha256=hashlib.sha256(text.encode()).hexdigest())
    if key is not None:
        _LOADED[key] = p
    return p


def from_dict(raw: dict[str, Any], source: str = "<dict>", sha256: str = "") -> ParameterSet:
    """Validate a parsed parameter document; errors name the field and the source."""
    values: dict[str, dict[str, Any]] = {}
    for section in raw:
        if section not in _SCHEMA and section not in _OPTIONAL_SECTIONS:
            raise ParameterError(
                f"{source}: unknown section [{section}]; known: {', '.join(sorted(_SCHEMA))}"
            )
    for section, fields in _SCHEMA.items():
        table = raw.get(section)
        if table is None:
            if section in _OPTIONAL_SECTIONS:
                continue
            raise ParameterError(f"{source}: missing section [{section}]")
        if not isinstance(table, dict):
            raise ParameterError(f"{source}: [{section}] must be a table")
        for key in table:
            if key not in fields:
                raise ParameterError(
                    f"{source}: unknown field '{section}.{key}'; known: {', '.join(fields)}"
                )
        out: dict[str, Any] = {}
        for key, (check, required) in fields.items():
            if key not in table:
                if required:
                    raise ParameterError(f"{source}: missing field '{section}.{key}'")
                continue
            try:
                out[key] = check(table[key])
            except (TypeError, ValueError) as e:
                raise ParameterError(
                    f"{source}: field '{section}.{key}': {e} (got {table[key]!r})"
                ) from None
        values[section] = out

    eff = values["effects"]
    effects = frozenset(k for k, on in eff.items() if on)
    for req in REQUIRED_EFFECTS:
        if req not in effects:
            raise ParameterError(f"{source}: field 'effects.{req}' must be true")
    fluid = values.get("mujoco_fluid", {})
    if "mujoco_fluid" in effects and not fluid:
        raise ParameterError(
            f"{source}: effect 'mujoco_fluid' is on but section [mujoco_fluid] is missing"
        )
    if fluid and "mujoco_fluid" not in effects:
        raise ParameterError(
            f"{source}: section [mujoco_fluid] is given but 'effects.mujoco_fluid' is not true"
        )
    if values["meta"]["name"] != Path(source).stem and source.endswith(".toml"):
        # the name is how runs cite the set; a copy renamed on disk must say what it is
        raise ParameterError(
            f"{source}: field 'meta.name' is {values['meta']['name']!r} but "
            f"the file is named {Path(source).stem!r}"
        )

    mm = values.get("motor_map", {})
    if mm and mm.get("pwm_min", DEFAULT_PWM_MIN) >= mm.get("pwm_max", DEFAULT_PWM_MAX):
        raise ParameterError(
            f"{source}: field 'motor_map.pwm_min' must be below 'motor_map.pwm_max'"
        )
    bat = values.get("battery", {})
    if ("battery" in effects) != bool(bat):
        raise ParameterError(
            f"{source}: effect 'battery' and section [battery] must be given together"
        )
    if bat and "thrust_per_volt" not in mm:
        raise ParameterError(
            f"{source}: section [battery] needs 'motor_map.thrust_per_volt' (the thrust's "
            "voltage term)"
        )
    damping = values.get("pybullet_damping", {})
    if ("pybullet_damping" in effects) != bool(damping):
        raise ParameterError(
            f"{source}: effect 'pybullet_damping' and section [pybullet_damping] must be "
            "given together"
        )
    if any(values["wind"]["steady_m_s"]) and "wind" not in effects:
        raise ParameterError(
            f"{source}: field 'wind.steady_m_s' is non-zero but 'effects.wind' is not true"
        )
    ge = values["ground_effect"]
    rotor = values["rotor"]
    h_clip = ge.get("h_clip_m")
    if h_clip is None:
        # gym-pybullet-drones BaseAviary: GND_EFF_H_CLIP = 0.25 r_p sqrt(15 coeff / 4) (with
        # MAX_THRUST = 4 KF MAX_RPM^2 the rpm terms cancel)
        h_clip = 0.25 * rotor["prop_radius_m"] * math.sqrt(15.0 * ge["coeff"] / 4.0)
        h_clip = max(h_clip, 1e-4)
    shape = ge.get("shape", "shi")
    q_clip = rotor["prop_radius_m"] / (4.0 * h_clip)
    if shape == "cheeseman" and not ge["coeff"] * q_clip**2 < 1.0:
        # the Cheeseman-Bennett ratio 1 / (1 - coeff q^2) is unbounded there
        raise ParameterError(
            f"{source}: field 'ground_effect.shape' = 'cheeseman' needs coeff * (prop_radius_m "
            f"/ (4 h_clip_m))^2 below 1, got {ge['coeff'] * q_clip**2:.4g}"
        )

    body = values["body"]
    ixx, iyy, izz = body["inertia_kg_m2"]
    if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
        # principal moments of any rigid body obey the triangle inequality
        raise ParameterError(
            f"{source}: field 'body.inertia_kg_m2': principal moments must satisfy "
            f"Ixx + Iyy >= Izz (and each permutation), got {list(body['inertia_kg_m2'])}"
        )
    return ParameterSet(
        name=values["meta"]["name"],
        description=values["meta"]["description"],
        version=values["meta"]["version"],
        source=source,
        effects=effects,
        gravity_m_s2=values["environment"]["gravity_m_s2"],
        floor_height_m=values["environment"]["floor_height_m"],
        mass_kg=body["mass_kg"],
        inertia_kg_m2=body["inertia_kg_m2"],
        com_offset_m=body["com_offset_m"],
        arm_m=body["arm_m"],
        rotor_positions_m=rotor["positions_m"],
        yaw_torque_sign=rotor["yaw_torque_sign"],
        kf_n_per_rpm2=rotor["kf_n_per_rpm2"],
        km_nm_per_rpm2=rotor["km_nm_per_rpm2"],
        thrust_scale=rotor["thrust_scale"],
        thrust_to_weight=rotor["thrust_to_weight"],
        prop_radius_m=rotor["prop_radius_m"],
        motor_tau_s=rotor["motor_tau_s"],
        drag_k_xy=values["drag"]["k_xy_n_s_per_m_rad"],
        drag_k_z=values["drag"]["k_z_n_s_per_m_rad"],
        ge_coeff=ge["coeff"],
        ge_h_clip_m=h_clip,
        ge_max_tilt_rad=ge["max_tilt_rad"],
        steady_wind_m_s=values["wind"]["steady_m_s"],
        fluid_density_kg_m3=fluid.get("density_kg_m3", 0.0),
        fluid_viscosity_pa_s=fluid.get("viscosity_pa_s", 0.0),
        ge_shape=shape,
        fitted=dict(raw.get("fitted", {})),
        motor_map=values.get("motor_map") or None,
        battery=bat or None,
        pybullet_damping=damping or None,
        sha256=sha256,
    )
