"""The intrinsic module's measurements (``crazyland intrinsic``): every number of issue 3.

Sections (each a key of the result):

``effects``     each hidden effect of the default airframes alone: dslpid's landing error and its
                belief error at touchdown on ``land_calm_drift``
``rank``        singular values of the 3M x N design matrix (N = 500, M = 30), the 3-parameter
                fit against N = 500 on the same flights: coefficients, fit time, landings
``main``        the five ``*_drift`` tasks: dslpid, dslpid+corr (Eq. 2, N = 500, M = 30),
                dslpid+corr with the rich basis (part 4), and dslpid on the drift-free twin
                task (a perfect estimate: the floor no correction can go below); sac and
                sac+corr on ``land_extreme_drift`` when a ``sac`` agent is registered
``curve_M``     the reduction against M (spherical N = 500 and rich) on ``land_calm_drift``
``curve_N``     the reduction against N (spherical, M = 30) on ``land_calm_drift``
``residuals``   part 4: what the spherical model leaves, traced on development airframes
                (disjoint from the evaluation airframes) by cross-validated feature families
``onboard``     the live correction's cost per control step: time, floating-point operations,
                memory; against a naive update of all N basis integrals
``real``        the NanoBench real flights (:mod:`.realdata`), when a data path is given

Evaluation landing s (0 <= s < landings) of airframe a uses task seed 100 a + s; calibration
flights use seeds from 10^9 (:mod:`.protocol`): the two never meet. "Reduction" is
1 - mean radial error (corrected) / mean radial error (dslpid) over the same landings, with a
paired two-level bootstrap 95 % interval (airframes resampled, then landings within them).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

import baselines
import suite
from baselines import AgentContext, correction, make_agent
from baselines.correction import CorrectedAgent, euler_matrix
from baselines.error_model import basis as basis_lib
from baselines.error_model import protocol, realdata, residuals
from baselines.error_model.basis import Basis, IncrementalCorrection, LinearRate
from baselines.error_model.fit import calibrate, required_flights
from baselines.error_model.lattice import fibonacci_sphere
from baselines.error_model.model_file import ErrorModel
from leaderboard.studies.opcount import Counted, OpCount, counted, counting_math
from suite import crazyflie, drift
from suite.episode import run_episode
from suite.stats import bootstrap

SEED_STRIDE = 100
CURVE_TASK = "land_calm_drift"
BOTH_MODULES_TASK = "land_extreme_drift"


@dataclass
class StudyConfig:
    airframes: tuple[int, ...] = tuple(range(10))
    landings: int = 20
    tasks: tuple[str, ...] = (
        "land_calm_drift",
        "land_light_drift",
        "land_moderate_drift",
        "land_strong_drift",
        "land_extreme_drift",
    )
    flights: int = protocol.DEFAULT_FLIGHTS
    n_points: int = protocol.DEFAULT_N
    alpha: float = protocol.DEFAULT_ALPHA
    m_values: tuple[int, ...] = (1, 2, 3, 5, 8, 10, 15, 20, 30, 45, 60)
    n_values: tuple[int, ...] = (1, 2, 3, 4, 5, 10, 20, 50, 100, 200, 500, 1000)
    dev_airframes: tuple[int, ...] = (200, 201, 202, 203, 204)
    dev_flights: int = 60
    effect_landings: int = 10
    cost_steps: int = 20000
    boot: int = 2000
    real_data: str | None = None
    sections: tuple[str, ...] = (
        "effects",
        "rank",
        "main",
        "curve_M",
        "curve_N",
        "residuals",
        "onboard",
        "real",
    )

    @classmethod
    def quick(cls, **kw) -> StudyConfig:
        """A smoke-test size (seconds, not minutes); numbers are not meaningful."""
        base = dict(
            airframes=(0, 1),
            landings=2,
            tasks=("land_calm_drift", "land_extreme_drift"),
            flights=6,
            m_values=(1, 6),
            n_values=(1, 3, 50),
            dev_airframes=(200,),
            dev_flights=10,
            effect_landings=1,
            cost_steps=200,
            boot=200,
        )
        base.update(kw)
        return cls(**base)

    def __post_init__(self):
        if not 1 <= self.landings <= SEED_STRIDE:
            raise ValueError(f"landings must be in 1..{SEED_STRIDE}, got {self.landings}")
        if not self.airframes:
            raise ValueError("at least one airframe is needed")
        if set(self.airframes) & set(self.dev_airframes):
            raise ValueError("development and evaluation airframes must differ")

    @property
    def pool_size(self) -> int:
        return max(self.flights, *self.m_values)


# ---------------------------------------------------------------- statistics
def _two_level(stat, shape, boot: int, seed: int) -> list[float]:
    """The 95 % interval of ``stat(ia, il)`` over two-level resamples of an (airframes,
    landings) array: airframes drawn with replacement, then landings within each (the
    :func:`suite.stats.bootstrap` draws ``(A, (A,))`` then ``(L, (A, L))``).
    """
    A, L = shape
    lo, hi = bootstrap(
        lambda ia, il: stat(ia[:, :, None], il),
        [(A, (A,)), (L, (A, L))],
        boot,
        seed,
        quantiles=(0.025, 0.975),
    )
    return [lo, hi]


def mean_ci(values, boot: int = 2000, seed: int = 0) -> dict:
    """Mean of an (airframes, landings) array and its two-level bootstrap 95 % interval."""
    x = np.asarray(values, dtype=float)
    ci = _two_level(lambda ia, il: np.nanmean(x[ia, il], axis=(1, 2)), x.shape, boot, seed)
    return {"mean_m": float(np.nanmean(x)), "ci95_m": ci}


def reduction_ci(base, corrected, boot: int = 2000, seed: int = 0) -> dict:
    """1 - mean(corrected) / mean(base), paired (same landings), with its 95 % interval."""
    b, c = np.asarray(base, dtype=float), np.asarray(corrected, dtype=float)
    if b.shape != c.shape:
        raise ValueError(f"paired arrays differ in shape: {b.shape} and {c.shape}")

    def reduction(ia, il):
        return 1.0 - np.nanmean(c[ia, il], axis=(1, 2)) / np.nanmean(b[ia, il], axis=(1, 2))

    ci = _two_level(reduction, b.shape, boot, seed)
    return {"reduction": float(1.0 - np.nanmean(c) / np.nanmean(b)), "ci95": ci}


# ---------------------------------------------------------------- landings
def final_belief(env, agent) -> np.ndarray:
    """The position (m, world) the agent believes at the end of an episode: the estimator's,
    plus the live correction of a correcting agent.
    """
    p = np.array(env.task.estimator.position_m, dtype=float)
    live = getattr(agent, "live", None)
    return p + live.error_m if live is not None else p


def land(env, agent, seed: int) -> dict:
    """One evaluation landing: the episode record plus the horizontal error of the agent's
    final belief (true minus believed, corrected where the agent corrects).
    """
    rec = run_episode(env, agent, seed)
    d = env.physics.position() - final_belief(env, agent)
    rec["belief_error_m"] = float(math.hypot(d[0], d[1]))
    return rec


class Study:
    """Runs the sections of a :class:`StudyConfig`; ``progress(n, note)`` is called as work
    is done (for a progress bar).
    """

    def __init__(self, config: StudyConfig, progress=None):
        self.cfg = config
        self.progress = progress or (lambda n=1, note="": None)
        self._pools: dict[int, list] = {}
        self._models: dict[tuple, ErrorModel] = {}
        self._envs: dict[tuple, object] = {}
        self._runs: dict[tuple, dict] = {}
        self.landings_csv: list[dict] = []

    # ---- work estimate (for the progress bar) ----
    def work(self) -> int:
        c = self.cfg
        A, L = len(c.airframes), c.landings
        n = 0
        s = c.sections
        if "effects" in s:
            n += 5 * A * c.effect_landings
        if "rank" in s:
            n += 2 * A * L
        if "main" in s:
            n += len(c.tasks) * 4 * A * L + 2 * A * L
        if "curve_M" in s:
            n += sum(2 if m >= 4 else 1 for m in c.m_values) * A * L + A * L
        if "curve_N" in s:
            n += len(c.n_values) * A * L
        if any(k in s for k in ("rank", "main", "curve_M", "curve_N")):
            n += A * c.pool_size
        if "residuals" in s:
            n += len(c.dev_airframes) * c.dev_flights
        return n

    # ---- shared pieces ----
    def env(self, task: str, airframe):

        key = (task, airframe)
        if key not in self._envs:
            kw = {} if airframe is None else {"airframe": airframe}
            self._envs[key] = suite.load("crazyflie", task, kw)
        return self._envs[key]

    def pool(self, airframe: int) -> list:
        if airframe not in self._pools:
            flights, _ = protocol.calibration_flights(
                airframe, self.cfg.pool_size, progress=lambda rec: self.progress(1, "calibration")
            )
            self._pools[airframe] = flights
        return self._pools[airframe]

    def model(
        self, airframe: int, kind: str = "spherical", m: int | None = None, n: int | None = None
    ) -> ErrorModel:
        """The error model of one airframe from the first ``m`` flights of its pool."""
        c = self.cfg
        m = c.flights if m is None else m
        n = (3 if kind == "body3" else c.n_points) if n is None else n
        key = (airframe, kind, m, n)
        if key not in self._models:
            self._models[key] = protocol.calibrate_airframe(
                airframe, m, Basis(kind, n, c.alpha), pool=self.pool(airframe)
            )
        return self._models[key]

    def corrected(self, base_name: str, model: ErrorModel, airframe: int, task: str):

        ctx = AgentContext(task=task, airframe=airframe)
        return CorrectedAgent(make_agent(base_name, ctx), model, name=f"{base_name}+corr")

    def seeds(self, airframe: int) -> list[int]:
        return [SEED_STRIDE * airframe + s for s in range(self.cfg.landings)]

    def fly(self, task: str, agent_for, label: str, env_airframe="same") -> dict[str, np.ndarray]:
        """Land ``agent_for(airframe)`` on every evaluation airframe; returns (A, L) arrays of
        radial and belief errors and landed flags (cached by task and label).
        """
        key = (task, label, env_airframe)
        if key in self._runs:
            return self._runs[key]
        radial, belief, landed = [], [], []
        for a in self.cfg.airframes:
            env = self.env(task, a if env_airframe == "same" else env_airframe)
            agent = agent_for(a)
            r_row, b_row, l_row = [], [], []
            for s in self.seeds(a):
                rec = land(env, agent, s)
                r = rec["radial_error_m"]
                r_row.append(np.nan if r is None else r)
                b_row.append(rec["belief_error_m"])
                l_row.append(rec["outcome"] == "landed")
                self.landings_csv.append(
                    {
                        "task": task,
                        "agent": label,
                        "airframe": a,
                        "seed": s,
                        "outcome": rec["outcome"],
                        "radial_error_m": r,
                        "belief_error_m": rec["belief_error_m"],
                    }
                )
                self.progress(1, f"{label} on {task}")
            radial.append(r_row)
            belief.append(b_row)
            landed.append(l_row)
        self._runs[key] = {
            "radial": np.array(radial),
            "belief": np.array(belief),
            "landed": np.array(landed),
        }
        return self._runs[key]

    def corrected_run(
        self,
        task: str,
        kind: str = "spherical",
        m: int | None = None,
        n: int | None = None,
        base: str = "dslpid",
    ) -> dict[str, np.ndarray]:
        c = self.cfg
        m = c.flights if m is None else m
        n = (3 if kind == "body3" else c.n_points) if n is None else n
        return self.fly(
            task,
            lambda a: self.corrected(base, self.model(a, kind, m, n), a, task),
            f"{base}+corr {kind} M={m} N={n}",
        )

    def summary(self, runs: dict, base: str = "dslpid") -> dict:
        b = self.cfg.boot
        out = {}
        for name, r in runs.items():
            row = {
                "radial": mean_ci(r["radial"], b),
                "belief_error": mean_ci(r["belief"], b),
                "success_rate": float(np.mean(r["landed"])),
            }
            if name != base and base in runs:
                row["reduction_vs_" + base] = reduction_ci(runs[base]["radial"], r["radial"], b)
            out[name] = row
        return out

    # ---- sections ----
    def effects(self) -> dict:

        eye = tuple(map(tuple, np.eye(3)))
        variants = {
            "all": lambda f: f,
            "body_drift_only": lambda f: dataclasses.replace(
                f, velocity_gain_body=eye, yaw_drift_rad_s=0.0, random_walk_m_sqrt_s=0.0
            ),
            "gain_only": lambda f: dataclasses.replace(
                f, drift_per_m_body=(0.0, 0.0, 0.0), yaw_drift_rad_s=0.0, random_walk_m_sqrt_s=0.0
            ),
            "yaw_drift_only": lambda f: dataclasses.replace(
                f,
                drift_per_m_body=(0.0, 0.0, 0.0),
                velocity_gain_body=eye,
                random_walk_m_sqrt_s=0.0,
            ),
            "random_walk_only": lambda f: dataclasses.replace(
                f, drift_per_m_body=(0.0, 0.0, 0.0), velocity_gain_body=eye, yaw_drift_rad_s=0.0
            ),
        }

        agent = make_agent("dslpid")
        out = {}
        for name, fn in variants.items():
            radial, belief = [], []
            for a in self.cfg.airframes:
                env = suite.load("crazyflie", CURVE_TASK, {"airframe": fn(drift.airframe(a))})
                for s in self.seeds(a)[: self.cfg.effect_landings]:
                    rec = land(env, agent, s)
                    radial.append(rec["radial_error_m"])
                    belief.append(rec["belief_error_m"])
                    self.progress(1, f"effect {name}")
            out[name] = {
                "radial_mean_m": float(np.mean(radial)),
                "belief_error_mean_m": float(np.mean(belief)),
            }
        out["task"] = CURVE_TASK
        out["landings"] = len(self.cfg.airframes) * self.cfg.effect_landings
        return out

    def rank(self) -> dict:
        c = self.cfg
        a0 = c.airframes[0]
        flights = self.pool(a0)[: c.flights]
        s = calibrate(flights, Basis("spherical", c.n_points, c.alpha)).singular_values
        per_airframe = []
        for a in c.airframes:
            fl = self.pool(a)[: c.flights]
            t_big = _median_time(
                lambda fl=fl: calibrate(fl, Basis("spherical", c.n_points, c.alpha)), 5
            )
            t_3 = _median_time(lambda fl=fl: calibrate(fl, Basis("body3", 3, c.alpha)), 5)
            w_big = self.model(a, "spherical").rate.drift_per_m_body
            w_3 = self.model(a, "body3").rate.drift_per_m_body
            per_airframe.append(
                {
                    "airframe": a,
                    "max_abs_w_difference_per_m": float(np.max(np.abs(w_big - w_3))),
                    "fit_time_s": {"N": t_big, "3": t_3},
                }
            )
        runs = {
            f"dslpid+corr N={c.n_points}": self.corrected_run(CURVE_TASK),
            "dslpid+corr 3-parameter": self.corrected_run(CURVE_TASK, "body3"),
        }
        r = list(runs.values())
        return {
            "airframe": a0,
            "M": c.flights,
            "N": c.n_points,
            "design_shape": [3 * c.flights, c.n_points],
            "singular_values": [float(x) for x in s],
            "rank": int(np.sum(s > 1e-9 * s[0])),
            "sigma4_over_sigma1": float(s[3] / s[0]) if len(s) > 3 else None,
            "per_airframe": per_airframe,
            "fit_time_median_s": {
                "N": float(np.median([p["fit_time_s"]["N"] for p in per_airframe])),
                "3": float(np.median([p["fit_time_s"]["3"] for p in per_airframe])),
            },
            "landings": self.summary(runs, base="none"),
            "max_abs_landing_difference_m": float(
                np.nanmax(np.abs(r[0]["radial"] - r[1]["radial"]))
            ),
        }

    def main(self) -> dict:

        out = {}
        pooled: dict[str, list] = {}
        for task in self.cfg.tasks:
            twin = crazyflie.DRIFT_TASKS[task]
            runs = {
                "dslpid": self.fly(task, lambda a: make_agent("dslpid"), "dslpid"),
                "dslpid+corr": self.corrected_run(task),
                "dslpid+corr (rich basis)": self.corrected_run(task, "rich"),
                "dslpid, perfect estimate": self.fly(
                    twin, lambda a: make_agent("dslpid"), "dslpid-perfect", env_airframe=None
                ),
            }
            if task == BOTH_MODULES_TASK and "sac" in baselines.AGENTS:
                try:
                    make_agent("sac", AgentContext(task=task, airframe=self.cfg.airframes[0]))
                except Exception as e:  # noqa: BLE001 - recorded, not hidden
                    out["sac_unavailable"] = f"{type(e).__name__}: {e}"
                else:
                    runs["sac"] = self.fly(
                        task,
                        lambda a, t=task: make_agent("sac", AgentContext(task=t, airframe=a)),
                        "sac",
                    )
                    runs["sac+corr"] = self.corrected_run(task, base="sac")
            out[task] = self.summary(runs)
            for name in (
                "dslpid",
                "dslpid+corr",
                "dslpid+corr (rich basis)",
                "dslpid, perfect estimate",
            ):
                pooled.setdefault(name, []).append(runs[name])
        # all drift tasks together: each airframe's landings of every task side by side
        out["all_drift_tasks"] = self.summary(
            {
                name: {k: np.concatenate([r[k] for r in rs], axis=1) for k in rs[0]}
                for name, rs in pooled.items()
            }
        )
        if "sac" not in baselines.AGENTS:
            out["sac_unavailable"] = "no agent 'sac' is registered"
        return out

    def curve_m(self) -> dict:

        base = self.fly(CURVE_TASK, lambda a: make_agent("dslpid"), "dslpid")
        rows = []
        for m in self.cfg.m_values:
            for kind in ("spherical", "rich"):
                if m < required_flights(Basis(kind, self.cfg.n_points, 1.0)):
                    continue
                run = self.corrected_run(CURVE_TASK, kind, m=m)
                rows.append(
                    {
                        "M": m,
                        "basis": kind,
                        "N": self.cfg.n_points,
                        **reduction_ci(base["radial"], run["radial"], self.cfg.boot),
                        "radial_mean_m": float(np.nanmean(run["radial"])),
                        "belief_error_mean_m": float(np.nanmean(run["belief"])),
                    }
                )
        return {
            "task": CURVE_TASK,
            "dslpid_radial_mean_m": float(np.nanmean(base["radial"])),
            "rows": rows,
        }

    def curve_n(self) -> dict:

        base = self.fly(CURVE_TASK, lambda a: make_agent("dslpid"), "dslpid")
        rows = []
        for n in self.cfg.n_values:
            run = self.corrected_run(CURVE_TASK, "spherical", n=n)
            rank = self.model(self.cfg.airframes[0], "spherical", n=n).rank
            rows.append(
                {
                    "N": n,
                    "M": self.cfg.flights,
                    "rank": rank,
                    **reduction_ci(base["radial"], run["radial"], self.cfg.boot),
                    "radial_mean_m": float(np.nanmean(run["radial"])),
                    "belief_error_mean_m": float(np.nanmean(run["belief"])),
                }
            )
        return {
            "task": CURVE_TASK,
            "dslpid_radial_mean_m": float(np.nanmean(base["radial"])),
            "rows": rows,
        }

    def residuals(self) -> dict:
        c = self.cfg
        per = {}
        for a in c.dev_airframes:
            flights, _ = protocol.calibration_flights(
                a, c.dev_flights, progress=lambda rec: self.progress(1, "residuals")
            )
            per[a] = residuals.analyse(flights, Basis("spherical", c.n_points, c.alpha), folds=5)
        fams = list(next(iter(per.values()))["families"])
        mean = {
            f: float(np.mean([p["families"][f]["explained"] for p in per.values()])) for f in fams
        }
        second: dict[str, list[float]] = {}
        for p in per.values():
            for f, v in p["second_round"]["families"].items():
                second.setdefault(f, []).append(v["explained"])
        picks = [p["second_round"]["with"] for p in per.values()]
        return {
            "dev_airframes": list(c.dev_airframes),
            "flights_per_airframe": c.dev_flights,
            "folds": 5,
            "explained_mean": mean,
            "first_pick": {f: picks.count(f) for f in sorted(set(picks))},
            "second_round_explained_mean": {f: float(np.mean(v)) for f, v in second.items()},
            "heading_regression_r2_mean": float(
                np.mean([p["heading_regression"]["r2_horizontal"] for p in per.values()])
            ),
            "spherical_rms_xy_mean_m": float(
                np.mean([p["spherical_rms_xy_m"] for p in per.values()])
            ),
            "per_airframe": {str(k): v for k, v in per.items()},
            "winner": max(mean, key=mean.get),
        }

    def onboard(self) -> dict:
        return onboard_cost(self.cfg.n_points, self.cfg.cost_steps)

    def real(self) -> dict | None:
        if self.cfg.real_data is None:
            return None
        flights = realdata.load_flights([self.cfg.real_data])
        out = realdata.evaluate(flights, n_points=self.cfg.n_points, alpha=self.cfg.alpha)
        out["path"] = str(self.cfg.real_data)
        return out

    def run(self) -> dict:
        out: dict = {
            "config": {
                k: (list(v) if isinstance(v, tuple) else v)
                for k, v in dataclasses.asdict(self.cfg).items()
            }
        }
        times = {}
        for name, fn in (
            ("effects", self.effects),
            ("rank", self.rank),
            ("main", self.main),
            ("curve_M", self.curve_m),
            ("curve_N", self.curve_n),
            ("residuals", self.residuals),
            ("onboard", self.onboard),
            ("real", self.real),
        ):
            if name not in self.cfg.sections:
                continue
            t0 = time.perf_counter()
            out[name] = fn()
            times[name] = round(time.perf_counter() - t0, 1)
        out["wall_time_s"] = times
        return out


def _median_time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


# ---------------------------------------------------------------- onboard cost
class NaiveSphericalCorrection:
    """Eq. 2 updated the literal way: all N basis integrals every step (for the cost
    comparison only; it predicts what IncrementalCorrection predicts, at O(N) per step).
    """

    def __init__(self, coefficients, alpha: float, n_points: int):
        self.c = np.asarray(coefficients, dtype=float)
        self.alpha = float(alpha)
        self.B = fibonacci_sphere(n_points)
        self.integrals = np.zeros((n_points, 3))
        self.prev = np.zeros((n_points, 3))
        self.error_m = np.zeros(3)

    def reset(self, v, R) -> None:
        self.integrals[:] = 0.0
        self.prev = math.sqrt(float(v @ v)) * self.B @ R.T

    def update(self, v, R, dt_s: float) -> None:
        f = math.sqrt(float(v @ v)) * self.B @ R.T  # (N, 3): |v| R b_i for every i
        self.integrals += 0.5 * dt_s * (f + self.prev)
        self.prev = f
        self.error_m = self.alpha * (self.c @ self.integrals)

    @property
    def state_bytes(self) -> int:
        return (
            self.c.nbytes
            + self.B.nbytes
            + self.integrals.nbytes
            + self.prev.nbytes
            + self.error_m.nbytes
        )


def flops_per_step(kind: str, n_points: int = 500) -> dict:
    """Floating-point operations of one live-correction step, counted by running the code.

    One step is what a ``+corr`` agent computes per control step: the rotation from the
    believed Euler angles (:func:`baselines.correction.euler_matrix`), the update of the
    error's integrator (``spherical``: :class:`IncrementalCorrection` on the collapsed rate;
    ``rich``: the same with the gain matrix and the yaw term; ``naive_N``: all N basis
    integrals, :class:`NaiveSphericalCorrection`) and the corrected observation. They run on
    counting numbers (:mod:`leaderboard.studies.opcount`), so the figures are what the code
    does.
    """
    rng = np.random.default_rng(0)
    count = OpCount()
    with counting_math(count, correction, basis_lib, sys.modules[__name__]):
        w = np.array([0.02, -0.01, 0.005])
        if kind == "naive_N":
            live = NaiveSphericalCorrection(rng.normal(size=n_points), 0.05, n_points)
        else:
            gain = 0.02 * rng.normal(size=(3, 3)) if kind == "rich" else np.zeros((3, 3))
            live = IncrementalCorrection(LinearRate(w, gain, 0.001 if kind == "rich" else 0.0))
        v0, e0 = rng.normal(0, 0.5, 3), rng.normal(0, 0.3, 3)
        live.reset(v0, correction.euler_matrix(e0))
        if kind == "naive_N":  # its in-place sum needs a state of counting numbers
            live.integrals, live.prev = counted(live.integrals, count), counted(live.prev, count)
        count.reset()  # one update only
        v = counted(rng.normal(0, 0.5, 3), count)
        R = correction.euler_matrix(counted(rng.normal(0, 0.3, 3), count))
        live.update(v, R, Counted(0.02, count))
        obs = {"position": counted(rng.normal(size=3), count), "velocity": v}
        correction.corrected_observation(obs, live.error_m, getattr(live, "rate_m_s", np.zeros(3)))
    return {"arithmetic": count.arithmetic, "sqrt": count.sqrt, "sin_cos": count.sin_cos}


def onboard_cost(n_points: int = 500, steps: int = 20000, seed: int = 0) -> dict:
    """Measured time per control step of the live update (this machine, Python/numpy), its
    counted operations and its state's size; against the naive O(N) update.
    """
    rng = np.random.default_rng(seed)
    v = rng.normal(0, 0.5, (steps, 3))
    e = rng.normal(0, 0.3, (steps, 3))
    rate = LinearRate(np.array([0.02, -0.01, 0.005]), np.zeros((3, 3)), 0.0)
    rich = LinearRate(rate.drift_per_m_body, 0.02 * rng.normal(size=(3, 3)), 0.0)
    c = rng.normal(size=n_points)

    def time_of(obj) -> float:
        obj.reset(v[0], euler_matrix(e[0]))
        t0 = time.perf_counter()
        for k in range(1, steps):
            obj.update(v[k], euler_matrix(e[k]), 0.02)
        return 1e6 * (time.perf_counter() - t0) / (steps - 1)

    def time_rotation_only() -> float:
        t0 = time.perf_counter()
        for k in range(1, steps):
            euler_matrix(e[k])
        return 1e6 * (time.perf_counter() - t0) / (steps - 1)

    live, live_rich = IncrementalCorrection(rate), IncrementalCorrection(rich)
    naive = NaiveSphericalCorrection(c, 0.05, n_points)
    rows = {}
    for _ in range(3):  # interleaved repeats; medians below
        for name, obj in (("spherical", live), ("rich", live_rich), ("naive_N", naive)):
            rows.setdefault(name, []).append(time_of(obj))
        rows.setdefault("rotation_only", []).append(time_rotation_only())
    us = {k: float(np.median(v)) for k, v in rows.items()}
    state = lambda o: o.error_m.nbytes + o.rate_m_s.nbytes + o.w.nbytes + o.G.nbytes + 8  # noqa: E731
    return {
        "us_per_step": us,
        "steps": steps,
        "N": n_points,
        "flops_per_step": {
            k: flops_per_step(k, n_points) for k in ("spherical", "rich", "naive_N")
        },
        "state_bytes": {
            "spherical": live.error_m.nbytes + live.rate_m_s.nbytes + live.w.nbytes + 8,
            "rich": state(live_rich),
            "naive_N": naive.state_bytes,
        },
        "note": "time measured in Python/numpy on this machine (shared CPU); operations "
        "counted from the update's formulas",
    }
