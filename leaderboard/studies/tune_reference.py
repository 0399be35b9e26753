"""Tunes the gains of the classical reference ``pd`` and of the ``oracle`` on training seeds.

The oracle's stages fly it without the descent gate (it takes ``pd_dob``'s gate afterwards).

    .venv/bin/python -m leaderboard.studies.tune_reference [--seeds 50] [--worlds 50]

Training seeds only: task seeds 0..N-1 of the five drift-free wind tasks (land_calm ..
land_extreme), never the protocol's evaluation seeds (100000..100099) nor the calibration
seeds (10^9..). Every gain set flies the same N x 5 episodes on
:class:`suite.batched.vector.VectorLanding`; its score is the protocol's (the mean radial
error, an episode without a finite error scoring 4 m). A coordinate search: first (kp, kv) at
kz = 1, kvz = 0, then a finer (kp, kv) grid around the best, then (kz, kvz) at the best
(kp, kv). The oracle starts from the reference's gains on the true state (privileged
observations), adds the wind feed-forward kw, then re-tunes (kp, kv) with it. Prints each
stage's table (Markdown) and the chosen gains; the figures are in docs/benchmark.md, the gains
are the constants of baselines/pd.py and baselines/oracle.py.

    .venv/bin/python -m leaderboard.studies.tune_reference --dob [--first-seed 1000] [--seeds 100]

``--dob`` tunes only the disturbance-observer gain kd of ``pd_dob`` (:mod:`baselines.pd_dob`,
``pd``'s gains fixed) over a small grid, on task seeds first-seed..first-seed+N-1 (default
1000..1099: clear of seeds 0..99, which ``crazyland eval --seed 0`` flies, and of the
protocol's); the same score on the same five tasks.

    .venv/bin/python -m leaderboard.studies.tune_reference --gate [--first-seed 1000] [--seeds 100]

``--gate`` tunes ``pd_dob``'s descent gate (:func:`baselines.features.descent_gate_m`; its
other gains fixed) over a small grid. The gate matters where the belief moves during the
approach, so the score adds to the five drift-free tasks' episodes (the seeds above) the
``pd_dob+corr`` landings of land_calm_drift and land_extreme_drift on the training airframes
10..29 (10 episodes each, seeds 10 af .. 10 af + 9; the protocol flies airframes 100..109 on
seeds 100000..; the error model of each airframe is calibrated as ``+corr`` does): the mean
radial error over all of those episodes.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import math
import time

import numpy as np

from baselines import AgentContext
from baselines.correction import CorrectedAgent, model_for
from baselines.oracle import Oracle
from baselines.pd import KP_PER_S, KV_S, KVZ_S, KZ, LinearLanding
from baselines.pd_dob import (
    GATE_ERROR_M,
    GATE_HEIGHT_M,
    GATE_WIDTH_M,
    DisturbanceObserverLanding,
    onboard_disturbance,
)
from leaderboard.studies import drift_decomposition
from suite.batched.vector import VectorLanding

TASKS = ("land_calm", "land_light", "land_moderate", "land_strong", "land_extreme")
#: the drift tasks and training airframes of ``--gate`` (never the protocol's 100..109)
GATE_DRIFT_TASKS = ("land_calm_drift", "land_extreme_drift")
GATE_AIRFRAMES = range(10, 30)
MISSING_M = 4.0  # the protocol's score of an episode without a finite radial error


def _score(recs) -> tuple[float, float]:
    errs = [
        r["radial_error_m"]
        if r["radial_error_m"] is not None and math.isfinite(r["radial_error_m"])
        else MISSING_M
        for r in recs
    ]
    landed = sum(r["outcome"] == "landed" for r in recs) / len(recs)
    return float(np.mean(errs)), landed


class Tuner:
    """Flies agents on the training seeds of every task, one VectorLanding per task."""

    def __init__(self, seeds: int, worlds: int, privileged: bool, first_seed: int = 0):
        kw = {"privileged": True} if privileged else {}
        self.vecs = {t: VectorLanding(t, nworlds=worlds, task_kwargs=kw) for t in TASKS}
        self.seeds = list(range(first_seed, first_seed + seeds))

    tasks = TASKS

    def records(self, agent) -> dict[str, list[dict]]:
        """The agent's episode records per task."""
        return {t: vec.run(agent, self.seeds) for t, vec in self.vecs.items()}

    def evaluate(self, agent) -> dict:
        by_task = self.records(agent)
        per_task = {t: _score(recs)[0] for t, recs in by_task.items()}
        mean, landed = _score([r for recs in by_task.values() for r in recs])
        return {"mean_m": mean, "landed": landed, "per_task_m": per_task}


class DriftTuner(Tuner):
    """A :class:`Tuner` whose score also holds the ``+corr`` landings of the drift tasks on
    the training airframes (``--gate``).
    """

    def __init__(self, seeds: int, worlds: int, first_seed: int):
        super().__init__(seeds, worlds, privileged=False, first_seed=first_seed)
        n = drift_decomposition.EPISODES_PER_AIRFRAME
        self.drift = {
            (t, af): (
                VectorLanding(t, nworlds=n, task_kwargs={"airframe": af}),
                model_for(AgentContext(task=t, airframe=af)),
            )
            for t in GATE_DRIFT_TASKS
            for af in GATE_AIRFRAMES
        }
        self.tasks = (*TASKS, *GATE_DRIFT_TASKS)

    def records(self, agent) -> dict[str, list[dict]]:
        out = super().records(agent)
        for t in GATE_DRIFT_TASKS:
            out[t] = []
            for af in GATE_AIRFRAMES:
                vec, model = self.drift[(t, af)]
                seeds = drift_decomposition.airframe_seeds(af)
                out[t] += vec.run(CorrectedAgent(copy.deepcopy(agent), model), seeds)
        return out


def _table(rows, keys, tasks=TASKS) -> str:
    head = [*keys, "mean (mm)", "landed", *(t.removeprefix("land_") for t in tasks)]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, r in rows:
        out.append(
            "| "
            + " | ".join(
                [f"{g[k]:g}" for k in keys]
                + [f"{1000 * r['mean_m']:.1f}", f"{100 * r['landed']:.0f} %"]
                + [f"{1000 * r['per_task_m'][t]:.1f}" for t in tasks]
            )
            + " |"
        )
    return "\n".join(out)


def _stage(tuner, make, base: dict, grid: dict, title: str):
    keys = list(grid)
    rows = []
    for values in itertools.product(*grid.values()):
        g = {**base, **dict(zip(keys, values, strict=True))}
        rows.append((g, tuner.evaluate(make(g))))
    best = min(rows, key=lambda gr: gr[1]["mean_m"])
    print(
        f"\n### {title}\n\nfixed: {', '.join(f'{k} {base[k]:g}' for k in base if k not in grid)}\n"
    )
    print(_table(rows, keys, tuner.tasks), flush=True)
    print(
        f"\nbest: {', '.join(f'{k} {v:g}' for k, v in best[0].items())}: "
        f"{1000 * best[1]['mean_m']:.1f} mm",
        flush=True,
    )
    return best


#: the kd grid of ``--dob`` (set-point m per m/s^2 of the disturbance estimate)
KD_GRID = (0.0, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.1)


def tune_dob(seeds: int, worlds: int, first_seed: int) -> dict:
    """The kd stage of ``pd_dob`` (``pd``'s gains fixed, no descent gate); prints its table,
    returns the best.
    """
    print(f"training seeds {first_seed}..{first_seed + seeds - 1} on {', '.join(TASKS)}")
    tuner = Tuner(seeds, worlds, privileged=False, first_seed=first_seed)
    dist = onboard_disturbance()
    dob = lambda g: DisturbanceObserverLanding(  # noqa: E731
        dist, g["kp"], g["kv"], g["kz"], g["kvz"], g["kd"], gate_height_m=0.0
    )
    base = {"kp": KP_PER_S, "kv": KV_S, "kz": KZ, "kvz": KVZ_S, "kd": 0.0}
    g, r = _stage(tuner, dob, base, {"kd": list(KD_GRID)}, "pd_dob: kd (pd's gains)")
    print(f"\nchosen pd_dob kd: {g['kd']:g} -> {1000 * r['mean_m']:.1f} mm on the training seeds")
    return g


#: the descent-gate grid of ``--gate`` (m): height, open error, width
GATE_GRID = {
    "gate_height_m": (0.03, 0.05, 0.07),
    "gate_error_m": (0.01, 0.02, 0.03),
    "gate_width_m": (0.02, 0.04),
}


def tune_gate(seeds: int, worlds: int, first_seed: int) -> dict:
    """The descent-gate stage of ``pd_dob`` (its gains fixed); prints its table, returns the
    best (no gate when none scores lower).
    """
    print(
        f"training seeds {first_seed}..{first_seed + seeds - 1} on {', '.join(TASKS)}; "
        f"pd_dob+corr on {', '.join(GATE_DRIFT_TASKS)}, airframes {GATE_AIRFRAMES.start}.."
        f"{GATE_AIRFRAMES.stop - 1}"
    )
    tuner = DriftTuner(seeds, worlds, first_seed)
    dist = onboard_disturbance()

    def dob(g):
        return DisturbanceObserverLanding(
            dist,
            gate_height_m=g["gate_height_m"],
            gate_error_m=g["gate_error_m"],
            gate_width_m=g["gate_width_m"],
        )

    base = {"gate_height_m": 0.0, "gate_error_m": GATE_ERROR_M, "gate_width_m": GATE_WIDTH_M}
    off = tuner.evaluate(dob(base))
    print(f"\nno gate: {1000 * off['mean_m']:.1f} mm, {100 * off['landed']:.0f} % landed")
    print(", ".join(f"{t}: {1000 * v:.1f}" for t, v in off["per_task_m"].items()))
    g, r = _stage(tuner, dob, base, GATE_GRID, "pd_dob: the descent gate (its gains fixed)")
    if r["mean_m"] >= off["mean_m"]:
        g, r = base, off
    print(
        f"\nchosen pd_dob gate: {', '.join(f'{k} {v:g}' for k, v in g.items())} -> "
        f"{1000 * r['mean_m']:.1f} mm (the shipped: {GATE_HEIGHT_M:g}, {GATE_ERROR_M:g}, "
        f"{GATE_WIDTH_M:g})"
    )
    return g


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="training seeds per drift-free task (50; --dob and --gate 100); --gate's drift "
        "tasks always fly airframes 10-29, 10 seeds each",
    )
    ap.add_argument(
        "--first-seed", type=int, default=None, help="the first (0; --dob and --gate 1000)"
    )
    ap.add_argument("--worlds", type=int, default=50, help="worlds per drift-free task")
    ap.add_argument("--dob", action="store_true", help="tune only pd_dob's kd")
    ap.add_argument("--gate", action="store_true", help="tune only pd_dob's descent gate")
    args = ap.parse_args(argv)
    if args.dob and args.gate:
        ap.error("--dob and --gate: choose one")
    one = args.dob or args.gate
    seeds = args.seeds if args.seeds is not None else (100 if one else 50)
    first = args.first_seed if args.first_seed is not None else (1000 if one else 0)
    if not (seeds >= 1 and first >= 0 and first + seeds <= 100000):
        ap.error("--first-seed and --seeds must keep the seeds in 0..99999 (training seeds)")
    if args.worlds < 1:
        ap.error(f"--worlds {args.worlds}: must be at least 1")
    if one:
        t0 = time.perf_counter()
        (tune_dob if args.dob else tune_gate)(seeds, args.worlds, first)
        print(f"\n{time.perf_counter() - t0:.0f} s")
        return 0
    t0 = time.perf_counter()
    print(f"training seeds {first}..{first + seeds - 1} on {', '.join(TASKS)}")
    ref = Tuner(seeds, args.worlds, privileged=False, first_seed=first)
    pd = lambda g: LinearLanding(g["kp"], g["kv"], g["kz"], g["kvz"])  # noqa: E731
    dslpid = ref.evaluate(LinearLanding(0.5, 0.0, 0.5, 0.0))
    print(f"\ndslpid (kp 0.5, kv 0, kz 0.5, kvz 0): {1000 * dslpid['mean_m']:.1f} mm")
    g = {"kp": 2.0, "kv": 0.4, "kz": 1.0, "kvz": 0.0}
    g, _ = _stage(
        ref,
        pd,
        g,
        {"kp": [1.0, 1.5, 2.0, 3.0, 4.0], "kv": [0.0, 0.2, 0.4, 0.6, 0.8]},
        "pd, stage 1: (kp, kv)",
    )
    kp, kv = g["kp"], g["kv"]
    g, _ = _stage(
        ref,
        pd,
        g,
        {
            "kp": [kp - 0.5, kp, kp + 0.5],
            "kv": [round(kv + d, 3) for d in (-0.15, -0.1, -0.05, 0.0, 0.05, 0.1)],
        },
        "pd, stage 2: (kp, kv), finer",
    )
    g, r = _stage(
        ref, pd, g, {"kz": [0.5, 1.0, 1.5, 2.0], "kvz": [0.0, 0.2, 0.4]}, "pd, stage 3: (kz, kvz)"
    )
    print(f"\nchosen pd gains: {g} -> {1000 * r['mean_m']:.1f} mm on the training seeds")
    orc = Tuner(seeds, args.worlds, privileged=True, first_seed=first)
    om = lambda h: Oracle(  # noqa: E731
        h["kp"], h["kv"], h["kz"], h["kvz"], h["kw"], gate_height_m=0.0
    )
    h = {**g, "kw": 0.0}
    h, _ = _stage(
        orc,
        om,
        h,
        {"kw": [-0.1, -0.04, -0.02, -0.01, 0.0, 0.01, 0.02, 0.04, 0.1]},
        "oracle, stage 1: kw",
    )
    h, r = _stage(
        orc,
        om,
        h,
        {"kp": [g["kp"] - 0.5, g["kp"]], "kv": [round(g["kv"] + d, 3) for d in (-0.05, 0, 0.05)]},
        "oracle, stage 2: (kp, kv) with kw",
    )
    print(f"\nchosen oracle gains: {h} -> {1000 * r['mean_m']:.1f} mm on the training seeds")
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
