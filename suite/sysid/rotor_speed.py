"""The motor-map candidate: one PWM-to-rpm line behind the thrust, the torques and the drag.

A PWM log reaches the rotors through the motor map, rpm = rpm_const + rpm_per_pwm pwm, times
the battery's rotor-speed factor (:meth:`suite.sysid.data.FlightData.rotor_speeds`). When the rotors
turn slower or faster than the declared map says, every rotor-speed driven part of the model
moves together, each with its power of the rotor speed omega: the thrust kf omega^2 and the
yaw reaction km omega^2 with the square (the rotor's thrust and torque coefficients times
omega^2, Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed. 2006, ch. 2), the roll and
pitch torques (differences of thrusts times the arm) with them, and the rotor drag of Eq. 5
(Förster 2015: -K Omega_sum v) with the first power. A slope error is not a scale of the rotor
speed: omega' / omega = (c + s' pwm) / (c + s pwm) depends on the command when the intercept
c is not 0, and a thrust difference d(kf omega^2) / d pwm = 2 kf omega s moves with omega s,
so the candidate is parameterised by what the set holds: the slope s, and the intercept c
when the held-out flights support it.

The candidate fits the line with the declared roll-pitch torque, yaw torque and drag terms
held at the set's values (:data:`HELD`, a prior of relative width :data:`HELD_SIGMA_REL`) and
every other declared term free as before, the thrust scale among them: a mass error or a
payload moves the thrust over the mass alone, and the torques and the drag, which the held
terms tie to the rotor speed, pin the line. A payload read as a slope would leave the torques
and the drag off by the rotor-speed factor; a slope read as a payload leaves them to separate
declared moves.

The fit: omega is affine in the line's intercept c and slope s (the battery factor and the
first-order motor lag are linear in the commands), so every window feature of the model is
exactly a quadratic polynomial in (c, s) and the features at a few lines give them at any line
(:class:`MapStacks`). The line is fitted by Gauss-Newton on the separable least squares
(:func:`fit_line`): each step solves the linear parameters and the line's change together, the
line's columns the derivatives of the model with respect to c and s at the current
parameters, halving a step that does not lower the objective. Its interval
(:func:`line_interval`) is the same fit on flights resampled with replacement. The slope alone
(:data:`SLOPE`) or the intercept with it (:data:`SLOPE_AND_INTERCEPT`): the search decides on
held-out flights (:meth:`suite.sysid.trace.Scorer.score`).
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
#: the steps of :class:`MapStacks` from the declared line, relative to its slope (and to its
#: intercept, at least 1,000 rpm)
STACK_STEP_REL = 0.1


def held_priors(spec: fit_lib.ModelSpec) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Priors that hold the :data:`HELD` terms of ``spec`` at the set's values."""
    out = {}
    for term in spec.terms:
        if term.name in HELD:
            mu = np.asarray(term.nominal, dtype=float)
            out[term.name] = (mu, HELD_SIGMA_REL * np.abs(mu) + 1e-300)
    return out


#: the motor map's line parameters the candidate can fit, as :class:`MotorMap` names them
SLOPE = ("rpm_per_pwm",)
SLOPE_AND_INTERCEPT = ("rpm_const", "rpm_per_pwm")


def with_line(mm: MotorMap, names: tuple[str, ...], values) -> MotorMap:
    """The motor map with the named line parameters (``rpm_const`` rpm, ``rpm_per_pwm`` rpm
    per PWM count) set to ``values``, the rest the same.
    """
    return dataclasses.replace(mm, **{n: float(v) for n, v in zip(names, values, strict=True)})


def line_bounds(mm: MotorMap, names: tuple[str, ...]) -> np.ndarray:
    """(k, 2) the plausible range of each named line parameter about the declared map: the
    slope within :data:`SLOPE_BOUNDS_REL` of the declared one; the intercept from 0 (below,
    a command near the firmware's minimum could ask for a negative speed) to twice the
    declared one (at least 1,000 rpm).
    """
    out = []
    for n in names:
        if n == "rpm_per_pwm":
            out.append([b * mm.rpm_per_pwm for b in SLOPE_BOUNDS_REL])
        else:
            out.append([0.0, max(2.0 * mm.rpm_const, 1000.0)])
    return np.array(out)


@dataclass
class MapStacks:
    """The stacked window features of a model spec at any values x of the motor map's line
    parameters ``names`` (the slope, or the intercept and the slope), from those at x0, at
    x0 +- d_i e_i and at x0 + d_i e_i + d_j e_j: with u_i = (x_i - x0_i) / d_i,

        X(x) = X0 + sum_i [u_i (X_i+ - X_i-) / 2 + u_i^2 (X_i+ - 2 X0 + X_i-) / 2]
                  + sum_{i<j} u_i u_j (X_ij - X_i+ - X_j+ + X0)

    (exact: every feature is a quadratic polynomial in the intercept and the slope, see the
    module docstring).
    """

    names: tuple[str, ...]
    x0: np.ndarray  # (k,)
    d: np.ndarray  # (k,)
    X0: np.ndarray  # (M, 6, P)
    Xm: list[np.ndarray]  # per parameter, at x0 - d_i e_i
    Xp: list[np.ndarray]  # at x0 + d_i e_i
    Xc: dict[tuple[int, int], np.ndarray]  # (i, j), i < j: at x0 + d_i e_i + d_j e_j
    r0: np.ndarray  # (M, 6) y - F0, which no motor map changes
    flight: np.ndarray  # (M,) flight index per window

    @classmethod
    def build(
        cls,
        design: fit_lib.Design,
        spec: fit_lib.ModelSpec,
        flights,
        mm: MotorMap,
        names: tuple[str, ...] = SLOPE,
    ) -> MapStacks:
        """The stacks of ``spec`` on ``flights`` about the line of ``mm`` (features cached)."""
        x0 = np.array([getattr(mm, n) for n in names], dtype=float)
        d = np.array(
            [
                STACK_STEP_REL * (x if n == "rpm_per_pwm" else max(abs(x), 1000.0))
                for n, x in zip(names, x0, strict=True)
            ]
        )

        def at(x):
            at_x = dataclasses.replace(spec, motor_map=with_line(mm, names, x))
            return design.stack(at_x, flights, cache=False)

        X0, r0, idx = at(x0)
        k = len(names)
        eye = np.eye(k)
        Xm = [at(x0 - d[i] * eye[i])[0] for i in range(k)]
        Xp = [at(x0 + d[i] * eye[i])[0] for i in range(k)]
        Xc = {
            (i, j): at(x0 + d[i] * eye[i] + d[j] * eye[j])[0]
            for i in range(k)
            for j in range(i + 1, k)
        }
        return cls(tuple(names), x0, d, X0, Xm, Xp, Xc, r0, idx)

    def _u(self, x) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.x0) / self.d

    def X(self, x) -> np.ndarray:
        """(M, 6, P) the features at line parameters ``x``."""
        u = self._u(x)
        out = self.X0.copy()
        for i in range(len(self.names)):
            out += 0.5 * u[i] * (self.Xp[i] - self.Xm[i]) + 0.5 * u[i] ** 2 * self._curv(i)
        for (i, j), Xij in self.Xc.items():
            out += u[i] * u[j] * self._cross(i, j, Xij)
        return out

    def dX(self, x) -> list[np.ndarray]:
        """Per line parameter, (M, 6, P) the derivative of the features with respect to it."""
        u = self._u(x)
        out = []
        for i in range(len(self.names)):
            g = 0.5 * (self.Xp[i] - self.Xm[i]) + u[i] * self._curv(i)
            for (a, b), Xab in self.Xc.items():
                if i in (a, b):
                    g = g + u[b if i == a else a] * self._cross(a, b, Xab)
            out.append(g / self.d[i])
        return out

    def _curv(self, i: int) -> np.ndarray:
        return self.Xp[i] - 2.0 * self.X0 + self.Xm[i]

    def _cross(self, i: int, j: int, Xij: np.ndarray) -> np.ndarray:
        return Xij - self.Xp[i] - self.Xp[j] + self.X0

    def only(self, names: tuple[str, ...]) -> MapStacks:
        """The stacks of some of the line parameters, the others at their reference values."""
        keep = [self.names.index(n) for n in names]
        return MapStacks(
            tuple(names),
            self.x0[keep],
            self.d[keep],
            self.X0,
            [self.Xm[i] for i in keep],
            [self.Xp[i] for i in keep],
            {
                (keep.index(i), keep.index(j)): x
                for (i, j), x in self.Xc.items()
                if i in keep and j in keep
            },
            self.r0,
            self.flight,
        )

    def subset(self, flights) -> MapStacks:
        """The stacks of the windows of some of the flights."""
        keep = np.isin(self.flight, list(flights))
        return MapStacks(
            self.names,
            self.x0,
            self.d,
            self.X0[keep],
            [x[keep] for x in self.Xm],
            [x[keep] for x in self.Xp],
            {k: x[keep] for k, x in self.Xc.items()},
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


def fit_line(
    stacks: MapStacks,
    spec: fit_lib.ModelSpec,
    scales: np.ndarray,
    bounds: np.ndarray,
    weights: np.ndarray | None = None,
    start=None,
    iterations: int = 40,
    tol_rel: float = 1e-10,
) -> tuple[np.ndarray, np.ndarray]:
    """(line parameters, linear parameters) minimising :func:`objective` over the stacks'
    line parameters and the spec's parameters: Gauss-Newton (see the module docstring),
    kept within ``bounds`` ((k, 2), :func:`line_bounds`).
    """
    r0 = stacks.r0

    def at(x: np.ndarray) -> tuple[np.ndarray, float]:
        X = stacks.X(x)
        theta = fit_lib.solve(X, r0, scales, spec, weights)
        return theta, objective(X, r0, theta, scales, spec, weights)

    x = stacks.x0.copy() if start is None else np.array(start, dtype=float)
    theta, best = at(x)
    for _ in range(iterations):
        J = [np.einsum("mcp,p->mc", g, theta)[:, :, None] for g in stacks.dX(x)]
        joint = fit_lib.solve(np.concatenate([stacks.X(x), *J], axis=2), r0, scales, spec, weights)
        step = joint[-len(J) :]
        for _halving in range(30):
            trial = np.clip(x + step, bounds[:, 0], bounds[:, 1])
            theta_t, value = at(trial)
            if value <= best:
                break
            step = 0.5 * step
        else:
            break
        moved = np.abs(trial - x)
        x, theta, best = trial, theta_t, value
        if np.all(moved <= tol_rel * np.abs(stacks.d / STACK_STEP_REL)):
            break
    return x, theta


def line_interval(
    stacks: MapStacks,
    spec: fit_lib.ModelSpec,
    scales: np.ndarray,
    bounds: np.ndarray,
    x: np.ndarray,
    draws: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """(k, 2) 95 % intervals of the line parameters over flights: :func:`fit_line` (from
    ``x``) on whole flights resampled with replacement, ``draws`` times.
    """
    if draws < 2:
        raise ValueError(f"a motor-map interval needs at least 2 bootstrap draws, got {draws}")
    flights, per_window = np.unique(stacks.flight, return_inverse=True)
    out = np.empty((draws, len(stacks.names)))
    for k in range(draws):
        counts = np.bincount(rng.integers(0, flights.size, flights.size), minlength=flights.size)
        w = counts[per_window].astype(float)
        out[k] = fit_line(stacks, spec, scales, bounds, w, start=x)[0]
    return np.percentile(out, [2.5, 97.5], axis=0).T
