"""The motor-map candidate: one PWM-to-rpm slope behind the thrust, the torques and the drag.

A PWM log reaches the rotors through the motor map, rpm = rpm_const + rpm_per_pwm pwm, times
the battery's rotor-speed factor (:func:`suite.sysid.data.commands_rad_s`). When the rotors
turn slower or faster than the declared map says, every rotor-speed driven part of the model
moves together, each with its power of the rotor speed omega: the thrust kf omega^2 and the
yaw reaction km omega^2 with the square (the rotor's thrust and torque coefficients times
omega^2, Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed. 2006, ch. 2), the roll and
pitch torques (differences of thrusts times the arm) with them, and the rotor drag of Eq. 5
(Förster 2015: -K Omega_sum v) with the first power. A slope error is not a scale of the rotor
speed: omega' / omega = (c + s' pwm) / (c + s pwm) depends on the command when the intercept
c is not 0, and a thrust difference d(kf omega^2) / d pwm = 2 kf omega s moves with omega s,
so the candidate is parameterised by the slope s the set holds (the intercept is the set's).

The candidate fits s with the declared roll-pitch torque, yaw torque and drag terms held at the
set's values (:data:`HELD`, a prior of relative width :data:`HELD_SIGMA_REL`) and every other
declared term free as before, the thrust scale among them: a mass error or a payload moves the
thrust over the mass alone, and the torques and the drag, which the held terms tie to the
rotor speed, pin s. A payload read as a slope would leave the torques and the drag off by the
rotor-speed factor; a slope read as a payload leaves them to separate declared moves.

The fit: omega is affine in s (the battery factor and the first-order motor lag are linear in
the commands), so every window feature of the model is exactly a quadratic polynomial in s and
the features at three slopes give them at any slope (:class:`SlopeStacks`). s is fitted by
Gauss-Newton on the separable least squares (:func:`fit_slope`): each step solves the linear
parameters and the slope change together, the slope's column the derivative of the model with
respect to s at the current parameters, halving a step that does not lower the objective. Its
interval (:func:`slope_interval`) is the same fit on flights resampled with replacement.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from suite.params import MotorMap
from suite.sysid import fit as fit_lib

#: the declared terms the candidate holds at the set's values: the rotor-speed driven ones
#: beside the thrust scale
HELD = ("rotor_torque", "yaw_torque", "drag")
#: relative width of the prior that holds them (a noise-free flight's precision is up to
#: 1e9 times that of the declared prior of width 1: far below it, the data cannot move them)
HELD_SIGMA_REL = 1e-8
#: the plausible slope, relative to the declared map's
SLOPE_BOUNDS_REL = (0.5, 2.0)
#: the other two slopes of :class:`SlopeStacks`, relative to the first
STACK_STEP_REL = 0.1


def with_slope(mm: MotorMap, rpm_per_pwm: float) -> MotorMap:
    """The motor map with another PWM-to-rpm slope (rpm per PWM count), the rest the same."""
    return dataclasses.replace(mm, rpm_per_pwm=float(rpm_per_pwm))


def held_priors(spec: fit_lib.ModelSpec) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Priors that hold the :data:`HELD` terms of ``spec`` at the set's values."""
    out = {}
    for term in spec.terms:
        if term.name in HELD:
            mu = np.asarray(term.nominal, dtype=float)
            out[term.name] = (mu, HELD_SIGMA_REL * np.abs(mu) + 1e-300)
    return out


@dataclass
class SlopeStacks:
    """The stacked window features of a model spec at any PWM-to-rpm slope s, from those at
    s0 - d, s0, s0 + d: with u = (s - s0) / d,

        X(s) = X0 + u (X+ - X-) / 2 + u^2 (X+ - 2 X0 + X-) / 2

    (exact: every feature is a quadratic polynomial in s, see the module docstring).
    """

    s0: float
    d: float
    X0: np.ndarray  # (M, 6, P)
    Xm: np.ndarray
    Xp: np.ndarray
    r0: np.ndarray  # (M, 6) y - F0, which no slope changes
    flight: np.ndarray  # (M,) flight index per window

    @classmethod
    def build(
        cls, design: fit_lib.Design, spec: fit_lib.ModelSpec, flights, mm: MotorMap
    ) -> SlopeStacks:
        """The stacks of ``spec`` on ``flights`` about the slope of ``mm`` (features cached)."""
        s0 = float(mm.rpm_per_pwm)
        d = STACK_STEP_REL * s0
        stacks = []
        for s in (s0, s0 - d, s0 + d):
            stacks.append(
                design.stack(dataclasses.replace(spec, motor_map=with_slope(mm, s)), flights)
            )
        (X0, r0, idx), (Xm, _, _), (Xp, _, _) = stacks
        return cls(s0, d, X0, Xm, Xp, r0, idx)

    def X(self, s: float) -> np.ndarray:
        """(M, 6, P) the features at slope ``s``."""
        u = (s - self.s0) / self.d
        return self.X0 + 0.5 * u * (self.Xp - self.Xm) + 0.5 * u * u * self.curvature

    def dX(self, s: float) -> np.ndarray:
        """(M, 6, P) their derivative with respect to the slope."""
        u = (s - self.s0) / self.d
        return (0.5 * (self.Xp - self.Xm) + u * self.curvature) / self.d

    @property
    def curvature(self) -> np.ndarray:
        return self.Xp - 2.0 * self.X0 + self.Xm

    def subset(self, flights) -> SlopeStacks:
        """The stacks of the windows of some of the flights."""
        keep = np.isin(self.flight, list(flights))
        return SlopeStacks(
            self.s0,
            self.d,
            self.X0[keep],
            self.Xm[keep],
            self.Xp[keep],
            self.r0[keep],
            self.flight[keep],
        )


def objective(
    X: np.ndarray,
    r0: np.ndarray,
    theta: np.ndarray,
    scales: np.ndarray,
    spec: fit_lib.ModelSpec,
    weights: np.ndarray | None = None,
) -> float:
    """What :func:`suite.sysid.fit.solve` minimises: the scaled window SSE (weighted per
    window) plus the priors' squared deviations.
    """
    res = (fit_lib.residual(X, r0, theta) / scales[None, :]) ** 2
    per_window = res.sum(axis=1)
    data = float(per_window @ weights) if weights is not None else float(per_window.sum())
    pr, py = fit_lib.prior_rows(spec)
    return data + float(np.sum((pr @ theta - py) ** 2))


def fit_slope(
    stacks: SlopeStacks,
    spec: fit_lib.ModelSpec,
    scales: np.ndarray,
    weights: np.ndarray | None = None,
    start: float | None = None,
    iterations: int = 40,
    tol_rel: float = 1e-10,
) -> tuple[float, np.ndarray]:
    """(slope, linear parameters) minimising :func:`objective` over the slope and the spec's
    parameters: Gauss-Newton on the slope (see the module docstring), kept inside
    :data:`SLOPE_BOUNDS_REL` times the stacks' reference slope.
    """
    lo, hi = (b * stacks.s0 for b in SLOPE_BOUNDS_REL)
    r0 = stacks.r0

    def at(s: float) -> tuple[np.ndarray, float]:
        X = stacks.X(s)
        theta = fit_lib.solve(X, r0, scales, spec, weights)
        return theta, objective(X, r0, theta, scales, spec, weights)

    s = stacks.s0 if start is None else float(start)
    theta, best = at(s)
    for _ in range(iterations):
        X = stacks.X(s)
        J = np.einsum("mcp,p->mc", stacks.dX(s), theta)
        joint = fit_lib.solve(np.concatenate([X, J[:, :, None]], axis=2), r0, scales, spec, weights)
        step = float(joint[-1])
        for _halving in range(30):
            trial = float(np.clip(s + step, lo, hi))
            theta_t, value = at(trial)
            if value <= best:
                break
            step *= 0.5
        else:
            break
        moved = abs(trial - s)
        s, theta, best = trial, theta_t, value
        if moved <= tol_rel * stacks.s0:
            break
    return s, theta


def slope_interval(
    stacks: SlopeStacks,
    spec: fit_lib.ModelSpec,
    scales: np.ndarray,
    slope: float,
    draws: int,
    rng: np.random.Generator,
) -> tuple[float, float]:
    """95 % interval of the slope over flights: :func:`fit_slope` (from ``slope``) on whole
    flights resampled with replacement, ``draws`` times.
    """
    if draws < 2:
        raise ValueError(f"a slope interval needs at least 2 bootstrap draws, got {draws}")
    flights, per_window = np.unique(stacks.flight, return_inverse=True)
    out = np.empty(draws)
    for k in range(draws):
        counts = np.bincount(rng.integers(0, flights.size, flights.size), minlength=flights.size)
        out[k] = fit_slope(stacks, spec, scales, counts[per_window].astype(float), start=slope)[0]
    lo, hi = np.percentile(out, [2.5, 97.5])
    return float(lo), float(hi)
