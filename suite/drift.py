"""Drifting onboard estimates: airframes whose believed position wanders away from the truth.

A real Crazyflie dead-reckons its position from a body-frame velocity measurement (the Flow
deck's optical flow and ranger, the IMU) rotated into the world by its believed attitude, so its
belief accumulates errors that grow with the distance flown and depend on how it is oriented.
This module simulates that: an *airframe* is a seeded draw of hidden error parameters
(:class:`Airframe`, drawn by :func:`airframe`), and :class:`DriftingEstimator` implements the
estimator interface of :mod:`suite.estimation` with them. The truth stays the simulator's;
rewards and metrics never see the belief.

The sensor model (all vectors are 3-vectors; ``R`` the true body-to-world rotation,
``v`` the true world velocity, ``u = R^T v`` the true body-frame velocity):

    measured body velocity   u_m = A u - |u| d                                  (body frame)
    believed attitude        R_b = Rz(psi_e) R,      psi_e(t) = w_yaw t          (yaw drift)
    believed velocity        v_b = R_b u_m                                       (world frame)
    believed position        p_b = p + eps,  eps(t_k) = eps(t_{k-1}) + (v_b - v) dt + n_k
                             n_k ~ N(0, sigma_rw^2 dt I)                        (random walk)
    height (ranger fusion)   eps_z additionally relaxes to 0: - eps_z dt / tau_z

so that the error the drone does not know about, ``p - p_b``, grows at the rate
``|v| R d`` when the other effects are off: a body-frame drift of ``d`` metres per metre flown,
exactly what the spherical error basis of Saryazdi et al. (their Eq. 2) can represent. The
other effects cannot be represented by that basis (it knows only the speed and the attitude,
not the direction of motion in the body frame, nor the time):

================================  =========================  =================================
effect (field of Airframe)        unit                       default size of the draw
================================  =========================  =================================
``drift_per_m_body`` d            m per m flown, body frame  N(0, 0.03) on x and y,
                                                             N(0, 0.015) on z, per axis
``velocity_gain_body`` A          dimensionless (3, 3)       I + diag N(0, 0.05) (scale
                                                             factors) + off-diagonal N(0, 0.025)
                                                             (misalignment, rad)
``yaw_drift_rad_s`` w_yaw         rad/s                      N(0, 0.5 deg/s) (gyro z bias)
``random_walk_m_sqrt_s`` sigma_rw m per sqrt(s), per axis    0.003 (fixed; per-episode noise)
``height_time_constant_s`` tau_z  s                          0.25 (fixed)
================================  =========================  =================================

The height: a Crazyflie measures its height above the floor absolutely (the Flow deck's
time-of-flight ranger), so its vertical error does not accumulate like the horizontal one: the
estimator pulls it back to the truth with the time constant tau_z. (Without that, a belief a
few centimetres above the truth keeps a DSLPID-flown drone hovering in ground effect, never
reaching the firmware's cut-off height, and one below it slams into the floor;
docs/intrinsic.md.)
Body-frame drift along body z still reaches the world's horizontal plane whenever the drone is
tilted.

Sizes: a ``dslpid`` landing from the task's start region (1-2 m up, up to 1 m off, about
2 m of path) gathers about |d_xy| ~ 0.038 m/m x 2 m ~ 7.5 cm of representable drift, several
centimetres more from the anisotropic gain, a few millimetres from the yaw drift and ~0.8 cm
from the random walk over a 3 s flight: the uncorrected landing misses by several centimetres
more than with a perfect estimate (each effect's share is measured by ``crazyland
intrinsic``; see docs/intrinsic.md).

The model has no error from the drone's rotation (a real Flow deck's optical flow sees it and
the estimator must remove it): the body-frame errors are the same at any yaw rate, so a
spinning drone would average them out (docs/intrinsic.md, "Limits and choices"). The tasks
hold the start yaw.

The belief starts equal to the truth at the reset (the drone was placed at a surveyed point);
the yaw error starts at zero. The random walk is drawn from a generator seeded once per episode
from the task's generator, after the task's own draws, so the episode depends only on its seed
and the drift tasks start exactly where their drift-free twins do. The reported believed
velocity is ``v_b`` (the random walk is a position noise: it does not enter the velocity, so
the firmware's slow-speed motor cut-off is not triggered or blocked by noise). The believed
angular velocity is the true one plus the yaw drift rate expressed in the body frame, which is
the angular velocity of ``R_b``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from suite.estimation import PerfectEstimator

#: airframe used by a ``*_drift`` task when no ``airframe`` is given
DEFAULT_AIRFRAME = 0

#: salt of the airframe draw: the draw is ``default_rng([AIRFRAME_STREAM, airframe_id])``; a
#: change here (or in :class:`AirframeSampling`'s defaults) is a new version of the drift tasks
AIRFRAME_STREAM = 0x5A7D_2024

#: salt of the per-episode airframe draw of :class:`EpisodeAirframeEstimator` (training only):
#: ``default_rng([EPISODE_AIRFRAME_STREAM, key])``, disjoint from the numbered airframes' stream
EPISODE_AIRFRAME_STREAM = 0x5A7D_7EA1


@dataclass(frozen=True)
class AirframeSampling:
    """Standard deviations of the airframe draw (see the module docstring's table)."""

    drift_sigma_xy_m_per_m: float = 0.03
    drift_sigma_z_m_per_m: float = 0.015
    scale_sigma: float = 0.05
    misalignment_sigma_rad: float = 0.025
    yaw_drift_sigma_rad_s: float = math.radians(0.5)
    random_walk_m_sqrt_s: float = 0.003
    height_time_constant_s: float = 0.25


@dataclass(frozen=True)
class Airframe:
    """Hidden error parameters of one drone's onboard estimator (units in the names)."""

    airframe_id: int | None
    drift_per_m_body: tuple[float, float, float]
    velocity_gain_body: tuple[tuple[float, float, float], ...]
    yaw_drift_rad_s: float
    random_walk_m_sqrt_s: float
    height_time_constant_s: float = 0.25

    def __post_init__(self):
        d = np.asarray(self.drift_per_m_body, dtype=float)
        a = np.asarray(self.velocity_gain_body, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise ValueError(
                f"drift_per_m_body must be 3 finite numbers, got {self.drift_per_m_body}"
            )
        if a.shape != (3, 3) or not np.all(np.isfinite(a)):
            raise ValueError("velocity_gain_body must be a finite 3 x 3 matrix")
        if not math.isfinite(self.yaw_drift_rad_s):
            raise ValueError("yaw_drift_rad_s must be finite")
        if not (math.isfinite(self.random_walk_m_sqrt_s) and self.random_walk_m_sqrt_s >= 0):
            raise ValueError("random_walk_m_sqrt_s must be a finite number >= 0")
        if not self.height_time_constant_s > 0:
            raise ValueError("height_time_constant_s must be > 0 (math.inf: no ranger)")

    @classmethod
    def ideal(cls) -> Airframe:
        """No error at all: the belief equals the truth."""
        return cls(None, (0.0, 0.0, 0.0), ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0)), 0.0, 0.0)

    @classmethod
    def only_drift(
        cls, drift_per_m_body, airframe_id=None, height_time_constant_s: float = math.inf
    ) -> Airframe:
        """Only the representable body-frame drift (a known airframe, for tests and studies);
        by default without the ranger, so that the whole error is of Eq. 2's form.
        """
        d = tuple(float(x) for x in drift_per_m_body)
        return cls(
            airframe_id,
            d,
            ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0)),
            0.0,
            0.0,
            height_time_constant_s,
        )

    def describe(self) -> dict:
        out = asdict(self)
        out["drift_per_m_body"] = [float(x) for x in self.drift_per_m_body]
        out["velocity_gain_body"] = [[float(x) for x in row] for row in self.velocity_gain_body]
        return out


def airframe(airframe_id: int, sampling: AirframeSampling | None = None) -> Airframe:
    """The airframe with this id: a deterministic draw from ``AirframeSampling``."""
    if (
        isinstance(airframe_id, bool)
        or not isinstance(airframe_id, (int, np.integer))
        or airframe_id < 0
    ):
        raise ValueError(f"airframe must be a whole number >= 0, got {airframe_id!r}")
    rng = np.random.default_rng([AIRFRAME_STREAM, int(airframe_id)])
    return draw_airframe(rng, sampling or AirframeSampling(), int(airframe_id))


def draw_airframe(
    rng: np.random.Generator, sampling: AirframeSampling, airframe_id: int | None = None
) -> Airframe:
    """One airframe drawn from ``rng`` with the standard deviations of ``sampling`` (the draw
    of :func:`airframe`, in its order).
    """
    s = sampling
    d = rng.normal(
        0.0, [s.drift_sigma_xy_m_per_m, s.drift_sigma_xy_m_per_m, s.drift_sigma_z_m_per_m]
    )
    gain = np.eye(3) + np.diag(rng.normal(0.0, s.scale_sigma, 3))
    off = rng.normal(0.0, s.misalignment_sigma_rad, 6)
    gain[0, 1], gain[0, 2], gain[1, 0], gain[1, 2], gain[2, 0], gain[2, 1] = off
    yaw = float(rng.normal(0.0, s.yaw_drift_sigma_rad_s))
    return Airframe(
        airframe_id,
        tuple(float(x) for x in d),
        tuple(tuple(float(x) for x in row) for row in gain),
        yaw,
        float(s.random_walk_m_sqrt_s),
        float(s.height_time_constant_s),
    )


def scaled_sampling(sampling: AirframeSampling, scale: float) -> AirframeSampling:
    """``sampling`` with every error size (the standard deviations and the random walk)
    multiplied by ``scale``; the height time constant is kept.
    """
    return replace(
        sampling,
        drift_sigma_xy_m_per_m=sampling.drift_sigma_xy_m_per_m * scale,
        drift_sigma_z_m_per_m=sampling.drift_sigma_z_m_per_m * scale,
        scale_sigma=sampling.scale_sigma * scale,
        misalignment_sigma_rad=sampling.misalignment_sigma_rad * scale,
        yaw_drift_sigma_rad_s=sampling.yaw_drift_sigma_rad_s * scale,
        random_walk_m_sqrt_s=sampling.random_walk_m_sqrt_s * scale,
    )


def _velocity_error_parts(R, v, G, d, c, s, sqrt=math.sqrt):
    """v_b - v, component by component, in one fixed order of operations: the same code runs
    on scalars (one world) and on arrays with a leading world axis (``R[..., i, j]``,
    ``v[..., i]``), so both give the same bits (no matrix products, whose summation order
    numpy and BLAS choose by shape). G and d are the airframe's (3, 3) and (3,).
    """
    u0 = R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2]  # u = R^T v, body frame
    u1 = R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2]
    u2 = R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2]
    speed = sqrt(u0 * u0 + u1 * u1 + u2 * u2)  # math.sqrt or np.sqrt: both correctly rounded
    b0 = G[0][0] * u0 + G[0][1] * u1 + G[0][2] * u2 - speed * d[0]
    b1 = G[1][0] * u0 + G[1][1] * u1 + G[1][2] * u2 - speed * d[1]
    b2 = G[2][0] * u0 + G[2][1] * u1 + G[2][2] * u2 - speed * d[2]
    w0 = R[0][0] * b0 + R[0][1] * b1 + R[0][2] * b2  # w = R b, world frame
    w1 = R[1][0] * b0 + R[1][1] * b1 + R[1][2] * b2
    w2 = R[2][0] * b0 + R[2][1] * b1 + R[2][2] * b2
    return c * w0 - s * w1 - v[0], s * w0 + c * w1 - v[1], w2 - v[2]


def believed_velocity_error(R, v_m_s, gain_body, drift_per_m_body, yaw_error_rad) -> np.ndarray:
    """v_b - v (world frame, m/s) of the sensor model, for one state (pure function):
    v_b = Rz(yaw error) R (G R^T v - |v| d).

    ``R`` (3, 3) true body-to-world rotation; ``v_m_s`` (3,) true world velocity; the rest as in
    :class:`Airframe`; ``yaw_error_rad`` the current believed-minus-true yaw.
    """
    R = np.asarray(R, dtype=float).tolist()
    v = np.asarray(v_m_s, dtype=float).tolist()
    c, s = math.cos(yaw_error_rad), math.sin(yaw_error_rad)
    return np.array(
        _velocity_error_parts(
            R,
            v,
            np.asarray(gain_body, dtype=float).tolist(),
            np.asarray(drift_per_m_body, dtype=float).tolist(),
            c,
            s,
        )
    )


class DriftingEstimator:
    """The belief of an airframe with hidden errors (see the module docstring).

    Implements :mod:`suite.estimation`'s interface: ``reset(truth, random)`` at the episode's
    start and ``update(truth, dt_s)`` every inner-loop period (100 Hz).
    """

    name = "drift"

    def __init__(self, frame: Airframe):
        self.airframe = frame
        # the airframe's gain and drift as nested lists: the scalar path of
        # _velocity_error_parts, every inner-loop period
        self._G = [[float(x) for x in row] for row in frame.velocity_gain_body]
        self._d = [float(x) for x in frame.drift_per_m_body]
        self.position_m = np.zeros(3)
        self.velocity_m_s = np.zeros(3)
        self.quaternion = np.array([1.0, 0.0, 0.0, 0.0])
        self.euler_rad = np.zeros(3)
        self.angular_velocity_rad_s = np.zeros(3)
        self.error_m = np.zeros(3)  # believed minus true position, world frame
        self.yaw_error_rad = 0.0
        self.time_s = 0.0
        self._noise = np.random.default_rng(0)

    def reset(self, truth, random) -> None:
        self.error_m = np.zeros(3)
        self.yaw_error_rad = 0.0
        self.time_s = 0.0
        # one draw from the task's generator, after all of the task's own draws
        self._noise = np.random.default_rng(int(random.randint(0, 2**31 - 1)))
        self._read(truth, np.zeros(3))

    def update(self, truth, dt_s: float) -> None:
        fr = self.airframe
        self.time_s += dt_s
        self.yaw_error_rad += fr.yaw_drift_rad_s * dt_s
        psi = self.yaw_error_rad
        rate = np.array(
            _velocity_error_parts(
                truth.rotation.tolist(),
                truth.velocity_m_s.tolist(),
                self._G,
                self._d,
                math.cos(psi),
                math.sin(psi),
            )
        )
        self.error_m = self.error_m + rate * dt_s
        if fr.random_walk_m_sqrt_s > 0.0:
            self.error_m += (
                fr.random_walk_m_sqrt_s * math.sqrt(dt_s) * self._noise.standard_normal(3)
            )
        self.error_m[2] -= self.error_m[2] * min(1.0, dt_s / fr.height_time_constant_s)
        self._read(truth, rate)

    def _read(self, truth, velocity_error) -> None:
        psi = self.yaw_error_rad
        self.position_m = truth.position_m + self.error_m
        self.velocity_m_s = truth.velocity_m_s + velocity_error
        q = truth.quaternion
        if psi == 0.0:
            self.quaternion = q
            self.euler_rad = truth.euler_rad
            self.angular_velocity_rad_s = truth.angular_velocity_rad_s
            return
        c, s = math.cos(psi / 2), math.sin(psi / 2)  # Rz(psi) (x) q, (w, x, y, z)
        self.quaternion = np.array(
            [c * q[0] - s * q[3], c * q[1] - s * q[2], c * q[2] + s * q[1], c * q[3] + s * q[0]]
        )
        e = truth.euler_rad
        yaw = (float(e[2]) + psi + math.pi) % (2 * math.pi) - math.pi  # Python's float %
        self.euler_rad = np.array([e[0], e[1], yaw])
        R = truth.rotation  # the yaw drift rate, world z, in the body frame
        rate = self.airframe.yaw_drift_rad_s
        self.angular_velocity_rad_s = truth.angular_velocity_rad_s + rate * R[2, :]

    def describe(self) -> dict:
        return {
            "estimator": self.name,
            "airframe": self.airframe.airframe_id,
            "airframe_parameters": self.airframe.describe(),
        }

    def vectorized(self, n: int) -> VectorDriftingEstimator:
        """This airframe's estimator for n worlds (:mod:`suite.batched.vector`), bit for bit."""
        return VectorDriftingEstimator(self.airframe, n)


class _VectorBelief:
    """The belief of n worlds, each with its own airframe parameters (per-world arrays with a
    leading world axis) or with none (``exact``: the belief is the truth, as
    :class:`suite.estimation.PerfectEstimator`). The drifting worlds run the arithmetic of
    :class:`DriftingEstimator` in its order (:func:`_velocity_error_parts`; the trigonometry
    and the yaw wrap per world with ``math``; one noise generator per world), so that each
    world gives the one-world estimator's bits.
    """

    def __init__(self, n: int):
        self.gain = np.tile(np.eye(3), (n, 1, 1))
        self.drift = np.zeros((n, 3))
        self.yaw_rate = np.zeros(n)
        self.walk = np.zeros(n)
        self.tau_z = np.full(n, math.inf)
        self.exact = np.zeros(n, dtype=bool)
        # (G entries, d entries, yaw rate, walk, tau_z) as scalars when every world has the
        # same airframe (set by the subclass), else None: the per-world arrays are gathered
        self._shared: tuple | None = None
        self.error = np.zeros((n, 3))
        self.yaw_error = np.zeros(n)
        self.time_s = np.zeros(n)
        self.noise = [np.random.default_rng(0) for _ in range(n)]
        self.pos, self.vel = np.zeros((n, 3)), np.zeros((n, 3))
        self.quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.eul, self.angvel = np.zeros((n, 3)), np.zeros((n, 3))

    def _set_airframe(self, i: int, frame: Airframe) -> None:
        self.gain[i] = np.asarray(frame.velocity_gain_body, dtype=float)
        self.drift[i] = np.asarray(frame.drift_per_m_body, dtype=float)
        self.yaw_rate[i] = frame.yaw_drift_rad_s
        self.walk[i] = frame.random_walk_m_sqrt_s
        self.tau_z[i] = frame.height_time_constant_s

    def _copy(self, i: int, one) -> None:
        """World i's belief from a one-world estimator just reset."""
        self.pos[i], self.vel[i], self.quat[i] = (one.position_m, one.velocity_m_s, one.quaternion)
        self.eul[i], self.angvel[i] = one.euler_rad, one.angular_velocity_rad_s

    def update(self, rows: np.ndarray, truth, dt_s: float) -> None:
        ex = self.exact[rows]
        if ex.any():
            r = rows[ex]
            self.pos[r], self.vel[r], self.quat[r] = (
                truth.position_m[ex],
                truth.velocity_m_s[ex],
                truth.quaternion[ex],
            )
            self.eul[r], self.angvel[r] = truth.euler_rad[ex], truth.angular_velocity_rad_s[ex]
            if ex.all():
                return
            dm = ~ex
            self._drift(
                rows[dm],
                truth.rotation[dm],
                truth.velocity_m_s[dm],
                truth.position_m[dm],
                truth.quaternion[dm],
                truth.euler_rad[dm],
                truth.angular_velocity_rad_s[dm],
                dt_s,
            )
            return
        self._drift(
            rows,
            truth.rotation,
            truth.velocity_m_s,
            truth.position_m,
            truth.quaternion,
            truth.euler_rad,
            truth.angular_velocity_rad_s,
            dt_s,
        )

    def _drift(self, rows, R, v, p, q, e, w, dt_s: float) -> None:
        """One inner-loop period of the drifting worlds ``rows`` (their true rotation ``R``,
        velocity ``v``, position ``p``, quaternion ``q``, Euler angles ``e``, body angular
        velocity ``w``).
        """
        self.time_s[rows] += dt_s
        shared = self._shared
        if shared is not None:  # one airframe: its scalars broadcast over the worlds
            Gij, di, yaw_rate, walk, tau_z = shared
        else:
            G, d = self.gain[rows], self.drift[rows]
            Gij = [[G[:, i, j] for j in range(3)] for i in range(3)]
            di = [d[:, 0], d[:, 1], d[:, 2]]
            yaw_rate, walk, tau_z = self.yaw_rate[rows], self.walk[rows], self.tau_z[rows]
        psi = self.yaw_error[rows] + yaw_rate * dt_s
        self.yaw_error[rows] = psi
        c = np.array([math.cos(x) for x in psi.tolist()])
        s = np.array([math.sin(x) for x in psi.tolist()])
        Rij = [[R[:, i, j] for j in range(3)] for i in range(3)]
        vi = [v[:, 0], v[:, 1], v[:, 2]]
        rate = np.stack(_velocity_error_parts(Rij, vi, Gij, di, c, s, np.sqrt), axis=1)
        err = self.error[rows] + rate * dt_s
        if shared is not None:
            if walk > 0.0:
                draws = np.stack([self.noise[i].standard_normal(3) for i in rows])
                err += (walk * math.sqrt(dt_s)) * draws
        else:
            noisy = walk > 0.0
            if noisy.any():
                k = walk[noisy] * math.sqrt(dt_s)
                draws = np.stack([self.noise[i].standard_normal(3) for i in rows[noisy]])
                err[noisy] += k[:, None] * draws
        err[:, 2] -= err[:, 2] * np.minimum(1.0, dt_s / tau_z)
        self.error[rows] = err
        self.pos[rows] = p + err
        self.vel[rows] = v + rate
        zero = psi == 0.0
        if zero.any():
            z = rows[zero]
            self.quat[z], self.eul[z] = q[zero], e[zero]
            self.angvel[z] = w[zero]
        nz = ~zero
        if nz.any():
            r = rows[nz]
            ch = np.array([math.cos(x / 2) for x in psi[nz].tolist()])
            sh = np.array([math.sin(x / 2) for x in psi[nz].tolist()])
            qn = q[nz]
            self.quat[r] = np.stack(
                [
                    ch * qn[:, 0] - sh * qn[:, 3],
                    ch * qn[:, 1] - sh * qn[:, 2],
                    ch * qn[:, 2] + sh * qn[:, 1],
                    ch * qn[:, 3] + sh * qn[:, 0],
                ],
                axis=1,
            )
            en = e[nz]
            yaw = [
                (a + b + math.pi) % (2 * math.pi) - math.pi
                for a, b in zip(en[:, 2].tolist(), psi[nz].tolist(), strict=True)
            ]
            self.eul[r] = np.stack([en[:, 0], en[:, 1], np.array(yaw)], axis=1)
            rate_nz = yaw_rate if shared is not None else yaw_rate[nz][:, None]
            self.angvel[r] = w[nz] + rate_nz * R[nz][:, 2, :]

    def belief(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        return (self.pos[rows], self.vel[rows], self.quat[rows], self.eul[rows], self.angvel[rows])


class VectorDriftingEstimator(_VectorBelief):
    """:class:`DriftingEstimator` for n worlds of one airframe (:class:`_VectorBelief`, every
    world with the same parameters). ``tests/test_vector.py`` compares whole episodes with the
    one-world path.
    """

    def __init__(self, frame: Airframe, n: int):
        super().__init__(n)
        self.airframe = frame
        self._one = DriftingEstimator(frame)
        self.describe = self._one.describe
        for i in range(n):
            self._set_airframe(i, frame)
        self._shared = (
            self._one._G,  # noqa: SLF001 - the same airframe's scalars
            self._one._d,  # noqa: SLF001
            frame.yaw_drift_rad_s,
            frame.random_walk_m_sqrt_s,
            frame.height_time_constant_s,
        )

    def reset(self, i: int, truth_i, random) -> None:
        one = self._one
        one.reset(truth_i, random)
        self.error[i] = one.error_m
        self.yaw_error[i] = one.yaw_error_rad
        self.time_s[i] = one.time_s
        self.noise[i] = one._noise  # noqa: SLF001 - the generator the reset drew
        self._copy(i, one)


class EpisodeAirframeEstimator:
    """A drifting belief whose airframe is drawn afresh at every episode's reset (training
    only: no task builds it; the SAC trainer's ``env.drift_scale_range``).

    At the reset, after all of the task's own draws, the episode's generator gives, in this
    order, the size scale ``k ~ U(lo, hi)`` (no draw when ``lo == hi``), a key of the airframe
    draw (:func:`draw_airframe` from ``default_rng([EPISODE_AIRFRAME_STREAM, key])`` with
    :func:`scaled_sampling` of ``sampling`` by ``k``), and then, for ``k > 0``, the noise
    seed of :class:`DriftingEstimator`'s reset. With ``k == 0`` the episode's belief is
    :class:`suite.estimation.PerfectEstimator`'s (the truth, bit for bit).
    """

    name = "drift_per_episode"

    def __init__(self, scale_range: tuple[float, float], sampling: AirframeSampling | None = None):
        lo, hi = (float(x) for x in scale_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
            raise ValueError(f"drift scale range must be 0 <= lo <= hi, got {scale_range!r}")
        self.scale_range = (lo, hi)
        self.sampling = sampling or AirframeSampling()
        self.scale = 0.0  # this episode's size scale
        self.airframe: Airframe | None = None  # this episode's airframe (None: k == 0)
        self.inner: DriftingEstimator | PerfectEstimator = PerfectEstimator()
        self._read()

    def draw(self, random) -> tuple[float, Airframe | None]:
        """The episode's scale and airframe (None for scale 0) from its generator."""
        lo, hi = self.scale_range
        scale = lo if lo == hi else float(random.uniform(lo, hi))
        key = int(random.randint(0, 2**31 - 1))
        if scale == 0.0:
            return scale, None
        rng = np.random.default_rng([EPISODE_AIRFRAME_STREAM, key])
        return scale, draw_airframe(rng, scaled_sampling(self.sampling, scale))

    def reset(self, truth, random) -> None:
        self.scale, self.airframe = self.draw(random)
        self.inner = (
            PerfectEstimator() if self.airframe is None else DriftingEstimator(self.airframe)
        )
        self.inner.reset(truth, random)
        self._read()

    def update(self, truth, dt_s: float) -> None:
        self.inner.update(truth, dt_s)
        self._read()

    def _read(self) -> None:
        """The believed state: the episode's inner estimator's (world frame; body angular
        velocity).
        """
        b = self.inner
        self.position_m, self.velocity_m_s, self.quaternion = (
            b.position_m,
            b.velocity_m_s,
            b.quaternion,
        )
        self.euler_rad, self.angular_velocity_rad_s = b.euler_rad, b.angular_velocity_rad_s

    def describe(self) -> dict:
        return {
            "estimator": self.name,
            "drift_scale_range": list(self.scale_range),
            "sampling": asdict(self.sampling),
        }

    def vectorized(self, n: int) -> VectorEpisodeAirframeEstimator:
        """This estimator for n worlds (:mod:`suite.batched.vector`), world for world bit for
        bit.
        """
        return VectorEpisodeAirframeEstimator(self.scale_range, self.sampling, n)


class VectorEpisodeAirframeEstimator(_VectorBelief):
    """:class:`EpisodeAirframeEstimator` for n worlds: each world's reset draws its airframe
    with the one-world code, and the worlds drift together (:class:`_VectorBelief`).
    """

    def __init__(self, scale_range: tuple[float, float], sampling: AirframeSampling, n: int):
        super().__init__(n)
        self._one = EpisodeAirframeEstimator(scale_range, sampling)
        self.describe = self._one.describe
        self.scale = np.zeros(n)  # each world's episode size scale

    def reset(self, i: int, truth_i, random) -> None:
        one = self._one
        one.reset(truth_i, random)
        self.scale[i] = one.scale
        inner = one.inner
        self.exact[i] = one.airframe is None
        if isinstance(inner, DriftingEstimator):
            self._set_airframe(i, inner.airframe)
            self.error[i] = inner.error_m
            self.yaw_error[i] = inner.yaw_error_rad
            self.time_s[i] = inner.time_s
            self.noise[i] = inner._noise  # noqa: SLF001 - the generator the reset drew
        self._copy(i, inner)
