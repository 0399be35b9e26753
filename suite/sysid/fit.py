"""Least-squares fits of the linear-in-parameters model over flight windows.

A :class:`ModelSpec` is a list of terms (:mod:`suite.sysid.terms`), the motor time
constant the rotor speeds are computed with and, for PWM logs, the motor map they are
computed through (None: the flights' own). :class:`Design` computes (and caches) every
term's window-averaged features for every flight. :func:`fit` solves

    min_theta  sum_windows || (y - F0 - Phi theta) / s ||^2 + sum_j ((theta_j - mu_j) / sigma_j)^2

with y the measured window accelerations, F0 gravity and the gyroscopic term, s the channel
scales (one for the three accelerations, one for the three angular accelerations, so that
both count equally) and a Gaussian prior (mu, sigma) on the parameters that have one (the
declared ones: a weak pull towards the parameter set's values keeps a parameter the data do
not excite where it was). Parameter intervals come from a block bootstrap (1 s blocks of
windows within flights, resampled with replacement): neighbouring windows are correlated,
so the textbook i.i.d. covariance would be too narrow.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from suite.params import MotorMap
from suite.sysid.data import FlightData, window_average, window_targets
from suite.sysid.terms import Term, Vehicle, fixed_part


@dataclass
class ModelSpec:
    terms: list[Term]
    tau_s: float = 0.0
    priors: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    motor_map: MotorMap | None = None  # PWM logs: the map of the rotor speeds (None: the flights')

    @property
    def names(self) -> list[tuple[str, str]]:
        return [(t.name, p) for t in self.terms for p in t.params]

    @property
    def size(self) -> int:
        return sum(len(t.params) for t in self.terms)

    def slices(self) -> dict[str, slice]:
        out, k = {}, 0
        for t in self.terms:
            out[t.name] = slice(k, k + len(t.params))
            k += len(t.params)
        return out

    def with_terms(self, terms, tau_s=None) -> ModelSpec:
        return ModelSpec(
            list(terms),
            self.tau_s if tau_s is None else tau_s,
            dict(self.priors),
            self.motor_map,
        )


class Design:
    """Window features per flight, cached by (term, motor time constant, motor map)."""

    def __init__(self, flights: list[FlightData], veh: Vehicle):
        self.flights = flights
        self.veh = veh
        self._states = [fd.states(veh) for fd in flights]
        self._cache: dict = {}
        self.targets = [window_targets(fd) for fd in flights]

    def _ends(self, i: int, tau: float, motor_map: MotorMap | None = None):
        key = ("omega", i, tau, motor_map)
        if key not in self._cache:
            self._cache[key] = self.flights[i].rotor_speeds(tau, motor_map)
        return self._cache[key]

    def _split(self, i: int):
        s = self._states[i]
        a = _take(s, slice(0, -1))
        b = _take(s, slice(1, None))
        return a, b

    def fixed(self, i: int) -> np.ndarray:
        key = ("fixed", i)
        if key not in self._cache:
            a, b = self._split(i)
            fd = self.flights[i]
            self._cache[key] = window_average(fd, fixed_part(a, self.veh), fixed_part(b, self.veh))
        return self._cache[key]

    def features(
        self,
        i: int,
        term: Term,
        tau: float,
        cache: bool = True,
        motor_map: MotorMap | None = None,
    ) -> np.ndarray:
        key = ("term", i, id(term), tau, motor_map)
        if key in self._cache:
            return self._cache[key]
        a, b = self._split(i)
        u0, u1 = self._ends(i, tau, motor_map)
        fa = term.features(a, u0)
        fb = term.features(b, u1)
        out = window_average(self.flights[i], fa, fb)
        if cache:
            self._cache[key] = out
        return out

    def stack(self, spec: ModelSpec, flights, cache: bool = True):
        """X (M, 6, P), r0 = y - F0 (M, 6), flight index per row (M,)."""
        xs, rs, idx = [], [], []
        for i in flights:
            if self.flights[i].windows.shape[0] == 0:
                continue
            feats = [self.features(i, t, spec.tau_s, cache, spec.motor_map) for t in spec.terms]
            xs.append(
                np.concatenate(feats, axis=2)
                if feats
                else np.zeros((self.targets[i].shape[0], 6, 0))
            )
            rs.append(self.targets[i] - self.fixed(i))
            idx.append(np.full(self.targets[i].shape[0], i))
        if not xs:
            return np.zeros((0, 6, spec.size)), np.zeros((0, 6)), np.zeros(0, dtype=int)
        return np.concatenate(xs), np.concatenate(rs), np.concatenate(idx)


def _take(s, sl):
    from suite.sysid.terms import State

    return State(
        s.p[sl],
        s.v[sl],
        s.R[sl],
        s.w[sl],
        s.h[sl],
        s.level[sl],
        None if s.vbat is None else s.vbat[sl],
    )


def channel_scales(residual: np.ndarray) -> np.ndarray:
    """(6,) divisors: the RMS of the acceleration and of the angular-acceleration residual."""
    out = np.ones(6)
    for sl in (slice(0, 3), slice(3, 6)):
        rms = float(np.sqrt(np.mean(residual[:, sl] ** 2))) if residual.size else 0.0
        out[sl] = rms if rms > 1e-12 else 1.0
    return out


def prior_rows(spec: ModelSpec) -> tuple[np.ndarray, np.ndarray]:
    """Pseudo-observations of the priors: (k, P) rows and (k,) targets."""
    rows, ys = [], []
    sl = spec.slices()
    P = spec.size
    for name, (mu, sigma) in spec.priors.items():
        if name not in sl:
            continue
        s = sl[name]
        for j, (m, sg) in enumerate(zip(mu, sigma, strict=True)):
            if not np.isfinite(sg):
                continue
            r = np.zeros(P)
            r[s.start + j] = 1.0 / sg
            rows.append(r)
            ys.append(m / sg)
    return np.array(rows).reshape(-1, P), np.array(ys)


def solve(
    X: np.ndarray,
    r0: np.ndarray,
    scales: np.ndarray,
    spec: ModelSpec,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """The least-squares parameters (see the module docstring); ``weights`` per window.
    Columns of ``X`` beyond the spec's parameters have no prior.
    """
    A = (X / scales[None, :, None]).reshape(-1, X.shape[2])
    b = (r0 / scales[None, :]).reshape(-1)
    if weights is not None:
        w = np.repeat(np.sqrt(weights), 6)
        A = A * w[:, None]
        b = b * w
    pr, py = prior_rows(spec)
    pr = np.pad(pr, ((0, 0), (0, A.shape[1] - pr.shape[1])))
    A = np.concatenate([A, pr])
    b = np.concatenate([b, py])
    # normal equations on unit-norm columns (P is small; far faster than an SVD of A)
    norm = np.sqrt((A**2).sum(axis=0))
    norm[norm == 0] = 1.0
    An = A / norm
    G = An.T @ An
    G[np.diag_indices_from(G)] += 1e-12
    try:
        theta = np.linalg.solve(G, An.T @ b)
    except np.linalg.LinAlgError:  # a rank-deficient design: the minimum-norm solution
        theta, *_ = np.linalg.lstsq(An, b, rcond=None)
    return theta / norm


def residual(X: np.ndarray, r0: np.ndarray, theta: np.ndarray) -> np.ndarray:
    return r0 - np.einsum("mcp,p->mc", X, theta)


def weighted_sse(res: np.ndarray, scales: np.ndarray) -> float:
    return float(np.sum((res / scales[None, :]) ** 2))


def block_ids(design: Design, flights, block_s: float = 1.0) -> np.ndarray:
    """A block number for every window row of :meth:`Design.stack` (same flight order)."""
    out, base = [], 0
    for i in flights:
        fd = design.flights[i]
        if fd.windows.shape[0] == 0:
            continue
        tb = np.floor(fd.t[fd.windows[:, 0]] / block_s).astype(int)
        _, inv = np.unique(tb, return_inverse=True)
        out.append(inv + base)
        base += int(inv.max()) + 1
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def bootstrap(X, r0, scales, spec, blocks, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, P) parameter draws from a block bootstrap."""
    nb = int(blocks.max()) + 1 if blocks.size else 0
    out = np.empty((n, spec.size))
    for k in range(n):
        counts = np.bincount(rng.integers(0, nb, nb), minlength=nb)
        out[k] = solve(X, r0, scales, spec, weights=counts[blocks].astype(float))
    return out
