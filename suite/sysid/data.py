"""Flight logs as regression data: states, rotor speeds, the samples used, the windows.

A flight's samples are used where the log's quality checks passed and the drone is airborne:
its centre of mass at least ``min_height_m`` above where it rests on the floor, its motors
turning, and no floor contact when the log records it (contact forces are no part of the
flight model).

Residuals are formed over short *windows* of consecutive good samples (the integral, or weak,
form used by weak SINDy, Messenger & Bortz 2021): over a window [t_a, t_b]

    y = ([v; w](t_b) - [v; w](t_a)) / (t_b - t_a)      measured mean acceleration
    y_model = mean over the window of the model's acceleration, by the trapezoid rule per
              sample interval, with the inputs held over each interval

so that no measured signal is differentiated: noise in v and w enters once per window, not
once per sample divided by dt.

Logs of the crazyland simulator state its physics step ``physics_step_s`` (metadata). MuJoCo's
Euler step of length h takes the accelerations at the start of the step (a left sum), and its
rotor actuators (``actearly``) act with the rotor speed at the end of the step. For such logs
the model is integrated the same way: over a sample interval of length dt, the left sum of the
h-steps is, to second order, the trapezoid minus h/2 times the change of the acceleration over
the interval (Euler-Maclaurin), so the interval's start and end values are weighted
(dt + h) / 2 and (dt - h) / 2; and the rotor speeds are taken h later. For a log without it
(a real flight: continuous physics) h is 0: the trapezoid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from suite.dynamics.rotations import quat_to_mat
from suite.flightlog import FlightLog, quality
from suite.params import MotorMap
from suite.sysid.terms import State, Vehicle, make_state


class SysidError(ValueError):
    """The logs cannot be used for identification; the message says which and why."""


#: Reasons for leaving out samples that passed the log checks: not flight (the counts are
#: disjoint from the checks' and from each other)
NOT_FLIGHT = ("on_or_near_floor", "motors_off", "floor_contact")


@dataclass
class FlightData:
    flight_id: str
    t: np.ndarray  # (n,) s
    p: np.ndarray  # (n, 3) centre of mass, world, m
    v: np.ndarray  # (n, 3) world, m/s
    q: np.ndarray  # (n, 4) w, x, y, z
    R: np.ndarray  # (n, 3, 3)
    w: np.ndarray  # (n, 3) body rates, rad/s
    cmd: np.ndarray  # (n, 4) commanded rotor speeds (rad/s), held until the next sample
    vbat: np.ndarray | None
    input_kind: str  # "rpm" | "pwm"
    valid: np.ndarray  # (n,) samples used
    windows: np.ndarray  # (m, 2) sample index pairs [a, b]
    excluded: dict = field(default_factory=dict)  # samples not used, by reason
    source: str = ""
    step_s: float = 0.0  # the simulator's physics step the log states, 0 for continuous physics
    omega0: np.ndarray | None = None  # (4,) rad/s, the rotor speeds measured at the first sample
    pwm: np.ndarray | None = None  # (n, 4) the logged PWM commands of a PWM log
    #: a PWM log's motor map: ``cmd`` is its line at the logged PWM (without the battery term,
    #: which :meth:`rotor_speeds` applies)
    motor_map: MotorMap | None = None

    @property
    def interval_valid(self) -> np.ndarray:
        return self.valid[:-1] & self.valid[1:]

    def rotor_speeds(
        self, tau_s: float, motor_map: MotorMap | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rotor speeds at the start and the end of every sample interval (n-1, 4), rad/s.

        The commands are ``cmd``, or for a PWM log and another ``motor_map`` that map's line at
        the logged PWM. With ``tau_s`` 0 the rotors follow the command at once (held over the
        interval); otherwise by the exact first-order lag, taken ``step_s`` later (the speeds a
        simulator step of that length acts with, see the module docstring), from the rotor
        speeds measured at the first sample where the log has them (``rpm_actual1..4``),
        else from a settled start (the rotors at the first command). A map with a battery term
        then scales the speeds by sqrt(1 + thrust_per_volt (vbat - vbat_ref_v)), as the
        simulator scales its lagged rotor speeds, with the voltage logged at each end of the
        interval (both the end's without a lag: the command steps at the sample, and the
        voltage logged at the interval's end is measured under it).
        """
        mm = self.motor_map if motor_map is None else motor_map
        if motor_map is None:
            cmd = self.cmd
        elif self.pwm is None:
            raise ValueError(f"{self.flight_id}: a motor map needs a PWM log")
        else:
            cmd = motor_map.rotor_speed_rad_s(self.pwm)
        start, end = self._lagged(cmd, tau_s)
        if mm is None or not mm.thrust_per_volt or self.vbat is None:
            return start, end
        factor = mm.rotor_speed_factor(self.vbat)[:, None]
        return start * (factor[1:] if tau_s <= 0.0 else factor[:-1]), end * factor[1:]

    def _lagged(self, cmd: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The start and end rotor speeds of :meth:`rotor_speeds` before the battery term."""
        if tau_s <= 0.0:
            u = cmd[:-1]
            return u, u
        dt = np.diff(self.t)
        decay = np.exp(-dt / tau_s)
        omega = np.empty_like(cmd)
        omega[0] = cmd[0] if self.omega0 is None else self.omega0
        for k in range(dt.size):
            omega[k + 1] = cmd[k] + (omega[k] - cmd[k]) * decay[k]
        if self.step_s <= 0.0:
            return omega[:-1], omega[1:]
        held = cmd[:-1]
        early = np.exp(-self.step_s / tau_s)
        start = held + (omega[:-1] - held) * early
        end = held + (omega[1:] - held) * early
        return start, end

    def states(self, veh: Vehicle) -> State:
        return make_state(self.p, self.v, self.R, self.w, veh, self.vbat)


def _rest_pz(log: FlightLog) -> float:
    """The pz of the drone resting on the floor: from the log's metadata (``rest_pz_m``), else
    the median pz over the first 0.3 s when the drone is still there (it starts on the
    floor), else the lowest pz.
    """
    meta = log.meta.get("rest_pz_m")
    if meta is not None:
        return float(meta)
    pz = log["pz"]
    first = log.t < 0.3
    if first.sum() >= 5 and np.ptp(pz[first]) < 0.005:
        return float(np.median(pz[first]))
    return float(np.min(pz[np.isfinite(pz)]))


def unit_hints(log: FlightLog) -> list[str]:
    """The log's unit flags as text ("pz: |values| up to 1000: mm in a metre column?").

    The loader looks at the samples that pass the checks only; when it flags nothing, all
    finite samples are looked at (values in another unit often fail every check).
    """
    flags = log.unit_flags
    if not flags:
        numeric = {
            k: v for k, v in log.extras.items() if np.issubdtype(np.asarray(v).dtype, np.number)
        }
        flags = quality.unit_flags({**numeric, **log.columns})
    return [str(u) for u in flags]


def body_rates_from_quaternions(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Body rates (rad/s) by central differences of the attitude, where a log has none."""
    R = quat_to_mat(q)
    dR = np.gradient(R, t, axis=0)
    W = np.einsum("nji,njk->nik", R, dR)  # R^T dR = [w]x
    return (
        np.stack(
            [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], axis=1
        )
        / 2.0
    )


def prepare(
    log: FlightLog,
    veh: Vehicle,
    motor_map: MotorMap,
    rest_com_height_m: float,
    window_s: float,
    min_height_m: float,
) -> FlightData:
    """Turn a checked FlightLog into regression data (see the module docstring)."""
    t = log.t
    q = log.quaternion / np.linalg.norm(log.quaternion, axis=1, keepdims=True)
    R = quat_to_mat(q)
    if log.input_kind == "rpm":
        cmd = log.rpm * (2.0 * np.pi / 60.0)
        vbat = log["vbat"] if log.has("vbat") else None
        kind = "rpm"
    else:
        vbat = log["vbat"]
        cmd = motor_map.rotor_speed_rad_s(log.pwm)
        kind = "pwm"
    p = log.position_m.copy()
    rest = _rest_pz(log)
    p[:, 2] = p[:, 2] - rest + rest_com_height_m
    v = log.velocity_m_s
    if v is None:
        v = np.gradient(p, t, axis=0)
    w = (
        log.stack("wx", "wy", "wz")
        if log.has("wx", "wy", "wz")
        else body_rates_from_quaternions(t, q)
    )

    excluded: dict[str, int] = dict(log.exclusion_counts())
    good = log.valid.copy()
    low = (p[:, 2] - rest_com_height_m) < min_height_m
    excluded["on_or_near_floor"] = int((low & good).sum())
    good &= ~low
    off = (cmd == 0).all(axis=1)  # motors stopped: on the floor (or dropping onto it)
    excluded["motors_off"] = int((off & good).sum())
    good &= ~off
    if "floor_contact" in log.extras:
        contact = np.asarray(log.extras["floor_contact"], dtype=float) > 0
        excluded["floor_contact"] = int((contact & good).sum())
        good &= ~contact
    finite = np.isfinite(np.concatenate([p, v, w, cmd], axis=1)).all(axis=1)
    if vbat is not None:
        finite &= np.isfinite(vbat)
    good &= finite
    excluded["used"] = int(good.sum())

    windows = make_windows(t, good, window_s)
    return FlightData(
        log.flight_id,
        t,
        p,
        v,
        q,
        R,
        w,
        cmd,
        vbat,
        kind,
        good,
        windows,
        excluded,
        str(log.meta.get("source", "")),
        _physics_step(log),
        _first_rotor_speeds(log),
        log.pwm if kind == "pwm" else None,
        motor_map if kind == "pwm" else None,
    )


def commands_rad_s(motor_map: MotorMap, pwm: np.ndarray, vbat: np.ndarray | None) -> np.ndarray:
    """(n, 4) commanded rotor speeds (rad/s) of PWM commands through a motor map, held from
    each sample to the next. A map with a battery term scales them by the rotor-speed factor
    sqrt(1 + thrust_per_volt (vbat - vbat_ref_v)), as the simulator does, with the voltage
    logged at the end of each sample interval (the one measured under that interval's
    command; the last sample keeps its own).
    """
    if not (motor_map.thrust_per_volt and vbat is not None):
        return motor_map.rotor_speed_rad_s(pwm)
    v = np.asarray(vbat, dtype=float)
    return motor_map.rotor_speed_rad_s(pwm, np.r_[v[1:], v[-1:]][:, None])


def _physics_step(log: FlightLog) -> float:
    """The log's ``physics_step_s`` (s), 0 where it states none; raises :class:`SysidError`
    naming the log and the field when it is not a positive number.
    """
    step = log.meta.get("physics_step_s")
    if step is None:
        return 0.0
    if isinstance(step, bool) or not isinstance(step, int | float) or not 0 < step < 1:
        raise SysidError(
            f"{log.flight_id}: metadata field 'physics_step_s' must be a positive number of "
            f"seconds below 1 (or absent), got {step!r:.40}"
        )
    return float(step)


def _first_rotor_speeds(log: FlightLog) -> np.ndarray | None:
    """(4,) rad/s: the measured rotor speeds at the log's first sample (extras
    ``rpm_actual1..4``), or None where the log has none or they are not finite.
    """
    names = [f"rpm_actual{i}" for i in range(1, 5)]
    if not all(n in log.extras for n in names):
        return None
    first = np.array([float(np.asarray(log.extras[n], dtype=float)[0]) for n in names])
    return first * (2.0 * np.pi / 60.0) if np.isfinite(first).all() else None


def make_windows(t: np.ndarray, good: np.ndarray, window_s: float) -> np.ndarray:
    """Non-overlapping windows of consecutive good samples, each ~window_s long."""
    dt = float(np.median(np.diff(t)))
    length = max(1, int(round(window_s / dt)))
    ok = good[:-1] & good[1:]
    edges = np.diff(np.concatenate(([0], ok.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    out = []
    for s, e in zip(starts, ends, strict=True):  # intervals s .. e-1 are good
        for a in range(s, e - length + 1, length):
            out.append((a, a + length))
    return np.array(out, dtype=int).reshape(-1, 2)


def window_targets(fd: FlightData) -> np.ndarray:
    """(m, 6) measured mean accelerations over the windows: [dv/dt world ; dw/dt body]."""
    a, b = fd.windows[:, 0], fd.windows[:, 1]
    T = (fd.t[b] - fd.t[a])[:, None]
    return np.concatenate([(fd.v[b] - fd.v[a]) / T, (fd.w[b] - fd.w[a]) / T], axis=1)


def window_average(fd: FlightData, start_values: np.ndarray, end_values: np.ndarray) -> np.ndarray:
    """Window means of an interval quantity given at both ends of every interval.

    ``start_values``/``end_values``: (n-1, ...) at the start and end of each sample interval;
    returns (m, ...), the mean over each window: the trapezoid, corrected to the left sum of
    the simulator's steps when the log states one (``fd.step_s``, see the module docstring).
    """
    dt = np.diff(fd.t)
    shape = (-1,) + (1,) * (start_values.ndim - 1)
    h = min(fd.step_s, float(np.min(dt))) if dt.size else 0.0
    w_start = (0.5 * (dt + h)).reshape(shape)
    w_end = (0.5 * (dt - h)).reshape(shape)
    mid = start_values * w_start + end_values * w_end
    # intervals outside every window may hold non-finite values: they must not reach the sums
    mid = np.where(fd.interval_valid.reshape(shape), mid, 0.0)
    csum = np.concatenate([np.zeros((1,) + mid.shape[1:]), np.cumsum(mid, axis=0)])
    a, b = fd.windows[:, 0], fd.windows[:, 1]
    T = (fd.t[b] - fd.t[a]).reshape((-1,) + (1,) * (start_values.ndim - 1))
    return (csum[b] - csum[a]) / T


def window_rotation(fd: FlightData) -> np.ndarray:
    """(m, 3, 3) the attitude at the middle sample of each window."""
    mid = (fd.windows[:, 0] + fd.windows[:, 1]) // 2
    return fd.R[mid]
