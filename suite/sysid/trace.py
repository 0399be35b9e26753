"""Closing the loop: fit the declared model, rank candidate effects on held-out flights, add
the best, repeat; report the held-out error before and after.

The procedure (:func:`identify`):

1. *Declared model.* The parameter set's own terms (rotor thrust and yaw torque with a common
   scale, which absorbs a mass or thrust-coefficient error; the rotors' roll and pitch
   torques with a scale of their own, which absorbs an inertia error; Eq. 5 drag and the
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
from typing import Any

import numpy as np

from suite import params as params_lib
from suite.flightlog import FlightLog
from suite.sysid import fit as fit_lib
from suite.sysid import rollout as rollout_lib
from suite.sysid import sindy as sindy_lib
from suite.sysid import terms as T
from suite.sysid.data import FlightData, SysidError, prepare
from suite.sysid.motor_map import MotorMap, declared, fit_thrust_stand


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
    sindy_threshold: float = 0.05


#: Candidate effects: name -> (what it is, whether the simulator can express it)
CANDIDATES: dict[str, tuple[str, bool]] = {
    "ground_effect": ("Shi et al. ground effect, extra thrust c (r_p / 4h)^2 per rotor", True),
    "battery_voltage": ("thrust changing with the battery voltage at a given command", True),
    "motor_asymmetry": ("one thrust scale per rotor (a weak or strong motor)", True),
    "drag_airspeed": ("drag proportional to the airspeed (constant coefficients)", True),
    "rotor_drag": ("Eq. 5 drag, proportional to airspeed and rotor speed", True),
    "steady_wind": ("a uniform steady wind seen through the drag", True),
    "motor_lag": ("first-order lag between commanded and actual rotor speed", True),
    "com_offset": ("centre of mass off the rotors' centre (x, y)", True),
    "yaw_torque": ("rotor reaction-torque coefficient off by a factor", True),
    "external_force": ("a constant force in the world frame", False),
    "sindy": ("sparse regression over generic state and input features", False),
}


@dataclass
class Candidate:
    name: str
    terms: list  # extra terms
    replaces: tuple[str, ...] = ()
    lag: bool = False  # a motor time constant searched on lag_grid_s
    sindy: bool = False
    priors: dict = field(default_factory=dict)


# ---- setting up -----------------------------------------------------------------------------


def _rest_com_height(p: params_lib.ParameterSet) -> float:
    from suite.crazyflie import make_physics

    return float(make_physics(p).rest_height())


def _declared_spec(
    veh: T.Vehicle, p: params_lib.ParameterSet, mm: MotorMap, pwm: bool, cfg: SysidConfig
) -> tuple[fit_lib.ModelSpec, T.Thrust]:
    gain = None
    if pwm and mm.thrust_per_volt:

        def gain(s, mm=mm):
            return mm.thrust_gain(s.vbat)

    thrust = T.Thrust(veh, thrust_gain=gain)
    terms: list = [thrust, T.RotorTorque(veh, thrust)]
    priors = {
        "thrust": (np.ones(1), np.array([cfg.prior_rel])),
        "rotor_torque": (np.ones(1), np.array([cfg.prior_rel])),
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
    else:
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
            replaces=("thrust",),
            priors={"motor_asymmetry": (np.ones(4), np.full(4, cfg.prior_rel))},
        )
    )
    out.append(Candidate("drag_airspeed", [T.LinearDrag(veh)]))
    if p.has("drag"):
        skipped["rotor_drag"] = "declared by the parameter set (its coefficients are fitted)"
        if max(veh.drag_k) > 0:
            out.append(Candidate("steady_wind", [T.SteadyWind(veh)]))
    else:
        out.append(Candidate("rotor_drag", [T.RotorDrag(veh)]))
        skipped["steady_wind"] = "needs a drag model (the parameter set declares none)"
    out.append(Candidate("motor_lag", [], lag=True))
    out.append(Candidate("com_offset", [T.ComOffset(veh, thrust)]))
    out.append(Candidate("yaw_torque", [T.YawTorque(veh)]))
    out.append(Candidate("external_force", [T.ExternalForce(veh)]))
    out.append(Candidate("sindy", [], sindy=True))
    return out, skipped


def _combine(base: fit_lib.ModelSpec, cand: Candidate, tau: float | None = None):
    terms = [t for t in base.terms if t.name not in cand.replaces] + list(cand.terms)
    spec = base.with_terms(terms, tau)
    for name in cand.replaces:
        spec.priors.pop(name, None)
    spec.priors.update(cand.priors)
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
            else:
                spec = _combine(base_spec, cand)
            sse, theta = self.heldout_sse(spec, k, scales)
            sse_c += sse
            thetas.append(theta)
        out = {"explained_fraction_heldout": 1.0 - sse_c / sse_b if sse_b > 0 else 0.0}
        if cand.lag:
            out["motor_tau_s_per_fold"] = taus
        return out

    def _best_lag(self, base_spec, cand, fold: int, scales) -> float:
        """The motor time constant with the least training residual: the best point of the
        grid, refined by a parabola through it and its neighbours."""
        grid = list(self.cfg.lag_grid_s)
        sse = []
        for tau in grid:
            spec = _combine(base_spec, cand, tau)
            theta, _, X, r0 = self.fit(spec, self.train[fold], scales, cache=tau == 0.0)
            sse.append(fit_lib.weighted_sse(fit_lib.residual(X, r0, theta), scales))
        j = int(np.argmin(sse))
        if 0 < j < len(grid) - 1:
            x, y = np.array(grid[j - 1 : j + 2]), np.array(sse[j - 1 : j + 2])
            a, b, _ = np.polyfit(x, y, 2)
            if a > 0:
                return float(np.clip(-b / (2 * a), x[0], x[2]))
        return float(grid[j])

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
                sindy_lib.window_library(self.design, i, spec.tau_s, with_vbat)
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


# ---- the loop ---------------------------------------------------------------------------------


def identify(
    logs: list[FlightLog],
    params: str = params_lib.NOMINAL,
    config: SysidConfig = SysidConfig(),
    thrust_stand=None,
    progress=None,
) -> dict[str, Any]:
    """Run the loop on flight logs (see the module docstring); returns the result document.

    ``thrust_stand``: Bitcraze load-cell records (:mod:`suite.flightlog.thrust_stand`); when
    given and the logs are PWM logs, the declared motor map and kf come from them (the map
    without its battery term, which stays a candidate).
    """
    t_start = time.perf_counter()
    say = progress or (lambda msg: None)
    cfg = config
    params_path = params_lib.resolve_path(params).resolve()
    p = params_lib.load(params_path)
    mass_known = all(log.meta.get("vehicle", {}).get("mass_kg") is not None for log in logs)
    if len(logs) < 2:
        raise SysidError(
            f"need at least 2 flights for a flight-wise held-out split, got {len(logs)}"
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
        fd = prepare(log, veh, mm, rest, cfg.window_s, cfg.min_height_m)
        if fd.windows.shape[0] < 2:
            dropped[fd.flight_id] = "fewer than 2 usable windows"
            continue
        flights.append(fd)
    if len(flights) < 2:
        raise SysidError(f"only {len(flights)} flight(s) have usable samples; need 2")
    say(f"{len(flights)} flights, {sum(f.windows.shape[0] for f in flights)} windows")

    design = fit_lib.Design(flights, veh)
    folds = make_folds([f.flight_id for f in flights], cfg.folds, cfg.seed)
    scorer = Scorer(design, folds, cfg)
    spec, thrust = _declared_spec(veh, p, mm, pwm, cfg)
    has_vbat = all(f.vbat is not None for f in flights)
    candidates, skipped = _candidates(veh, p, thrust, pwm, has_vbat, mm, cfg)
    declared_spec = spec

    base_thetas = scorer.fold_thetas(spec)
    before = scorer.rollout(spec, base_thetas)
    current_err = _rms(before)
    if not np.isfinite(current_err):
        raise SysidError(
            f"no flight has {cfg.horizon_s} s of consecutive good airborne "
            "samples for the held-out rollout error"
        )
    say(f"declared model: held-out rollout error {1000 * current_err:.2f} mm")

    rounds, added = [], []
    lag_taus: list[float] = []
    remaining = list(candidates)
    while True:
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
        rnd: dict[str, Any] = {"round": len(rounds) + 1, "ranking": ranking, "added": None}
        rounds.append(rnd)
        top = ", ".join(f"{r['name']} {r['explained_fraction_heldout']:.3f}" for r in ranking[:4])
        say(f"round {rnd['round']}: {top}")
        if len(added) >= cfg.max_effects:
            rnd["stop"] = f"at most {cfg.max_effects} effect(s) are added (max_effects)"
            break
        accepted = None
        for row in ranking:
            if not row["expressible"]:
                continue
            if row["explained_fraction_heldout"] < cfg.min_explained:
                break
            cand = next(c for c in remaining if c.name == row["name"])
            tau = None
            taus: list[float] = []
            if cand.lag:
                taus = [float(x) for x in row["motor_tau_s_per_fold"]]
                tau = float(np.median(taus))
            new_spec = _combine(spec, cand, tau)
            theta_all = scorer.fit(new_spec, list(range(len(flights))))[0]
            bad = _out_of_bounds(new_spec, theta_all, [t.name for t in cand.terms])
            if bad:
                row["rejected"] = "implausible fit: " + "; ".join(bad)
                continue
            err = _rms(scorer.rollout(new_spec, scorer.fold_thetas(new_spec)))
            row["heldout_error_with_m"] = err
            if not err < (1.0 - cfg.min_error_reduction) * current_err:
                row["rejected"] = (
                    f"held-out rollout error {1000 * current_err:.2f} -> "
                    f"{1000 * err:.2f} mm, not a {cfg.min_error_reduction:.0%} "
                    "cut"
                )
                continue
            accepted = (cand, new_spec, err, taus)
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
        added.append(cand)
        spec, current_err = new_spec, err
        remaining = [c for c in remaining if c.name != cand.name]
        if cand.name == "rotor_drag":
            remaining = [c for c in remaining if c.name != "drag_airspeed"]

    after_thetas = scorer.fold_thetas(spec)
    after = scorer.rollout(spec, after_thetas)

    # the final model on every flight, with block-bootstrap intervals
    everyone = list(range(len(flights)))
    theta, scales, X, r0 = scorer.fit(spec, everyone)
    blocks = fit_lib.block_ids(design, everyone)
    draws = fit_lib.bootstrap(
        X, r0, scales, spec, blocks, cfg.bootstrap, np.random.default_rng(cfg.seed)
    )
    res_after = fit_lib.residual(X, r0, theta)
    th_decl, _, Xd, r0d = scorer.fit(declared_spec, everyone)
    raw_theta = theta
    theta = physical(spec, raw_theta)
    lo, hi = np.percentile(np.array([physical(spec, d) for d in draws]), [2.5, 97.5], axis=0)
    res_before = fit_lib.residual(Xd, r0d, th_decl)

    sl = spec.slices()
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
    if spec.tau_s and lag_taus:
        fitted["motor_lag"] = {
            "params": {"motor_tau_s": spec.tau_s},
            "params_ci": {"motor_tau_s": [min(lag_taus), max(lag_taus)]},
            "units": {"motor_tau_s": "s"},
            "ci_note": "range of the per-fold optima on the search grid",
        }
    effects_added = []
    for cand in added:
        name = cand.name
        entry = fitted.get(name, {})
        effects_added.append(
            {
                "name": name,
                "params": entry.get("params", {}),
                "params_ci": entry.get("params_ci", {}),
                "units": entry.get("units", {}),
            }
        )

    excl_total: dict[str, int] = {}
    per_flight = {}
    for fd in flights:
        per_flight[fd.flight_id] = fd.excluded
        for k, v in fd.excluded.items():
            excl_total[k] = excl_total.get(k, 0) + int(v)
    used = excl_total.pop("used", 0)
    total_excluded = excl_total.pop("total", 0)

    def per_flight_errors(errs):
        return {k: (float(np.sqrt(np.mean(v**2))) if v.size else None) for k, v in errs.items()}

    result = {
        "format": "crazyland-sysid-v1",
        "params_in": p.summary() | {"name": p.name},
        "inputs": "pwm" if pwm else "rpm",
        "motor_map": mm.as_dict() if pwm else None,
        "thrust_stand": stand.as_dict() if stand else None,
        "flights": [fd.flight_id for fd in flights],
        "flights_dropped": dropped,
        "folds": [[flights[i].flight_id for i in f] for f in folds],
        "samples_used": used,
        "excluded_samples": {
            "count": total_excluded,
            "reasons": {k: v for k, v in excl_total.items() if k != "used"},
            "per_flight": per_flight,
            "note": "'count' is the log quality checks' total; on_or_near_floor and "
            "floor_contact are samples the flight model does not cover",
        },
        "declared_fit": {
            t.name: {
                "params": {
                    n: float(v)
                    for n, v in zip(
                        t.params,
                        physical(declared_spec, th_decl)[declared_spec.slices()[t.name]],
                        strict=True,
                    )
                }
            }
            for t in declared_spec.terms
        },
        "effects_ranked": [
            {
                "name": r["name"],
                "explained_fraction_heldout": r["explained_fraction_heldout"],
                "expressible": r["expressible"],
            }
            for r in rounds[0]["ranking"]
        ],
        "effects_skipped": skipped,
        "rounds": rounds,
        "effects_added": effects_added,
        "fitted": fitted,
        "motor_tau_s": spec.tau_s,
        "heldout_metric": {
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
        },
        "heldout_error_before": _rms(before),
        "heldout_error_after": _rms(after),
        "heldout_error_per_flight": {
            "before": per_flight_errors(before),
            "after": per_flight_errors(after),
        },
        "residual_rms": {
            "before": _channel_rms(res_before),
            "after": _channel_rms(res_after),
            "unit": "m/s^2 (world acceleration), rad/s^2 (body angular acceleration)",
        },
        "sindy_terms": scorer.sindy_terms(spec, has_vbat),
        "config": dataclasses.asdict(cfg),
        "run_time_s": None,
    }
    ratio = (
        result["heldout_error_after"] / result["heldout_error_before"]
        if result["heldout_error_before"]
        else None
    )
    result["heldout_error_ratio"] = ratio
    result["mass_known"] = mass_known
    result["_internal"] = {
        "params_path": str(params_path),
        "spec": spec,
        "theta": raw_theta,
        "declared_spec": declared_spec,
        "declared_theta": th_decl,
        "design": design,
        "params": p,
        "motor_map": mm,
        "before": before,
        "after": after,
        "res_before": res_before,
        "res_after": res_after,
    }
    result["run_time_s"] = time.perf_counter() - t_start
    return result


def _channel_rms(res: np.ndarray) -> dict[str, float]:
    return {c: float(np.sqrt(np.mean(res[:, k] ** 2))) for k, c in enumerate(T.CHANNELS)}
