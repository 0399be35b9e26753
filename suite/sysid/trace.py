"""Closing the loop: fit the declared model, rank candidate effects on held-out flights, add
the best, repeat; report the held-out error before and after.

The procedure (:func:`identify`, in four steps: :func:`prepare` the data and the declared
model, :func:`search` the candidates round by round, :func:`fit` the final model on every
flight, :func:`document` the result as plain data):

1. *Declared model.* The parameter set's own terms (rotor thrust with a scale, which absorbs
   a mass or thrust-coefficient error; the rotors' roll and pitch torques and their yaw
   reaction torques with a scale each, which absorb inertia and km errors; Eq. 5 drag and the
   ground effect when declared) are fitted to every flight's window accelerations
   (:mod:`suite.sysid.fit`).
2. *Tracing.* Every candidate effect of the library (:data:`CANDIDATES`, and the sparse
   regression of :mod:`suite.sysid.sindy`) is fitted together with the current model on the
   training flights of a flight-wise K-fold split (never by sample) and scored on the held-out
   flights: ``explained_fraction_heldout = 1 - SSE(with) / SSE(without)`` of the scaled window
   residuals, summed over folds. The candidates are ranked by it.
3. *Adding.* The best candidate the simulator can express is added when it explains at least
   ``min_explained`` of the held-out residual and lowers the held-out rollout error (position
   after ``horizon_s`` open loop, :mod:`suite.sysid.rollout`) by at least
   ``min_error_reduction``; then the search repeats on the new model (at most ``max_effects``
   effects). A log with nothing undeclared in it adds nothing.
4. *Reporting.* Parameters of the final model (fitted on all flights) with block-bootstrap
   95 % intervals, the ranking of every round, and the held-out rollout error per flight and
   overall, before (declared model) and after (with the effects added), both from the same
   folds.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from suite import params as params_lib
from suite.flightlog import FlightLog
from suite.params import MotorMap
from suite.sysid import battery as battery_lib
from suite.sysid import data as data_lib
from suite.sysid import fit as fit_lib
from suite.sysid import motor_map as motor_map_lib
from suite.sysid import rollout as rollout_lib
from suite.sysid import rotor_speed as rotor_speed_lib
from suite.sysid import sindy as sindy_lib
from suite.sysid import terms as T
from suite.sysid.data import FlightData, SysidError
from suite.sysid.motor_map import ThrustStandFit, declared, fit_thrust_stand


@dataclass(frozen=True)
class SysidConfig:
    window_s: float = 0.05  # residual windows (weak form)
    horizon_s: float = 0.2  # open-loop rollout horizon of the held-out error
    rollout_stride_s: float = 0.2  # one rollout start every this many seconds
    folds: int = 5  # flight-wise folds (at most one per flight)
    seed: int = 0  # fold assignment and bootstrap
    min_explained: float = 0.05
    min_error_reduction: float = 0.05
    max_effects: int = 3
    bootstrap: int = 200
    min_height_m: float = 0.01
    prior_rel: float = 1.0  # prior std of declared parameters, relative to their value
    lag_grid_s: tuple[float, ...] = (0.0, 0.01, 0.02, 0.03, 0.045, 0.06, 0.08, 0.1, 0.13)
    lag_refine_s: float = 0.002  # half-width of the second parabola about an accepted lag
    sindy_threshold: float = 0.05
    min_flights: int = 4  # fewer cannot separate candidates on held-out flights
    indoor_wind_explained: float = 0.8  # what a steady wind must explain on mocap flights
    moved_rel: float = 0.05  # a declared parameter moved by more (interval excluding the prior)
    shape_grid_points: int = 9  # coefficient grid of a nonlinear ground-effect shape
    #: a candidate explaining this much of the held-out residual is added without the rollout
    #: cut, unless it raises the rollout error (which may sit at its integration floor)
    strong_explained: float = 0.5


#: the fewest flights of a flight-wise held-out split
MIN_FLIGHTS = 2
#: Candidate effects: name -> (what it is, whether the simulator can express it)
CANDIDATES: dict[str, tuple[str, bool]] = {
    "ground_effect": ("Shi et al. ground effect, extra thrust c (r_p / 4h)^2 per rotor", True),
    "ground_effect_shape": (
        "the ground effect of the other shape (Shi et al. c q^2 or Cheeseman & Bennett "
        "c q^2 / (1 - c q^2), q = r_p / 4h), replacing the declared one",
        True,
    ),
    "battery_voltage": ("thrust changing with the battery voltage at a given command", True),
    "motor_asymmetry": ("one thrust scale per rotor (a weak or strong motor)", True),
    "drag_airspeed": ("drag proportional to the airspeed (constant coefficients)", True),
    "rotor_drag": ("Eq. 5 drag, proportional to airspeed and rotor speed", True),
    "steady_wind": ("a uniform steady horizontal wind seen through the drag", True),
    "vertical_wind": (
        "a uniform steady vertical wind seen through the vertical drag (nearly collinear "
        "with the thrust)",
        True,
    ),
    "motor_lag": ("first-order lag between commanded and actual rotor speed", True),
    "motor_map": (
        "the motor map's PWM-to-rpm slope: one rotor speed behind the thrust, the roll-pitch "
        "and yaw torques and the rotor drag (those torque and drag terms held at the set's "
        "values, the thrust scale free)",
        True,
    ),
    "com_offset": ("centre of mass off the rotors' centre (x, y)", True),
    "external_force": ("a constant force in the world frame", False),
    "sindy": ("sparse regression over generic state and input features", False),
}


@dataclass
class Candidate:
    name: str
    terms: list  # extra terms
    replaces: tuple[str, ...] = ()
    lag: bool = False  # a motor time constant searched on lag_grid_s
    #: the declared motor map whose PWM-to-rpm slope is fitted (suite.sysid.rotor_speed)
    motor_map: MotorMap | None = None
    sindy: bool = False
    priors: dict = field(default_factory=dict)
    #: a coefficient searched on a grid: value -> the candidate's terms at that value
    make: Any = None
    grid: tuple[float, ...] = ()
    _built: dict = field(default_factory=dict, repr=False)

    def at(self, value: float) -> Candidate:
        """The candidate with its terms built at a grid coefficient (terms kept per value,
        so that the design's feature cache holds across folds).
        """
        if value not in self._built:
            self._built[value] = self.make(value)
        return dataclasses.replace(self, terms=self._built[value], make=None, grid=())


def shape_candidate(veh: T.Vehicle, cfg: SysidConfig) -> Candidate:
    """The ground effect of the other shape, replacing the declared one. Shi's shape is
    linear in its coefficient (one term); Cheeseman & Bennett's is searched on a grid of
    coefficients below its singularity at the clip height, each term linear about its grid
    value.
    """
    other = "cheeseman" if veh.ge_shape == "shi" else "shi"
    if other == "shi":
        return Candidate(
            "ground_effect_shape",
            [T.GroundEffectShape(veh, "shi", 1.0)],
            replaces=("ground_effect",),
        )
    q_clip2 = (veh.prop_radius_m / (4.0 * veh.ge_h_clip_m)) ** 2
    top = 0.9 / q_clip2
    grid = tuple(float(x) for x in np.geomspace(top / 64.0, top, cfg.shape_grid_points))
    return Candidate(
        "ground_effect_shape",
        [],
        replaces=("ground_effect",),
        make=lambda c, veh=veh: [T.GroundEffectShape(veh, "cheeseman", c)],
        grid=grid,
    )


# ---- setting up -----------------------------------------------------------------------------


def _rest_com_height(p: params_lib.ParameterSet) -> float:
    from suite.crazyflie import make_physics

    return float(make_physics(p).rest_height())


def _parabola_min(x, y, fallback: float) -> float:
    """The vertex of the parabola through three points (x ascending), clipped to [x0, x2];
    ``fallback`` when the parabola opens downwards.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    a, b, _ = np.polyfit(x, y, 2)
    return float(np.clip(-b / (2 * a), x[0], x[2])) if a > 0 else fallback


def _declared_spec(
    veh: T.Vehicle, p: params_lib.ParameterSet, cfg: SysidConfig
) -> tuple[fit_lib.ModelSpec, T.Thrust]:
    """The declared model and its priors. A PWM log's battery term is in the rotor speeds
    (:meth:`suite.sysid.data.FlightData.rotor_speeds`), so it reaches the thrust, the torques
    and the drag as the simulator's battery does.
    """
    thrust = T.Thrust(veh)
    yaw_inertia = T.YawInertia(veh)
    terms: list = [thrust, T.RotorTorque(veh, thrust), T.YawTorque(veh), yaw_inertia]
    priors = {
        "thrust": (np.ones(1), np.array([cfg.prior_rel])),
        "rotor_torque": (np.ones(1), np.array([cfg.prior_rel])),
        "yaw_torque": (np.ones(1), np.array([cfg.prior_rel])),
        "yaw_inertia": (yaw_inertia.nominal, cfg.prior_rel * yaw_inertia.nominal),
    }
    if p.has("drag"):
        d = T.Drag(veh)
        terms.append(d)
        priors["drag"] = (d.nominal, cfg.prior_rel * np.abs(d.nominal) + 1e-12)
    if p.has("ground_effect"):
        g = T.GroundEffect(veh)
        terms.append(g)
        priors["ground_effect"] = (g.nominal, cfg.prior_rel * np.abs(g.nominal) + 1e-12)
    tau = p.motor_tau_s if p.has("motor_lag") else 0.0
    return fit_lib.ModelSpec(terms, tau, priors), thrust


def _candidates(
    veh: T.Vehicle,
    p: params_lib.ParameterSet,
    thrust: T.Thrust,
    pwm: bool,
    has_vbat: bool,
    mm: MotorMap,
    cfg: SysidConfig,
) -> tuple[list[Candidate], dict[str, str]]:
    out, skipped = [], {}
    if p.has("ground_effect"):
        skipped["ground_effect"] = "declared by the parameter set (its coefficient is fitted)"
        out.append(shape_candidate(veh, cfg))
    else:
        skipped["ground_effect_shape"] = "no ground effect declared (ground_effect is searched)"
        out.append(Candidate("ground_effect", [T.GroundEffect(veh, declared=False)]))
    if pwm and has_vbat and not mm.thrust_per_volt:
        out.append(Candidate("battery_voltage", [T.Battery(veh, thrust, mm.vbat_ref_v)]))
    elif not pwm:
        skipped["battery_voltage"] = "inputs are rotor speeds: the battery acts through them"
    else:
        skipped["battery_voltage"] = (
            "no battery voltage in the logs" if not has_vbat else "declared by the motor map"
        )
    asym = T.RotorAsymmetry(veh, thrust)
    out.append(
        Candidate(
            "motor_asymmetry",
            [asym],
            replaces=("thrust", "rotor_torque", "yaw_torque"),
            priors={"motor_asymmetry": (np.ones(4), np.full(4, cfg.prior_rel))},
        )
    )
    out.append(Candidate("drag_airspeed", [T.LinearDrag(veh)]))
    if p.has("drag"):
        skipped["rotor_drag"] = "declared by the parameter set (its coefficients are fitted)"
        if max(veh.drag_k) > 0:
            out.append(Candidate("steady_wind", [T.SteadyWind(veh)]))
            out.append(Candidate("vertical_wind", [T.VerticalWind(veh)]))
    else:
        out.append(Candidate("rotor_drag", [T.RotorDrag(veh)]))
        skipped["steady_wind"] = "needs a drag model (the parameter set declares none)"
        skipped["vertical_wind"] = "needs a drag model (the parameter set declares none)"
    out.append(Candidate("motor_lag", [], lag=True))
    if pwm:
        out.append(Candidate("motor_map", [], motor_map=mm))
    else:
        skipped["motor_map"] = (
            "inputs are rotor speeds: no motor map between the logs and the rotors"
        )
    out.append(Candidate("com_offset", [T.ComOffset(veh, thrust)]))
    out.append(Candidate("external_force", [T.ExternalForce(veh)]))
    out.append(Candidate("sindy", [], sindy=True))
    return out, skipped


def _combine(
    base: fit_lib.ModelSpec,
    cand: Candidate,
    tau: float | None = None,
    motor_map: MotorMap | None = None,
):
    """The model ``base`` with a candidate: its terms in place of those it replaces, its
    priors; a motor-map candidate holds the rotor-speed driven torque and drag terms and
    computes the rotor speeds through ``motor_map`` (the declared map when None).
    """
    terms = [t for t in base.terms if t.name not in cand.replaces] + list(cand.terms)
    spec = base.with_terms(terms, tau)
    for name in cand.replaces:
        spec.priors.pop(name, None)
    spec.priors.update(cand.priors)
    if cand.motor_map is not None:
        spec.priors.update(rotor_speed_lib.held_priors(spec))
        spec.motor_map = cand.motor_map if motor_map is None else motor_map
    return spec


def make_folds(flight_ids: list[str], k: int, seed: int) -> list[list[int]]:
    """Flight-wise folds: a seeded permutation of the flights dealt into k groups."""
    n = len(flight_ids)
    k = max(2, min(k, n))
    order = np.random.default_rng(seed).permutation(n)
    return [sorted(int(i) for i in order[j::k]) for j in range(k)]


# ---- scoring ---------------------------------------------------------------------------------


class Scorer:
    """Fits and held-out scores of model specs over the flight-wise folds."""

    def __init__(self, design: fit_lib.Design, folds: list[list[int]], cfg: SysidConfig):
        self.design = design
        self.folds = folds
        self.cfg = cfg
        n = len(design.flights)
        self.train = [sorted(set(range(n)) - set(f)) for f in folds]
        self.indoor = False  # real flights under motion capture (no wind indoors)

    def fit(self, spec: fit_lib.ModelSpec, flights, scales=None, cache=True):
        X, r0, _ = self.design.stack(spec, flights, cache)
        if scales is None:
            nominal = np.concatenate([t.nominal for t in spec.terms]) if spec.terms else np.zeros(0)
            scales = fit_lib.channel_scales(fit_lib.residual(X, r0, nominal))
            theta = fit_lib.solve(X, r0, scales, spec)
            scales = fit_lib.channel_scales(fit_lib.residual(X, r0, theta))
        theta = fit_lib.solve(X, r0, scales, spec)
        return theta, scales, X, r0

    def heldout_sse(self, spec, fold: int, scales, cache=True) -> tuple[float, np.ndarray]:
        theta, _, _, _ = self.fit(spec, self.train[fold], scales, cache)
        X, r0, _ = self.design.stack(spec, self.folds[fold], cache)
        res = fit_lib.residual(X, r0, theta)
        return fit_lib.weighted_sse(res, scales), theta

    def baseline(self, spec):
        """Per fold: (scales, held-out SSE, theta, held-out residual)."""
        out = []
        for k in range(len(self.folds)):
            theta, scales, _, _ = self.fit(spec, self.train[k])
            X, r0, _ = self.design.stack(spec, self.folds[k])
            res = fit_lib.residual(X, r0, theta)
            out.append((scales, fit_lib.weighted_sse(res, scales), theta, res))
        return out

    def score(self, base_spec, base, cand: Candidate) -> dict[str, Any]:
        """Held-out explained fraction of a candidate on top of ``base_spec``."""
        if cand.sindy:
            return self._score_sindy(base_spec, base)
        if cand.motor_map is not None:
            return self._score_map(base_spec, base, cand)
        sse_b = sum(b[1] for b in base)
        sse_c = 0.0
        taus = []
        thetas = []
        for k in range(len(self.folds)):
            scales = base[k][0]
            if cand.lag:
                tau = self._best_lag(base_spec, cand, k, scales)
                spec = _combine(base_spec, cand, tau)
                taus.append(tau)
            elif cand.grid:
                value = self.best_grid_value(base_spec, cand, self.train[k], scales)
                spec = _combine(base_spec, cand.at(value))
                taus.append(value)
            else:
                spec = _combine(base_spec, cand)
            sse, theta = self.heldout_sse(spec, k, scales)
            sse_c += sse
            thetas.append(theta)
        out = {"explained_fraction_heldout": 1.0 - sse_c / sse_b if sse_b > 0 else 0.0}
        if cand.lag:
            out["motor_tau_s_per_fold"] = taus
        if cand.grid:
            out["grid_value_per_fold"] = taus
        return out

    def best_grid_value(self, base_spec, cand: Candidate, flights, scales) -> float:
        """The candidate's grid coefficient with the least residual on ``flights``."""
        sse = []
        for value in cand.grid:
            spec = _combine(base_spec, cand.at(value))
            theta, _, X, r0 = self.fit(spec, flights, scales)
            sse.append(fit_lib.weighted_sse(fit_lib.residual(X, r0, theta), scales))
        return float(cand.grid[int(np.argmin(sse))])

    def refine_grid_value(self, base_spec, cand: Candidate, value: float, rounds: int = 4):
        """A self-consistent coefficient near a grid value on every flight: the term is
        rebuilt about the coefficient its fit gives until the two agree (``rounds`` at most).
        """
        everyone = list(range(len(self.design.flights)))
        lo, hi = min(cand.grid), max(cand.grid)
        for _ in range(rounds):
            spec = _combine(base_spec, cand.at(value))
            theta = self.fit(spec, everyone, cache=False)[0]
            fitted = float(physical(spec, theta)[spec.slices()[cand.name]][0])
            new = float(np.clip(fitted, lo, hi))
            if abs(new - value) <= 1e-4 * abs(value):
                break
            value = new
        return value

    def _best_lag(self, base_spec, cand, fold: int, scales) -> float:
        """The motor time constant with the least training residual: the best point of the
        grid, refined by a parabola through it and its neighbours.
        """
        grid = list(self.cfg.lag_grid_s)
        sse = [self._lag_sse(base_spec, cand, fold, scales, tau) for tau in grid]
        j = int(np.argmin(sse))
        if 0 < j < len(grid) - 1:
            return _parabola_min(grid[j - 1 : j + 2], sse[j - 1 : j + 2], float(grid[j]))
        return float(grid[j])

    def _lag_sse(self, base_spec, cand, fold: int, scales, tau: float) -> float:
        spec = _combine(base_spec, cand, tau)
        theta, _, X, r0 = self.fit(spec, self.train[fold], scales, cache=tau == 0.0)
        return fit_lib.weighted_sse(fit_lib.residual(X, r0, theta), scales)

    def refine_lag(self, base_spec, cand, fold: int, scales, tau: float) -> float:
        """The motor time constant of :meth:`_best_lag` refined by a parabola through it and
        two points ``lag_refine_s`` either side (the grid's parabola spans 10-15 ms).
        """
        d = self.cfg.lag_refine_s
        if d <= 0 or tau - d <= 0:
            return tau
        x = [tau - d, tau, tau + d]
        y = [self._lag_sse(base_spec, cand, fold, scales, float(t)) for t in x]
        return _parabola_min(x, y, tau)

    def map_stacks(self, base_spec, cand: Candidate):
        """(spec, stacks): the motor-map candidate on top of ``base_spec`` and its window
        features on every flight at any intercept and slope
        (:class:`~suite.sysid.rotor_speed.MapStacks`).
        """
        spec = _combine(base_spec, cand)
        everyone = list(range(len(self.design.flights)))
        stacks = rotor_speed_lib.MapStacks.build(
            self.design, spec, everyone, cand.motor_map, rotor_speed_lib.SLOPE_AND_INTERCEPT
        )
        return spec, stacks

    def _score_map(self, base_spec, base, cand: Candidate) -> dict[str, Any]:
        """Held-out explained fraction of the motor-map candidate: per fold, the line and the
        linear parameters fitted on the training flights, scored on the held-out ones, for
        the slope alone and for the intercept with it. The intercept is fitted when it
        explains at least ``min_explained`` of the held-out residual the slope leaves.
        """
        spec, both = self.map_stacks(base_spec, cand)
        sse_b = sum(b[1] for b in base)
        sse: dict[tuple[str, ...], float] = {}
        per_fold: dict[tuple[str, ...], list] = {}
        for names in (rotor_speed_lib.SLOPE, rotor_speed_lib.SLOPE_AND_INTERCEPT):
            stacks = both.only(names)
            bounds = rotor_speed_lib.line_bounds(cand.motor_map, names)
            sse[names], per_fold[names] = 0.0, []
            for k in range(len(self.folds)):
                scales = base[k][0]
                x, theta = rotor_speed_lib.fit_line(
                    stacks.subset(self.train[k]), spec, scales, bounds
                )
                test = stacks.subset(self.folds[k])
                res = fit_lib.residual(test.X(x), test.r0, theta)
                sse[names] += fit_lib.weighted_sse(res, scales)
                per_fold[names].append(dict(zip(names, map(float, x), strict=True)))
        slope, with_c = sse[rotor_speed_lib.SLOPE], sse[rotor_speed_lib.SLOPE_AND_INTERCEPT]
        intercept = slope - with_c >= self.cfg.min_explained * slope
        names = rotor_speed_lib.SLOPE_AND_INTERCEPT if intercept else rotor_speed_lib.SLOPE

        def explained(x: float) -> float:
            return 1.0 - x / sse_b if sse_b > 0 else 0.0

        return {
            "explained_fraction_heldout": explained(sse[names]),
            "explained_fraction_heldout_slope": explained(slope),
            "explained_fraction_heldout_slope_and_intercept": explained(with_c),
            "line_params": list(names),
            "line_per_fold": per_fold[names],
        }

    def _score_sindy(self, base_spec, base) -> dict[str, Any]:
        d = self.design
        with_vbat = all(fd.vbat is not None for fd in d.flights)
        sse_b = sse_c = 0.0
        for k in range(len(self.folds)):
            scales, _, theta, _ = base[k]
            res_tr, lib_tr = self._residual_body(base_spec, theta, self.train[k], with_vbat)
            names = sindy_lib.library_names(with_vbat)
            model = sindy_lib.fit(lib_tr / 1.0, res_tr / scales, names, self.cfg.sindy_threshold)
            res_te, lib_te = self._residual_body(base_spec, theta, self.folds[k], with_vbat)
            pred = model.predict_body(lib_te)
            sse_b += float(np.sum((res_te / scales) ** 2))
            sse_c += float(np.sum((res_te / scales - pred) ** 2))
        return {"explained_fraction_heldout": 1.0 - sse_c / sse_b if sse_b > 0 else 0.0}

    def _residual_body(self, spec, theta, flights, with_vbat):
        X, r0, _ = self.design.stack(spec, flights)
        res = fit_lib.residual(X, r0, theta)
        body, _ = sindy_lib.to_body(self.design, flights, res)
        lib = np.concatenate(
            [
                sindy_lib.window_library(self.design, i, spec.tau_s, with_vbat, spec.motor_map)
                for i in flights
                if self.design.flights[i].windows.shape[0]
            ]
        )
        return body, lib

    def sindy_terms(self, spec, with_vbat: bool) -> list[dict]:
        everyone = list(range(len(self.design.flights)))
        theta, scales, _, _ = self.fit(spec, everyone)
        res, lib = self._residual_body(spec, theta, everyone, with_vbat)
        model = sindy_lib.fit(
            lib, res, sindy_lib.library_names(with_vbat), self.cfg.sindy_threshold
        )
        return model.terms(top=0)

    def rollout(self, spec, flights_theta) -> dict[str, np.ndarray]:
        """Held-out rollout errors per flight, each flight predicted by its fold's fit."""
        out = {}
        for k, fold in enumerate(self.folds):
            fds = [self.design.flights[i] for i in fold]
            errs = rollout_lib.rollout_many(
                fds,
                spec,
                flights_theta[k],
                self.design.veh,
                self.cfg.horizon_s,
                self.cfg.rollout_stride_s,
            )
            out.update({fd.flight_id: e for fd, e in zip(fds, errs, strict=True)})
        return out

    def fold_thetas(self, spec) -> list[np.ndarray]:
        return [self.fit(spec, self.train[k])[0] for k in range(len(self.folds))]


def thrust_scale(spec, theta) -> float:
    """The model's common thrust scale: the thrust term's, or the mean rotor scale."""
    sl = spec.slices()
    if "thrust" in sl:
        return float(theta[sl["thrust"]][0])
    return float(np.mean(theta[sl["motor_asymmetry"]]))


def physical(spec, theta) -> np.ndarray:
    """Parameters with the thrust-relative terms divided by the thrust scale."""
    out = np.array(theta, dtype=float)
    kappa = thrust_scale(spec, theta)
    sl = spec.slices()
    for term in spec.terms:
        if term.relative:
            out[sl[term.name]] = out[sl[term.name]] / kappa
    return out


def _out_of_bounds(spec, theta, names) -> list[str]:
    """The parameters of the named terms that fall outside their plausible ranges."""
    out = []
    sl = spec.slices()
    phys = physical(spec, theta)
    for term in spec.terms:
        if term.name not in names or not term.bounds:
            continue
        for pname, value, (lo, hi) in zip(
            term.params, phys[sl[term.name]], term.bounds, strict=True
        ):
            if not lo <= value <= hi:
                out.append(f"{pname} = {value:.4g} outside [{lo:g}, {hi:g}]")
    return out


def _rms(errors: dict[str, np.ndarray]) -> float:
    parts = [e for e in errors.values() if e.size]
    if not parts:
        return float("nan")
    allv = np.concatenate(parts)
    return float(np.sqrt(np.mean(allv**2)))


# ---- the loop: prepare, search, fit, document -------------------------------------------------


@dataclass
class Prepared:
    """What the loop runs on: the parameter set, the flights as regression data, the folds,
    the declared model and the candidates.
    """

    params: params_lib.ParameterSet
    params_path: Path
    pwm: bool  # inputs are PWM commands (else rotor speeds)
    motor_map: MotorMap
    stand: ThrustStandFit | None
    mass_known: bool  # every log states the vehicle mass
    flights: list[FlightData]
    dropped: dict[str, str]  # flight id -> why it is not used
    design: fit_lib.Design
    folds: list[list[int]]
    scorer: Scorer
    declared_spec: fit_lib.ModelSpec
    has_vbat: bool
    candidates: list[Candidate]
    skipped: dict[str, str]  # candidate -> why it is not searched
    pwm_limits: dict[str, Any] | None = None  # the firmware's PWM clip and the logged range
    mass_from_logs: dict[str, float] | None = None  # the logged mass where it replaced the set's


@dataclass
class Search:
    """The model the search ends with and how it got there."""

    spec: fit_lib.ModelSpec
    rounds: list[dict[str, Any]]
    added: list[Candidate]
    lag_taus: list[float]  # per-fold motor time constants, s, when motor_lag was added
    before: dict[str, np.ndarray]  # held-out rollout errors per flight, declared model, m
    line_names: tuple[str, ...] = ()  # the motor map's line parameters, when motor_map was added


@dataclass
class Fit:
    """The final and the declared model fitted on every flight."""

    theta: np.ndarray  # final model, as fitted
    theta_physical: np.ndarray  # thrust-relative terms divided by the thrust scale
    ci_low: np.ndarray  # 95 % block-bootstrap interval of theta_physical
    ci_high: np.ndarray
    declared_theta: np.ndarray
    res_before: np.ndarray  # (windows, 6) window residuals of the declared model
    res_after: np.ndarray  # (windows, 6) of the final model
    after: dict[str, np.ndarray]  # held-out rollout errors per flight, final model, m
    sindy_terms: list[dict]
    support: dict[str, float] = field(default_factory=dict)  # see _support
    #: 95 % intervals over flights of the motor map's fitted line parameters (motor_map)
    line_ci: dict[str, tuple[float, float]] | None = None


@dataclass
class FittedModel:
    """The live objects behind a result: what the parameter-set writer and the plots need."""

    params: params_lib.ParameterSet  # the set under test (kf from the thrust stand if given)
    params_path: Path
    spec: fit_lib.ModelSpec
    theta: np.ndarray
    declared_spec: fit_lib.ModelSpec
    declared_theta: np.ndarray
    design: fit_lib.Design
    motor_map: MotorMap
    before: dict[str, np.ndarray]
    after: dict[str, np.ndarray]
    res_before: np.ndarray
    res_after: np.ndarray


@dataclass
class SysidResult:
    """One run of the loop: ``report`` is plain data (the JSON document, see
    :func:`document`), ``model`` the fitted objects.
    """

    report: dict[str, Any]
    model: FittedModel


def identify(
    logs: list[FlightLog],
    params: str = params_lib.NOMINAL,
    config: SysidConfig = SysidConfig(),
    thrust_stand=None,
    progress=None,
) -> SysidResult:
    """Runs the loop on flight logs (see the module docstring): :func:`prepare`,
    :func:`search`, :func:`fit`, :func:`document`.

    ``thrust_stand``: Bitcraze load-cell records (:mod:`suite.flightlog.thrust_stand`); when
    given and the logs are PWM logs, the declared motor map and kf come from them (the map
    without its battery term, which stays a candidate).
    """
    t_start = time.perf_counter()
    say = progress or (lambda msg: None)
    prep = prepare(logs, params, config, thrust_stand, say)
    found = search(prep, config, say)
    final = fit(prep, found, config)
    report = document(prep, found, final, config)
    model = FittedModel(
        params=prep.params,
        params_path=prep.params_path,
        spec=found.spec,
        theta=final.theta,
        declared_spec=prep.declared_spec,
        declared_theta=final.declared_theta,
        design=prep.design,
        motor_map=prep.motor_map,
        before=found.before,
        after=final.after,
        res_before=final.res_before,
        res_after=final.res_after,
    )
    report.update(given_set_replay(logs, prep, config))
    report.update(battery_step(logs, prep, config, found.spec.motor_map))
    report["run_time_s"] = time.perf_counter() - t_start
    return SysidResult(report, model)


def given_set_replay(logs: list[FlightLog], prep: Prepared, cfg: SysidConfig) -> dict:
    """The set as given, replayed through the simulator on every used flight (it was fitted
    to none of them, so every flight is held out from it): ``heldout_error_before``.
    """
    from suite.sysid import simreplay

    given = params_lib.load(prep.params_path)
    by_id = {log.flight_id: log for log in logs}
    errors, sims = {}, {}
    for fd in prep.flights:
        dt = float(np.median(np.diff(fd.t)))
        sim = sims.get(dt) or simreplay.Simulator(given, dt)
        sims[dt] = sim
        rep = simreplay.replay_flight(
            given, by_id[fd.flight_id], fd, cfg.horizon_s, cfg.rollout_stride_s, sim=sim
        )
        errors[fd.flight_id] = rep.errors_m
    return {
        "heldout_error_before": _rms(errors),
        "heldout_error_per_flight": {"before": _per_flight_rms(errors), "after": {}},
    }


def battery_step(
    logs: list[FlightLog], prep: Prepared, cfg: SysidConfig, motor_map: MotorMap | None = None
) -> dict:
    """The battery's sag over a flight (:mod:`suite.sysid.battery`), fitted to the logged vbat
    traces of PWM logs with the motor map (the identified one when given, else the declared)
    and the rotor-speed limit at the firmware's PWM maximum: ``battery`` of the result
    document (None without PWM and vbat).
    """
    if not (prep.pwm and prep.has_vbat and prep.pwm_limits):
        return {"battery": None}
    mm = motor_map or prep.motor_map
    omega_max = float(mm.rotor_speed_rad_s(np.array([prep.pwm_limits["pwm_max"]]))[0])
    used = {fd.flight_id for fd in prep.flights}
    fitted = battery_lib.fit_logs(
        [log for log in logs if log.flight_id in used],
        mm,
        omega_max,
        cfg.bootstrap,
        np.random.default_rng(cfg.seed),
    )
    if fitted is None:
        return {"battery": None}
    return {"battery": fitted.as_dict() | {"omega_max_rad_s": omega_max}}


def _pwm_limits(
    p: params_lib.ParameterSet, logs: list[FlightLog], flights: list[FlightData]
) -> dict[str, Any]:
    """The firmware's PWM clip the new set carries (the set's ``[motor_map]`` limits, else
    the defaults) and the range of the logged commands on the samples the fit uses.
    """
    lo, hi = p.motor.pwm_min, p.motor.pwm_max
    if p.motor_map:
        source = {"pwm_min": f"{p.name} [motor_map]", "pwm_max": f"{p.name} [motor_map]"}
    else:
        source = {
            key: f"gym-pybullet-drones DSLPIDControl {name} (the suite.params default; "
            f"{p.name} declares no [motor_map])"
            for key, name in (("pwm_min", "MIN_PWM"), ("pwm_max", "MAX_PWM"))
        }
    by_id = {log.flight_id: log for log in logs}
    used = [by_id[fd.flight_id].pwm[fd.valid] for fd in flights]
    used = [u for u in used if u.size]
    logged = None
    if used:
        allv = np.concatenate(used)
        logged = {
            "percentile_0_1": float(np.percentile(allv, 0.1)),
            "percentile_99_9": float(np.percentile(allv, 99.9)),
            "fraction_outside": float(np.mean((allv < lo) | (allv > hi))),
        }
    return {"pwm_min": float(lo), "pwm_max": float(hi), "source": source, "logged": logged}


def prepare(
    logs: list[FlightLog],
    params: str,
    cfg: SysidConfig,
    thrust_stand=None,
    say=lambda msg: None,
) -> Prepared:
    """Checks the logs, sets up the declared model and turns the flights into regression
    data, folds and candidates; raises :class:`SysidError` when the logs cannot be used.
    """
    params_path = params_lib.resolve_path(params).resolve()
    p = params_lib.load(params_path)
    p, mass_known, mass_from_logs = _logged_mass(p, logs)
    if len(logs) < MIN_FLIGHTS:
        raise SysidError(
            f"need at least {MIN_FLIGHTS} flights for a flight-wise held-out split, got {len(logs)}"
        )
    kinds = {log.input_kind for log in logs}
    if len(kinds) > 1:
        raise SysidError("the logs mix rotor-speed (rpm) and PWM inputs; give one kind")
    pwm = kinds == {"pwm"}
    stand = None
    mm = declared(p)
    if thrust_stand and pwm:
        stand = fit_thrust_stand(thrust_stand)
        mm = stand.pwm_only
        p = dataclasses.replace(p, kf_n_per_rpm2=stand.kf_n_per_rpm2)
    veh = T.Vehicle.from_params(p)
    rest = _rest_com_height(p)

    flights: list[FlightData] = []
    dropped = {}
    for log in logs:
        fd = data_lib.prepare(log, veh, mm, rest, cfg.window_s, cfg.min_height_m)
        if fd.windows.shape[0] < 2:
            hints = data_lib.unit_hints(log)
            dropped[fd.flight_id] = "fewer than 2 usable windows" + (
                f" (unit flags: {'; '.join(hints)})" if hints else ""
            )
            continue
        flights.append(fd)
    if len(flights) < 2:
        raise SysidError(
            f"only {len(flights)} flight(s) have usable samples; need 2" + _dropped_note(dropped)
        )
    say(f"{len(flights)} flights, {sum(f.windows.shape[0] for f in flights)} windows")

    design = fit_lib.Design(flights, veh)
    folds = make_folds([f.flight_id for f in flights], cfg.folds, cfg.seed)
    spec, thrust = _declared_spec(veh, p, cfg)
    has_vbat = all(f.vbat is not None for f in flights)
    candidates, skipped = _candidates(veh, p, thrust, pwm, has_vbat, mm, cfg)
    scorer = Scorer(design, folds, cfg)
    scorer.indoor = all(
        log.meta.get("origin") == "real" and log.meta.get("dataset") == "nanobench" for log in logs
    )
    return Prepared(
        params=p,
        params_path=params_path,
        pwm=pwm,
        motor_map=mm,
        stand=stand,
        mass_known=mass_known,
        mass_from_logs=mass_from_logs,
        flights=flights,
        dropped=dropped,
        design=design,
        folds=folds,
        scorer=scorer,
        declared_spec=spec,
        has_vbat=has_vbat,
        candidates=candidates,
        skipped=skipped,
        pwm_limits=_pwm_limits(p, logs, flights) if pwm else None,
    )


def _logged_mass(
    p: params_lib.ParameterSet, logs: list[FlightLog]
) -> tuple[params_lib.ParameterSet, bool, dict[str, float] | None]:
    """(set, mass known, replacement): when every log states the vehicle mass, that mass is the
    vehicle's (the set's replaced, its inertia kept); raises :class:`SysidError` when the logs
    state different masses.
    """
    logged = [log.meta.get("vehicle", {}).get("mass_kg") for log in logs]
    if not logged or any(m is None for m in logged):
        return p, False, None
    masses = np.asarray(logged, dtype=float)
    if np.ptp(masses) > 1e-3 * float(np.mean(masses)):
        raise SysidError(
            f"the logs state different vehicle masses (metadata field 'vehicle.mass_kg': "
            f"{masses.min():.6g} to {masses.max():.6g} kg); identify each vehicle on its own"
        )
    mass = float(np.mean(masses))
    if abs(mass / p.mass_kg - 1.0) < 1e-9:
        return p, True, None
    replaced = {"declared_kg": float(p.mass_kg), "logged_kg": mass}
    return dataclasses.replace(p, mass_kg=mass), True, replaced


def _dropped_note(dropped: dict[str, str], most: int = 3) -> str:
    """' (dropped: id: why; ...)' for an error message, the first ``most`` flights named."""
    if not dropped:
        return ""
    items = [f"{k}: {v}" for k, v in list(dropped.items())[:most]]
    if len(dropped) > most:
        items.append(f"and {len(dropped) - most} more")
    return " (dropped: " + "; ".join(items) + ")"


def search(prep: Prepared, cfg: SysidConfig, say=lambda msg: None) -> Search:
    """Ranks the candidates on held-out flights and adds the best acceptable one, round after
    round, until none qualifies or ``max_effects`` are added.
    """
    scorer = prep.scorer
    spec = prep.declared_spec
    before = scorer.rollout(spec, scorer.fold_thetas(spec))
    current_err = _rms(before)
    if not np.isfinite(current_err):
        raise SysidError(
            f"no flight has {cfg.horizon_s} s of consecutive good airborne "
            "samples for the held-out rollout error"
        )
    say(f"declared model: held-out rollout error {1000 * current_err:.2f} mm")

    rounds, added = [], []
    lag_taus: list[float] = []
    line_names: tuple[str, ...] = ()
    remaining = list(prep.candidates)
    while True:
        ranking = _rank(scorer, spec, remaining)
        rnd: dict[str, Any] = {"round": len(rounds) + 1, "ranking": ranking, "added": None}
        rounds.append(rnd)
        top = ", ".join(f"{r['name']} {r['explained_fraction_heldout']:.3f}" for r in ranking[:4])
        say(f"round {rnd['round']}: {top}")
        if len(added) >= cfg.max_effects:
            rnd["stop"] = f"at most {cfg.max_effects} effect(s) are added (max_effects)"
            break
        accepted = _first_acceptable(scorer, spec, remaining, ranking, current_err, cfg)
        if accepted is None and len(prep.flights) < cfg.min_flights:
            expr = [r for r in ranking if r["expressible"]][:2]
            rnd["stop"] = (
                f"too few flights ({len(prep.flights)}; at least {cfg.min_flights} needed) to "
                "separate candidates on held-out flights: "
                + ", ".join(f"{r['name']} {r['explained_fraction_heldout']:.3f}" for r in expr)
                + " cannot be told apart; add flights"
            )
            break
        if accepted is None:
            rnd["stop"] = (
                "no candidate the simulator can express explains at least "
                f"{cfg.min_explained:.0%} of the held-out residual with plausible "
                f"parameters and cuts the held-out rollout error by "
                f"{cfg.min_error_reduction:.0%}"
            )
            break
        cand, new_spec, err, taus = accepted
        rnd["added"] = cand.name
        rnd["heldout_error_without_m"] = current_err
        rnd["heldout_error_with_m"] = err
        if cand.lag:
            lag_taus = taus
        if cand.motor_map is not None:
            line_names = tuple(next(r for r in ranking if r["name"] == cand.name)["line_params"])
        added.append(cand)
        spec, current_err = new_spec, err
        remaining = [c for c in remaining if c.name != cand.name]
        if cand.name == "rotor_drag":
            remaining = [c for c in remaining if c.name != "drag_airspeed"]
    return Search(spec, rounds, added, lag_taus, before, line_names)


def _rank(scorer: Scorer, spec, remaining: list[Candidate]) -> list[dict[str, Any]]:
    """The remaining candidates on top of ``spec``, most of the held-out residual first."""
    base = scorer.baseline(spec)
    ranking = []
    for cand in remaining:
        sc = scorer.score(spec, base, cand)
        ranking.append(
            {
                "name": cand.name,
                **sc,
                "expressible": CANDIDATES[cand.name][1],
                "description": CANDIDATES[cand.name][0],
            }
        )
    ranking.sort(key=lambda r: -r["explained_fraction_heldout"])
    return ranking


def _first_acceptable(scorer: Scorer, spec, remaining, ranking, current_err, cfg: SysidConfig):
    """(candidate, spec, held-out error, per-fold lags) of the first expressible candidate in
    rank order that explains enough, fits plausibly and cuts the rollout error; None if none.
    The rows of candidates tried and rejected get a ``rejected`` reason.
    """
    everyone = list(range(len(scorer.design.flights)))
    for row in ranking:
        if not row["expressible"]:
            continue
        if row["explained_fraction_heldout"] < cfg.min_explained:
            break
        cand = next(c for c in remaining if c.name == row["name"])
        if (
            cand.name in ("steady_wind", "vertical_wind", "external_force")
            and scorer.indoor
            and row["explained_fraction_heldout"] < cfg.indoor_wind_explained
        ):
            row["rejected"] = (
                "indoor flights with motion capture: a steady wind needs overwhelming "
                f"evidence (>= {cfg.indoor_wind_explained:.0%} of the held-out residual)"
            )
            continue
        if len(scorer.design.flights) < cfg.min_flights:
            row["rejected"] = (
                f"too few flights ({len(scorer.design.flights)} < {cfg.min_flights}) to "
                "separate candidates on held-out flights"
            )
            continue
        tau = None
        taus: list[float] = []
        if cand.lag:
            base = scorer.baseline(spec)
            taus = [
                scorer.refine_lag(spec, cand, k, base[k][0], float(x))
                for k, x in enumerate(row["motor_tau_s_per_fold"])
            ]
            row["motor_tau_s_per_fold"] = taus
            tau = float(np.median(taus))
        if cand.grid:
            value = scorer.refine_grid_value(
                spec, cand, float(np.median(row["grid_value_per_fold"]))
            )
            row["grid_value"] = value
            cand = cand.at(value)
        line = None
        if cand.motor_map is not None:
            if row["explained_fraction_heldout"] < cfg.strong_explained:
                row["rejected"] = (
                    "a motor map holds the declared torque and drag terms: it must explain at "
                    f"least {cfg.strong_explained:.0%} of the held-out residual (strong_explained)"
                )
                continue
            names = tuple(row["line_params"])
            x = _line_on_every_flight(scorer, spec, cand, names)
            row["line"] = dict(zip(names, map(float, x), strict=True))
            bad = _line_out_of_bounds(cand.motor_map, names, x)
            if bad:
                row["rejected"] = "implausible fit: " + bad
                continue
            line = rotor_speed_lib.with_line(cand.motor_map, names, x)
        new_spec = _combine(spec, cand, tau, line)
        theta_all = scorer.fit(new_spec, everyone)[0]
        bad = _out_of_bounds(new_spec, theta_all, [t.name for t in cand.terms])
        if bad:
            row["rejected"] = "implausible fit: " + "; ".join(bad)
            continue
        err = _rms(scorer.rollout(new_spec, scorer.fold_thetas(new_spec)))
        row["heldout_error_with_m"] = err
        strong = row["explained_fraction_heldout"] >= cfg.strong_explained
        if cand.motor_map is not None:
            # fewer free parameters than it holds: the held-out residual decides
            row["accepted"] = (
                "explains most of the held-out residual with fewer free parameters than the "
                "declared terms it holds (the rollout error is not a condition)"
            )
            return cand, new_spec, err, taus
        if not err < (1.0 - cfg.min_error_reduction) * current_err and not (
            strong and err <= current_err
        ):
            row["rejected"] = (
                f"held-out rollout error {1000 * current_err:.2f} -> "
                f"{1000 * err:.2f} mm, not a {cfg.min_error_reduction:.0%} "
                "cut"
                + (
                    " (explaining most of the held-out residual, it may not raise it)"
                    if strong
                    else ""
                )
            )
            continue
        return cand, new_spec, err, taus
    return None


def _line_on_every_flight(scorer: Scorer, spec, cand: Candidate, names) -> np.ndarray:
    """The motor-map candidate's line parameters ``names`` fitted on every flight."""
    everyone = list(range(len(scorer.design.flights)))
    scales = scorer.fit(spec, everyone)[1]
    spec_c, stacks = scorer.map_stacks(spec, cand)
    bounds = rotor_speed_lib.line_bounds(cand.motor_map, names)
    return rotor_speed_lib.fit_line(stacks.only(names), spec_c, scales, bounds)[0]


def _line_out_of_bounds(mm: MotorMap, names, x: np.ndarray) -> str:
    """Why a fitted line is implausible ('' when it is not): a parameter on or outside its
    range (:func:`~suite.sysid.rotor_speed.line_bounds`; the fit stops at the edge).
    """
    out = []
    for n, v, (lo, hi) in zip(names, x, rotor_speed_lib.line_bounds(mm, names), strict=True):
        margin = 1e-6 * (hi - lo)
        if not lo + margin < v < hi - margin:
            out.append(f"{n} = {v:.4g} at or outside ({lo:.4g}, {hi:.4g})")
    return "; ".join(out)


def fit(prep: Prepared, found: Search, cfg: SysidConfig) -> Fit:
    """Fits the final and the declared model on every flight: parameters with block-bootstrap
    intervals, window residuals, the held-out rollout errors after, the SINDy terms left.
    """
    scorer, spec = prep.scorer, found.spec
    after = scorer.rollout(spec, scorer.fold_thetas(spec))
    everyone = list(range(len(prep.flights)))
    theta, scales, X, r0 = scorer.fit(spec, everyone)
    blocks = fit_lib.block_ids(prep.design, everyone, block_s=np.inf)  # one per flight
    draws = fit_lib.bootstrap(
        X, r0, scales, spec, blocks, cfg.bootstrap, np.random.default_rng(cfg.seed)
    )
    res_after = fit_lib.residual(X, r0, theta)
    th_decl, _, Xd, r0d = scorer.fit(prep.declared_spec, everyone)
    lo, hi = np.percentile(np.array([physical(spec, d) for d in draws]), [2.5, 97.5], axis=0)
    line_ci = None
    if spec.motor_map is not None and found.line_names:
        names = found.line_names
        stacks = rotor_speed_lib.MapStacks.build(prep.design, spec, everyone, spec.motor_map, names)
        x = np.array([getattr(spec.motor_map, n) for n in names])
        ci = rotor_speed_lib.line_interval(
            stacks,
            spec,
            scales,
            rotor_speed_lib.line_bounds(prep.motor_map, names),
            x,
            cfg.bootstrap,
            np.random.default_rng(cfg.seed),
        )
        line_ci = {n: (float(a), float(b)) for n, (a, b) in zip(names, ci, strict=True)}
    return Fit(
        theta=theta,
        theta_physical=physical(spec, theta),
        ci_low=lo,
        ci_high=hi,
        declared_theta=th_decl,
        res_before=fit_lib.residual(Xd, r0d, th_decl),
        res_after=res_after,
        after=after,
        sindy_terms=scorer.sindy_terms(spec, prep.has_vbat),
        support=_support(spec, X, scales),
        line_ci=line_ci,
    )


def _support(spec, X: np.ndarray, scales: np.ndarray) -> dict[str, float]:
    """Per parameter with a prior (``term.param``): the data's precision over the prior's,
    sum of its squared scaled feature over the windows times sigma^2. Far above 1, the flights
    set the value; near or below 1, the prior does (the flights do not excite it).
    """
    out = {}
    sl = spec.slices()
    for term in spec.terms:
        if term.name not in spec.priors:
            continue
        _, sigma = spec.priors[term.name]
        for j, pname in enumerate(term.params):
            col = X[:, :, sl[term.name].start + j] / scales[None, :]
            out[f"{term.name}.{pname}"] = float(np.sum(col**2) * sigma[j] ** 2)
    return out


def document(prep: Prepared, found: Search, final: Fit, cfg: SysidConfig) -> dict[str, Any]:
    """The result document: plain data (numbers, strings, lists, dicts), written as the
    ``--json`` output and read by the report and the parameter-set writer.
    """
    p, spec = prep.params, found.spec
    too_few = len(prep.flights) < cfg.min_flights
    fitted = _fitted_terms(spec, final, found.lag_taus)
    if final.line_ci is not None and spec.motor_map is not None:
        fitted["motor_map"] = _motor_map_entry(prep, spec, final.line_ci)
        for name in rotor_speed_lib.HELD:
            if name in fitted:
                fitted[name]["held"] = "at the set's value by the motor_map candidate"
    effects_added = [
        {
            "name": cand.name,
            "params": fitted.get(cand.name, {}).get("params", {}),
            "params_ci": fitted.get(cand.name, {}).get("params_ci", {}),
            "units": fitted.get(cand.name, {}).get("units", {}),
            **(
                {"shape": fitted[cand.name]["shape"]}
                if "shape" in fitted.get(cand.name, {})
                else {}
            ),
        }
        for cand in found.added
    ]
    decl = prep.declared_spec
    decl_phys = physical(decl, final.declared_theta)
    moved = _declared_moved(
        decl, fitted, cfg, 1.0 if prep.mass_known else 1.0 / thrust_scale(spec, final.theta)
    )
    if "ground_effect_shape" in fitted:
        moved.append(_shape_finding(p, fitted["ground_effect_shape"]))
    if "motor_map" in fitted:
        moved.append(_motor_map_finding(fitted["motor_map"]))
    if prep.mass_from_logs is not None:
        moved.insert(0, _logged_mass_finding(prep.mass_from_logs))
    before, after = _rms(found.before), _rms(final.after)
    result = {
        "format": "crazyland-sysid-v1",
        "params_in": p.summary() | {"name": p.name},
        "inputs": "pwm" if prep.pwm else "rpm",
        "motor_map": (motor_map_lib.map_dict(prep.motor_map) | {"pwm_limits": prep.pwm_limits})
        if prep.pwm
        else None,
        "thrust_stand": prep.stand.as_dict() if prep.stand else None,
        "flights": [fd.flight_id for fd in prep.flights],
        "flights_dropped": prep.dropped,
        "folds": [[prep.flights[i].flight_id for i in f] for f in prep.folds],
        **_exclusions(prep.flights),
        "declared_fit": {
            t.name: {
                "params": {
                    n: float(v)
                    for n, v in zip(t.params, decl_phys[decl.slices()[t.name]], strict=True)
                }
            }
            for t in decl.terms
        },
        "effects_ranked": [
            {
                "name": r["name"],
                "explained_fraction_heldout": r["explained_fraction_heldout"],
                "expressible": r["expressible"],
            }
            for r in found.rounds[0]["ranking"]
        ],
        # with too few flights an interval over flights means nothing: no finding
        "declared_moved": [] if too_few else moved,
        "declared_moved_unconfirmed": moved if too_few else [],
        "declared_support": final.support,
        "too_few_flights": too_few,
        "indoor_mocap": prep.scorer.indoor,
        "interval_method": "95 % bootstrap over flights (whole flights resampled)",
        "effects_skipped": prep.skipped,
        "rounds": found.rounds,
        "effects_added": effects_added,
        "fitted": fitted,
        "motor_tau_s": spec.tau_s,
        "heldout_metric": _heldout_metric(cfg),
        "regression_heldout_error_declared_refit": before,
        "regression_heldout_error_identified": after,
        "regression_heldout_error_ratio": after / before if before else None,
        "regression_heldout_error_per_flight": {
            "declared_refit": _per_flight_rms(found.before),
            "identified": _per_flight_rms(final.after),
        },
        "heldout_error_kind": (
            "before = the set as given, replayed through the simulator on every flight (it "
            "was fitted to none); after: only with --validate (the identified set replayed "
            "through the simulator on held-out flights)"
        ),
        "heldout_error_before": None,
        "heldout_error_after": None,
        "heldout_error_ratio": None,
        "heldout_error_per_flight": {"before": {}, "after": {}},
        "residual_rms": {
            "before": _channel_rms(final.res_before),
            "after": _channel_rms(final.res_after),
            "unit": "m/s^2 (world acceleration), rad/s^2 (body angular acceleration)",
        },
        "sindy_terms": final.sindy_terms,
        "config": dataclasses.asdict(cfg),
        "run_time_s": None,
        "mass_known": prep.mass_known,
        "mass_from_logs": prep.mass_from_logs,
    }
    return plain(result)


_MEANING = {
    ("thrust", "thrust_scale"): "mass or thrust",
    ("rotor_torque", "torque_scale"): "roll-pitch torque / inertia",
    ("yaw_torque", "km_scale"): "yaw reaction torque / inertia",
    ("yaw_inertia", "izz_over_ixx"): "yaw inertia I_zz / I_xx",
    ("ground_effect", "coeff"): "ground-effect coefficient",
    ("drag", "k_xy_n_s_per_m_rad"): "horizontal rotor drag",
    ("drag", "k_z_n_s_per_m_rad"): "vertical rotor drag",
}


def _declared_moved(decl, fitted: dict, cfg: SysidConfig, mass_ratio: float = 1.0) -> list[dict]:
    """Declared parameters the fit moves from the set's value: by more than ``moved_rel``
    with the interval over flights excluding the set's value. Each is a finding, written into
    the new set. The drag coefficients are compared as written (times ``mass_ratio``, the
    identified over the set's mass when the logs do not state it), so that a mass error is
    one finding, not three.
    """
    out = []
    for term in decl.terms:
        entry = fitted.get(term.name)
        if entry is None:
            continue
        scale = mass_ratio if term.name == "drag" else 1.0
        for pname, prior in zip(term.params, np.atleast_1d(term.nominal), strict=True):
            if pname in term.nuisance:
                continue
            value = entry["params"][pname] * scale
            lo, hi = (x * scale for x in entry["params_ci"][pname])
            if prior == 0 or not np.isfinite(value):
                continue
            change = value / prior - 1.0
            if abs(change) > cfg.moved_rel and not lo <= prior <= hi:
                what = _MEANING.get((term.name, pname), f"{term.name}.{pname}")
                out.append(
                    {
                        "term": term.name,
                        "param": pname,
                        "declared": float(prior),
                        "fitted": float(value),
                        "ci95": [float(lo), float(hi)],
                        "change_rel": float(change),
                        "finding": f"{what}: {100 * change:+.0f} %",
                    }
                )
    return out


def _logged_mass_finding(m: dict[str, float]) -> dict:
    """The finding of a logged mass that replaced the set's (stated, so its interval is a point)."""
    declared, logged = m["declared_kg"], m["logged_kg"]
    change = logged / declared - 1.0
    return {
        "term": "body",
        "param": "mass_kg",
        "declared": float(declared),
        "fitted": float(logged),
        "ci95": [float(logged), float(logged)],
        "change_rel": float(change),
        "finding": f"mass (stated in the logs): {100 * change:+.0f} % "
        f"({1000 * declared:.1f} -> {1000 * logged:.1f} g)",
    }


def _shape_finding(p: params_lib.ParameterSet, entry: dict) -> dict:
    """The finding that the ground effect has another shape than the set declares."""
    c = entry["params"]["coeff"]
    lo, hi = entry["params_ci"]["coeff"]
    return {
        "term": "ground_effect",
        "param": "shape",
        "declared": float(p.ge_coeff),
        "fitted": float(c),
        "ci95": [float(lo), float(hi)],
        "change_rel": float(c / p.ge_coeff - 1.0) if p.ge_coeff else float("nan"),
        "finding": f"ground-effect shape: {p.ge_shape} -> {entry['shape']} (coefficient "
        f"{p.ge_coeff:.4g} -> {c:.4g})",
    }


#: units of the motor map's line parameters
_LINE_UNITS = {"rpm_const": "rpm", "rpm_per_pwm": "rpm per PWM count"}


def _motor_map_entry(prep: Prepared, spec, ci: dict[str, tuple[float, float]]) -> dict:
    """The fitted motor map: its line parameters with their intervals over flights, the
    declared line, and the rotor-speed change it means at the median logged command of the
    fitted samples.
    """
    mm0, mm = prep.motor_map, spec.motor_map
    pwm = np.concatenate([fd.pwm[fd.valid].ravel() for fd in prep.flights if fd.pwm is not None])
    pwm_median = float(np.median(pwm[pwm > 0])) if np.any(pwm > 0) else float("nan")
    rpm0 = mm0.rpm_const + mm0.rpm_per_pwm * pwm_median
    rpm = mm.rpm_const + mm.rpm_per_pwm * pwm_median
    return {
        "params": {n: float(getattr(mm, n)) for n in ci},
        "params_ci": {n: [float(a), float(b)] for n, (a, b) in ci.items()},
        "units": {n: _LINE_UNITS[n] for n in ci},
        "declared": {n: float(getattr(mm0, n)) for n in _LINE_UNITS},
        "pwm_median": pwm_median,
        "rotor_speed_change_at_median": float(rpm / rpm0 - 1.0),
        "held": list(rotor_speed_lib.HELD),
        "ci_note": "95 % bootstrap over flights (the line refitted on each draw)",
    }


def _motor_map_finding(entry: dict) -> dict:
    """The finding that the rotors follow another PWM-to-rpm line than the set's map, named
    by the line parameter that moved most.
    """
    params, declared = entry["params"], entry["declared"]
    change = {n: params[n] / declared[n] - 1.0 for n in params}
    lead = max(change, key=lambda n: abs(change[n]))
    moves = ", ".join(
        f"{n} {declared[n]:.5g} -> {params[n]:.5g} ({100 * change[n]:+.1f} %)" for n in params
    )
    return {
        "term": "motor_map",
        "param": lead,
        "declared": float(declared[lead]),
        "fitted": float(params[lead]),
        "ci95": [float(x) for x in entry["params_ci"][lead]],
        "change_rel": float(change[lead]),
        "finding": f"motor map: {moves}; rotor speed "
        f"{100 * entry['rotor_speed_change_at_median']:+.1f} % at the median command "
        f"{entry['pwm_median']:.0f}",
    }


def _fitted_terms(spec, final: Fit, lag_taus: list[float]) -> dict[str, dict]:
    """Per term of the final model: physical parameters, 95 % intervals, units."""
    sl = spec.slices()
    theta, lo, hi = final.theta_physical, final.ci_low, final.ci_high
    fitted = {}
    for term in spec.terms:
        s = sl[term.name]
        fitted[term.name] = {
            "params": {n: float(v) for n, v in zip(term.params, theta[s], strict=True)},
            "params_ci": {
                n: [float(a), float(b)] for n, a, b in zip(term.params, lo[s], hi[s], strict=True)
            },
            "units": dict(zip(term.params, term.units, strict=True)),
        }
        if isinstance(term, T.GroundEffect):
            fitted[term.name]["shape"] = term.shape
    if spec.tau_s and lag_taus:
        fitted["motor_lag"] = {
            "params": {"motor_tau_s": spec.tau_s},
            "params_ci": {"motor_tau_s": [min(lag_taus), max(lag_taus)]},
            "units": {"motor_tau_s": "s"},
            "ci_note": "range of the per-fold optima on the search grid",
        }
    return fitted


def _exclusions(flights: list[FlightData]) -> dict[str, Any]:
    """``samples_used`` and ``excluded_samples`` (the checks' total, the counts per reason
    summed over flights, per flight) of the result document.
    """
    excl_total: dict[str, int] = {}
    per_flight = {}
    for fd in flights:
        per_flight[fd.flight_id] = fd.excluded
        for k, v in fd.excluded.items():
            excl_total[k] = excl_total.get(k, 0) + int(v)
    used = excl_total.pop("used", 0)
    total_excluded = excl_total.pop("total", 0)
    return {
        "samples_used": used,
        "excluded_samples": {
            "count": total_excluded,
            "reasons": excl_total,
            "per_flight": per_flight,
            "note": "'count' is the log quality checks' total; on_or_near_floor and "
            "floor_contact are samples the flight model does not cover",
        },
    }


def _heldout_metric(cfg: SysidConfig) -> dict[str, str]:
    return {
        "name": "rollout_position_error_rms",
        "unit": "m",
        "description": (
            f"RMS over start points (every {cfg.rollout_stride_s} s) of "
            f"held-out flights of the distance between logged and "
            f"predicted position after a {cfg.horizon_s} s open-loop "
            "rollout of the full rigid-body model from the logged state "
            "with the logged inputs; each flight predicted by the model "
            "fitted on the other folds"
        ),
    }


def _per_flight_rms(errors: dict[str, np.ndarray]) -> dict[str, float | None]:
    return {k: (float(np.sqrt(np.mean(v**2))) if v.size else None) for k, v in errors.items()}


def _channel_rms(res: np.ndarray) -> dict[str, float]:
    return {c: float(np.sqrt(np.mean(res[:, k] ** 2))) for k, c in enumerate(T.CHANNELS)}


def plain(x: Any) -> Any:
    """``x`` with numpy scalars and arrays as Python numbers and lists, tuples as lists and
    keys as strings (NaN stays NaN).
    """
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x
