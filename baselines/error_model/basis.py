"""The error basis of Saryazdi et al. (their Eq. 2) and the richer basis, on flight records.

A flight is known to the error model only through what the drone itself logs: times t, its
believed world velocity v_m(t) and believed attitude R_m(t) (body to world), its believed
(internal) position, and, for calibration flights, the true landing point measured afterwards.
Never the true path.

Eq. 2: P_i(p, m)(t) = p(t) + alpha int_0^t |v_m(t')| R_m(t') b_i dt', with b_i the N points of
the Fibonacci lattice (:mod:`baselines.error_model.lattice`). The model
p_true ~ P_I + sum_i c_i (P_i - P_I) predicts the error (true minus believed) as

    e(t) = alpha int_0^t |v_m| R_m (sum_i c_i b_i) dt'  =  int_0^t |v_m| R_m w dt',
    w = alpha sum_i c_i b_i   (one body-frame vector, metres of error per metre flown).

Everything this package fits is linear in a small set of *elementary* rates, 3-vectors in the
world frame evaluated at every sample:

    k = 0..2    |v_m| R_m e_k                (a body-frame drift per metre flown: Eq. 2)
    k = 3..11   R_m e_j (R_m^T v_m)_l        (j, l = 0..2: a body-frame gain, the
                                              anisotropic scale/misalignment of the body
                                              velocity; index 3 + 3 j + l)
    k = 12      t J v_m,  J v = (-v_y, v_x, 0) (a yaw error growing linearly in time)

A basis is a linear map L (13 x P) from its P coefficients c to the elementary coefficients
theta = L c: Eq. 2's spherical basis is L = [alpha B^T; 0] (B the N x 3 lattice), the
3-parameter fit L = [I_3; 0], the richer basis of part 4 L = blkdiag(alpha B^T, I_9, I_1)
(the body-frame gain and the yaw drift: the two effects the residual analysis traced, in that
order, :mod:`.residuals`). The
spherical design matrix therefore factors through the 3 columns |v_m| R_m e_k: its rank is at
most 3 for any N (docs/intrinsic.md).

Integrals are trapezoid sums over the logged samples, the same rule the live correction
applies one step at a time (:class:`IncrementalCorrection`), so that the calibration and the
onboard correction agree to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from baselines.error_model.lattice import fibonacci_sphere
from suite.dynamics.rotations import euler_to_quat, quat_to_mat

N_ELEMENTARY = 13
SPEED_ROTATION = slice(0, 3)
GAIN = slice(3, 12)
YAW = 12


class ErrorModelError(ValueError):
    """Bad input to the error model (a flight record, a basis, a fit, a model file); the
    message names the flight, field or file.
    """


# ---------------------------------------------------------------- flight records
@dataclass(frozen=True)
class Flight:
    """One flight as the drone and its operator record it (see the module docstring).

    Arrays: ``time_s`` (T,), ``velocity_m_s`` (T, 3) believed world velocity, ``rotation``
    (T, 3, 3) believed body-to-world attitude, ``internal_position_m`` (T, 3) believed path;
    ``true_end_m`` (3,) the measured landing point (calibration flights), ``true_position_m``
    (T, 3) the true path where one is known (real data with motion capture; never used by a fit).
    """

    flight_id: str
    time_s: np.ndarray
    velocity_m_s: np.ndarray
    rotation: np.ndarray
    internal_position_m: np.ndarray
    true_end_m: np.ndarray | None = None
    true_position_m: np.ndarray | None = None
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        fid = self.flight_id
        t = np.asarray(self.time_s, dtype=float)
        shapes = {"time_s": (t.shape, 1)}
        arrays = {"time_s": t}
        for name, inner in (
            ("velocity_m_s", (3,)),
            ("rotation", (3, 3)),
            ("internal_position_m", (3,)),
            ("true_position_m", (3,)),
        ):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.asarray(a, dtype=float)
            if a.ndim != 1 + len(inner) or a.shape[1:] != inner:
                raise ErrorModelError(
                    f"flight {fid!r}: {name} must have shape (T, "
                    f"{', '.join(map(str, inner))}), got {a.shape}"
                )
            arrays[name] = a
            shapes[name] = (a.shape, 0)
        if t.ndim != 1:
            raise ErrorModelError(f"flight {fid!r}: time_s must be one-dimensional")
        n = len(t)
        if n < 2:
            raise ErrorModelError(f"flight {fid!r}: needs at least 2 samples, has {n}")
        for name, a in arrays.items():
            if len(a) != n:
                raise ErrorModelError(
                    f"flight {fid!r}: mismatched lengths: time_s has {n} "
                    f"samples but {name} has {len(a)}"
                )
        for name, a in arrays.items():
            bad = ~np.isfinite(a.reshape(n, -1)).all(axis=1)
            if bad.any():
                raise ErrorModelError(
                    f"flight {fid!r}: {name} is not finite (NaN or inf) at "
                    f"{int(bad.sum())} samples, first at sample "
                    f"{int(np.argmax(bad))}"
                )
        if np.any(np.diff(t) <= 0):
            raise ErrorModelError(f"flight {fid!r}: time_s must increase strictly")
        if self.true_end_m is not None:
            e = np.asarray(self.true_end_m, dtype=float)
            if e.shape != (3,) or not np.all(np.isfinite(e)):
                raise ErrorModelError(f"flight {fid!r}: true_end_m must be 3 finite numbers")
            object.__setattr__(self, "true_end_m", e)
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @classmethod
    def from_euler(
        cls, flight_id, time_s, velocity_m_s, euler_rad, internal_position_m, **kwargs
    ) -> Flight:
        """A flight whose attitude is logged as roll, pitch, yaw (rad; R = Rz Ry Rx)."""
        e = np.asarray(euler_rad, dtype=float)
        if e.ndim != 2 or e.shape[1] != 3:
            raise ErrorModelError(
                f"flight {flight_id!r}: euler_rad must have shape (T, 3), got {e.shape}"
            )
        return cls(
            flight_id,
            time_s,
            velocity_m_s,
            quat_to_mat(euler_to_quat(e)),
            internal_position_m,
            **kwargs,
        )

    @property
    def samples(self) -> int:
        return len(self.time_s)

    @property
    def internal_end_m(self) -> np.ndarray:
        return self.internal_position_m[-1]

    @property
    def end_error_m(self) -> np.ndarray:
        """Measured landing point minus believed landing point (what calibration fits)."""
        if self.true_end_m is None:
            raise ErrorModelError(
                f"flight {self.flight_id!r} has no measured landing point "
                "(true_end_m): it cannot calibrate"
            )
        return self.true_end_m - self.internal_end_m


# ---------------------------------------------------------------- elementary features
def elementary_rates(time_s, velocity_m_s, rotation) -> np.ndarray:
    """(T, 3, 13) elementary error rates (world frame) at every sample (module docstring)."""
    v = np.asarray(velocity_m_s, dtype=float)
    R = np.asarray(rotation, dtype=float)
    t = np.asarray(time_s, dtype=float) - float(time_s[0])
    T = len(v)
    out = np.empty((T, 3, N_ELEMENTARY))
    speed = np.sqrt(np.einsum("ti,ti->t", v, v))
    out[:, :, SPEED_ROTATION] = speed[:, None, None] * R
    u = np.einsum("tij,ti->tj", R, v)  # body-frame velocity R^T v
    out[:, :, GAIN] = (R[:, :, :, None] * u[:, None, None, :]).reshape(T, 3, 9)
    out[:, 0, YAW] = -t * v[:, 1]
    out[:, 1, YAW] = t * v[:, 0]
    out[:, 2, YAW] = 0.0
    return out


def cumulative_trapezoid(values, time_s) -> np.ndarray:
    """Running trapezoid integral over the first axis, zero at the first sample."""
    f = np.asarray(values, dtype=float)
    dt = np.diff(np.asarray(time_s, dtype=float)).reshape((-1,) + (1,) * (f.ndim - 1))
    out = np.zeros_like(f)
    np.cumsum(0.5 * dt * (f[1:] + f[:-1]), axis=0, out=out[1:])
    return out


def elementary_path(flight: Flight) -> np.ndarray:
    """(T, 3, 13): the integral of every elementary rate from the start to each sample."""
    return cumulative_trapezoid(
        elementary_rates(flight.time_s, flight.velocity_m_s, flight.rotation), flight.time_s
    )


def elementary_end(flight: Flight) -> np.ndarray:
    """(3, 13): the integrals over the whole flight."""
    f = elementary_rates(flight.time_s, flight.velocity_m_s, flight.rotation)
    dt = np.diff(flight.time_s)[:, None, None]
    return (0.5 * dt * (f[1:] + f[:-1])).sum(axis=0)


# ---------------------------------------------------------------- bases
BASES = ("spherical", "body3", "rich")


@dataclass(frozen=True)
class Basis:
    """A linear error basis: ``kind`` in :data:`BASES`, N lattice points, scale alpha.

    ``spherical``: Eq. 2 on the Fibonacci lattice of N points (N coefficients).
    ``body3``: the equivalent 3-parameter fit, Eq. 2 with b = e_x, e_y, e_z (N = 3).
    ``rich``: ``spherical`` plus the 9 body-frame gain rates and the yaw-drift rate
    (N + 10 coefficients): the richer basis of part 4.
    """

    kind: str = "spherical"
    n_points: int = 500
    alpha: float = 0.05

    def __post_init__(self):
        if self.kind not in BASES:
            raise ErrorModelError(f"unknown basis {self.kind!r}; valid: {', '.join(BASES)}")
        if (
            isinstance(self.n_points, bool)
            or not isinstance(self.n_points, (int, np.integer))
            or self.n_points < 1
        ):
            raise ErrorModelError(
                f"N (lattice points) must be a whole number >= 1, got {self.n_points!r}"
            )
        if self.kind == "body3" and self.n_points != 3:
            raise ErrorModelError("the 3-parameter basis has N = 3 (the body axes)")
        if not (
            isinstance(self.alpha, (int, float)) and math.isfinite(self.alpha) and self.alpha > 0
        ):
            raise ErrorModelError(f"alpha must be a finite number > 0, got {self.alpha!r}")

    @property
    def lattice(self) -> np.ndarray:
        """(N, 3) basis directions b_i (body frame)."""
        return np.eye(3) if self.kind == "body3" else fibonacci_sphere(self.n_points)

    @property
    def size(self) -> int:
        """Number of coefficients P."""
        return self.n_points + (10 if self.kind == "rich" else 0)

    @property
    def rank_bound(self) -> int:
        """Largest possible rank of the design matrix: the unknowns the fit can determine."""
        r = min(3, int(np.linalg.matrix_rank(self.lattice)))
        return r + (10 if self.kind == "rich" else 0)

    def elementary_map(self) -> np.ndarray:
        """L (13, P): elementary coefficients theta = L c."""
        L = np.zeros((N_ELEMENTARY, self.size))
        L[SPEED_ROTATION, : self.n_points] = self.alpha * self.lattice.T
        if self.kind == "rich":
            L[GAIN.start : YAW + 1, self.n_points :] = np.eye(10)
        return L

    def design(self, flights) -> np.ndarray:
        """(3 M, P) design matrix: row block k is (P_i - P_I)(internal_k, m_k)(1) (Eq. 3-4)."""
        L = self.elementary_map()
        return np.concatenate([elementary_end(f) @ L for f in flights], axis=0)

    def describe(self) -> dict:
        return {"basis": self.kind, "N": int(self.n_points), "alpha": float(self.alpha)}


# ---------------------------------------------------------------- the collapsed model
@dataclass(frozen=True)
class LinearRate:
    """What any fitted basis collapses to: the error rate (world frame, m/s)

        de/dt = R_m (|v_m| w + G R_m^T v_m) + k t J v_m

    with ``drift_per_m_body`` w (3,), ``gain_body`` G (3, 3), ``yaw_coefficient_per_s`` k.
    """

    drift_per_m_body: np.ndarray
    gain_body: np.ndarray
    yaw_coefficient_per_s: float

    @classmethod
    def from_elementary(cls, theta) -> LinearRate:
        theta = np.asarray(theta, dtype=float)
        return cls(
            theta[SPEED_ROTATION].copy(), theta[GAIN].reshape(3, 3).copy(), float(theta[YAW])
        )

    @property
    def elementary(self) -> np.ndarray:
        return np.concatenate(
            [self.drift_per_m_body, self.gain_body.reshape(-1), [self.yaw_coefficient_per_s]]
        )

    @property
    def uses_gain(self) -> bool:
        return bool(np.any(self.gain_body != 0.0) or self.yaw_coefficient_per_s != 0.0)

    def predict_path(self, flight: Flight) -> np.ndarray:
        """(T, 3) predicted error (true minus believed) along the flight."""
        return elementary_path(flight) @ self.elementary

    def predict_end(self, flight: Flight) -> np.ndarray:
        return elementary_end(flight) @ self.elementary


class IncrementalCorrection:
    """The live correction: the predicted error, updated in O(1) at every control step.

    ``reset(v, R)`` at the first sample, then ``update(v, R, dt_s)`` at each later one, with
    ``v`` the believed velocity (m/s, world frame) and ``R`` the believed body-to-world
    rotation matrix; the attribute ``error_m`` (m, world frame) is the running trapezoid
    integral of :class:`LinearRate`'s rate (the same sum the calibration uses), and
    ``rate_m_s`` (m/s, world frame) the rate at the last sample. The state is three 3-vectors
    and the time, whatever N was.
    """

    def __init__(self, rate: LinearRate):
        self.w = np.asarray(rate.drift_per_m_body, dtype=float)
        self.G = np.asarray(rate.gain_body, dtype=float)
        self.k = float(rate.yaw_coefficient_per_s)
        self.full = rate.uses_gain
        self.error_m = np.zeros(3)
        self.rate_m_s = np.zeros(3)
        self.time_s = 0.0

    def _rate(self, v, R) -> np.ndarray:
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if not self.full:
            return R @ (speed * self.w)
        body = speed * self.w + self.G @ (v @ R)
        kt = self.k * self.time_s
        out = R @ body
        out[0] -= kt * v[1]
        out[1] += kt * v[0]
        return out

    def reset(self, v, R) -> None:
        """Starts the integral at 0 at the first sample (``v`` m/s world, ``R`` body to world)."""
        self.error_m = np.zeros(3)
        self.time_s = 0.0
        self.rate_m_s = self._rate(v, R)

    def update(self, v, R, dt_s: float) -> None:
        """Advances the integral by one trapezoid step of ``dt_s`` seconds to this sample."""
        self.time_s += dt_s
        rate = self._rate(v, R)
        self.error_m = self.error_m + (0.5 * dt_s) * (rate + self.rate_m_s)
        self.rate_m_s = rate
