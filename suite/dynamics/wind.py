"""Gaussian-vortex wind, the paper's Eq. 6-7, as pure vectorized functions.

One vortex centred at c with radius r (m) turns about the vertical axis through c:

    f(d, r) = exp(-|d|^2 / (2 r^2)) * (-d_y, d_x, 0),        d = x - c        (Eq. 6)
    W(x, t) = sum_i s_i * w_max * f(x - c_i(t), r_i),         s_i = (-1)^o_i   (Eq. 7)

``w_max`` multiplies a length, so it is a rate (1/s): on the vortex's own horizontal plane its
speed is w_max * rho * exp(-rho^2 / (2 r^2)) at distance rho from the axis, largest at rho = r,
where it is w_max * r * exp(-1/2) (m/s). The field is divergence-free (it has no z component
and its horizontal part is the curl of a scalar).

Vortex centres drift at a constant velocity: c_i(t) = c_i0 + u_i t (world frame, m, m/s).
The task samples counts, centres, drift velocities, radii and signs from its seeded random
generator at every episode (:func:`sample`); nothing here draws random numbers itself.

The C plugin (suite/csrc/quadrotor.c, ``wind_at``) evaluates the same field at the drone in
every physics substep; tests hold the two to each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EXP_HALF = float(np.exp(-0.5))


def vortex_field(points, centers, radii, signs, w_max) -> np.ndarray:
    """Wind velocity (m/s, world frame) of Gaussian vortices at world points.

    Args:
      points: (n, 3) or (3,) world positions, m.
      centers: (k, 3) vortex centres at the time of evaluation, m.
      radii: (k,) vortex radii r_i, m (> 0).
      signs: (k,) turning directions s_i = (-1)^o_i, +1 counter-clockwise seen from above.
      w_max: scalar or (k,) rate, 1/s.

    Returns:
      (n, 3) wind velocities, or (3,) for a single point; zeros when there are no vortices.
    """
    pts = np.asarray(points, dtype=float)
    single = pts.ndim == 1
    pts = np.atleast_2d(pts)
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    r = np.asarray(radii, dtype=float).reshape(-1)
    s = np.asarray(signs, dtype=float).reshape(-1)
    if not (len(c) == len(r) == len(s)):
        raise ValueError(
            f"centers ({len(c)}), radii ({len(r)}) and signs ({len(s)}) "
            "must have one entry per vortex"
        )
    if np.any(r <= 0):
        raise ValueError("vortex radii must be positive (m)")
    amp = s * np.broadcast_to(np.asarray(w_max, dtype=float), s.shape)
    d = pts[:, None, :] - c[None, :, :]  # (n, k, 3)
    g = amp[None, :] * np.exp(-np.einsum("nki,nki->nk", d, d) / (2.0 * r[None, :] ** 2))
    out = np.zeros_like(pts)
    out[:, 0] = -(d[:, :, 1] * g).sum(axis=1)
    out[:, 1] = (d[:, :, 0] * g).sum(axis=1)
    return out[0] if single else out


def vortex_centers(centers0, drift_m_s, t_s: float) -> np.ndarray:
    """Centres at time t (s) of vortices that start at ``centers0`` and drift at constant speed."""
    return np.asarray(centers0, dtype=float) + np.asarray(drift_m_s, dtype=float) * float(t_s)


def peak_speed_m_s(w_max: float, radius_m) -> np.ndarray:
    """Largest speed of one vortex, at distance r from its axis on its own plane (m/s)."""
    return float(w_max) * np.asarray(radius_m, dtype=float) * EXP_HALF


@dataclass(frozen=True)
class VortexSampling:
    """How a task draws the vortices of an episode (all ranges inclusive, uniform).

    The defaults give 2-5 vortices of radius 0.5-2.0 m, centred anywhere in the flight domain,
    drifting horizontally at up to 0.2 m/s per axis. With the paper's w_max in [0, 2] 1/s a
    single vortex then peaks at w_max * r * exp(-1/2): 0.30 m/s per 1/s of w_max at the
    smallest radius and 1.21 m/s per 1/s at the largest (see :func:`intensity_table`).
    Why the radii reach 2 m (smaller vortices barely move a landing, as Eq. 5's drag is
    small at hover): docs/design.md.
    """

    count_min: int = 2
    count_max: int = 5
    radius_min_m: float = 0.5
    radius_max_m: float = 2.0
    drift_max_m_s: float = 0.2
    domain_min_m: tuple[float, float, float] = (-1.5, -1.5, 0.0)
    domain_max_m: tuple[float, float, float] = (1.5, 1.5, 2.5)


@dataclass(frozen=True)
class Vortices:
    """One episode's vortices (world frame). ``amplitude`` is s_i * w_max (1/s)."""

    centers0_m: np.ndarray  # (k, 3)
    drift_m_s: np.ndarray  # (k, 3)
    radii_m: np.ndarray  # (k,)
    signs: np.ndarray  # (k,)
    w_max: float

    @property
    def count(self) -> int:
        """The number of vortices."""
        return len(self.radii_m)

    def centers(self, t_s: float) -> np.ndarray:
        """Vortex centres (m, world) at time ``t_s``."""
        return vortex_centers(self.centers0_m, self.drift_m_s, t_s)

    def velocity(self, points, t_s: float) -> np.ndarray:
        """Wind velocity (m/s, world) at (n, 3) world points at time ``t_s``."""
        return vortex_field(points, self.centers(t_s), self.radii_m, self.signs, self.w_max)

    @staticmethod
    def none() -> Vortices:
        """No vortices: calm air."""
        z = np.zeros((0, 3))
        return Vortices(z, z.copy(), np.zeros(0), np.zeros(0), 0.0)


def _integer(rng, lo: int, hi: int) -> int:
    """A uniform integer in [lo, hi] from a RandomState (dm_control's) or a Generator."""
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(lo, hi + 1))
    return int(rng.randint(lo, hi + 1))


def sample(
    rng: np.random.RandomState | np.random.Generator,
    w_max: float,
    cfg: VortexSampling = VortexSampling(),
) -> Vortices:
    """Draw an episode's vortices from the task's random generator.

    With w_max == 0 no vortex is drawn (calm air) and the generator is not advanced, so calm
    episodes with the same seed start identically whatever the vortex settings are.
    """
    if w_max < 0:
        raise ValueError(f"w_max must be >= 0 (1/s), got {w_max}")
    if w_max == 0:
        return Vortices.none()
    k = _integer(rng, cfg.count_min, cfg.count_max)
    lo = np.asarray(cfg.domain_min_m)
    hi = np.asarray(cfg.domain_max_m)
    centers = lo + (hi - lo) * rng.uniform(size=(k, 3))
    drift = np.zeros((k, 3))
    drift[:, :2] = rng.uniform(-cfg.drift_max_m_s, cfg.drift_max_m_s, size=(k, 2))
    radii = rng.uniform(cfg.radius_min_m, cfg.radius_max_m, size=k)
    signs = np.where(rng.uniform(size=k) < 0.5, -1.0, 1.0)
    return Vortices(centers, drift, radii, signs, float(w_max))


def intensity_table(w_max_values, cfg: VortexSampling = VortexSampling()) -> list[dict]:
    """Peak single-vortex speed (m/s) at each intensity, for the smallest and largest radius."""
    return [
        {
            "w_max_per_s": float(w),
            "peak_speed_min_radius_m_s": float(peak_speed_m_s(w, cfg.radius_min_m)),
            "peak_speed_max_radius_m_s": float(peak_speed_m_s(w, cfg.radius_max_m)),
        }
        for w in w_max_values
    ]
