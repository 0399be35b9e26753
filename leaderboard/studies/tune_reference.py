"""Tunes the gains of the classical reference ``pd`` and of the ``oracle`` on training seeds.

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
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import numpy as np

from baselines.oracle import Oracle
from baselines.pd import LinearLanding
from suite.batched.vector import VectorLanding

TASKS = ("land_calm", "land_light", "land_moderate", "land_strong", "land_extreme")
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

    def __init__(self, seeds: int, worlds: int, privileged: bool):
        kw = {"privileged": True} if privileged else {}
        self.vecs = {t: VectorLanding(t, nworlds=worlds, task_kwargs=kw) for t in TASKS}
        self.seeds = list(range(seeds))

    def evaluate(self, agent) -> dict:
        per_task, allrecs = {}, []
        for t, vec in self.vecs.items():
            recs = vec.run(agent, self.seeds)
            per_task[t] = _score(recs)[0]
            allrecs += recs
        mean, landed = _score(allrecs)
        return {"mean_m": mean, "landed": landed, "per_task_m": per_task}


def _table(rows, keys) -> str:
    head = [*keys, "mean (mm)", "landed", *(t.removeprefix("land_") for t in TASKS)]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, r in rows:
        out.append(
            "| "
            + " | ".join(
                [f"{g[k]:g}" for k in keys]
                + [f"{1000 * r['mean_m']:.1f}", f"{100 * r['landed']:.0f} %"]
                + [f"{1000 * r['per_task_m'][t]:.1f}" for t in TASKS]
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
    print(_table(rows, keys), flush=True)
    print(
        f"\nbest: {', '.join(f'{k} {v:g}' for k, v in best[0].items())}: "
        f"{1000 * best[1]['mean_m']:.1f} mm",
        flush=True,
    )
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50, help="training seeds 0..N-1 per task")
    ap.add_argument("--worlds", type=int, default=50)
    args = ap.parse_args(argv)
    if not 1 <= args.seeds <= 100000:
        raise SystemExit("tune_reference: error: --seeds must be in 1..100000 (training seeds)")
    t0 = time.perf_counter()
    print(f"training seeds 0..{args.seeds - 1} on {', '.join(TASKS)}")
    ref = Tuner(args.seeds, args.worlds, privileged=False)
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
    orc = Tuner(args.seeds, args.worlds, privileged=True)
    om = lambda h: Oracle(h["kp"], h["kv"], h["kz"], h["kvz"], h["kw"])  # noqa: E731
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
