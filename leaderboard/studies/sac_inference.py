"""Inference cost of a SAC policy per control step (the paper's onboard-resources question).

    python -m leaderboard.studies.sac_inference [--checkpoint DIR] [--batch 1] [--json OUT]

Times, at the given batch size, one control step's policy computation (features, network,
action map) on three paths: the numpy path that ``crazyland eval`` uses; the torch policy as
torchrl runs it (a ``TensorDictSequential`` on a TensorDict); and the bare torch MLP on a
tensor (the network alone, no TensorDict). Medians over interleaved rounds in one process, torch
on one thread; also the multiply-accumulate count of the network (all members of an ensemble).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

#: the largest --batch: the study's memory grows linearly with the batch, and this bound keeps
#: the process within a few GB
MAX_BATCH = 65_536


def measure(checkpoint=None, batch: int = 1, rounds: int = 15, calls: int = 400) -> dict:
    import numpy as np
    import torch
    from tensordict import TensorDict

    from baselines.features import DISTURBANCE_KEY, OBSERVATION_SHAPES, STEP_KEY, features
    from baselines.sac.policy import NumpyPolicy
    from baselines.torchrl_policies import sac_policy

    torch.set_num_threads(1)
    from baselines.sac import PRETRAINED

    path = checkpoint or PRETRAINED
    npol = NumpyPolicy.load(path)
    tpol = sac_policy(path)
    rng = np.random.default_rng(0)
    shape = (batch,) if batch > 1 else ()
    obs = {k: rng.normal(size=(*shape, *s)) for k, s in OBSERVATION_SHAPES.items()}
    obs["rotor_speeds"] = 1500 + 50 * obs["rotor_speeds"]
    obs["target"] = np.zeros_like(obs["target"])
    tobs = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in obs.items()}
    tobs[STEP_KEY] = torch.full((*shape, 1), 10)
    dist = None  # the disturbance estimate's state, for a policy that reads it
    if npol.norm.disturbance is not None:
        dist = np.zeros((*shape, 6), dtype=np.float32)
        tobs[DISTURBANCE_KEY] = torch.zeros((*shape, 2))
    td = TensorDict(tobs, batch_size=list(shape))
    # the actor's nn.Sequential (MLP + NormalParamExtractor); an ensemble's MeanU: every
    # member's MLP, tanh and the mean
    mlp = tpol[0].module if npol.members > 1 else tpol[0].module[0].module
    x = features(tobs, npol.norm, xp=torch)

    def f_numpy():
        npol.act(obs, 10, dist)

    def f_torchrl():
        t = td.clone(False)
        t["observation"] = features(tobs, npol.norm, xp=torch)
        tpol(t)

    def f_mlp():
        mlp(x)

    paths = {"numpy_us": f_numpy, "torchrl_policy_us": f_torchrl, "torch_mlp_us": f_mlp}
    samples = {k: [] for k in paths}
    with torch.no_grad():
        for f in paths.values():
            for _ in range(50):
                f()
        for _ in range(rounds):
            for k, f in paths.items():
                t0 = time.perf_counter()
                for _ in range(calls):
                    f()
                samples[k].append((time.perf_counter() - t0) / calls * 1e6)
    sizes = npol.layer_sizes
    macs = npol.members * sum(a * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))
    return {
        "batch": batch,
        "threads": 1,
        "rounds": rounds,
        "calls_per_round": calls,
        **{k: round(statistics.median(v), 2) for k, v in samples.items()},
        "network_layers": sizes,
        "multiply_accumulates": macs,
        "members": npol.members,
        "parameters": sum(w.size + b.size for w, b in zip(npol.weights, npol.biases, strict=True)),
        "checkpoint": str(path),
    }


def parse_args(argv=None) -> argparse.Namespace:
    """The study's command line, checked before any measuring: --checkpoint loads as a policy,
    --json can be written, --batch is in 1 .. :data:`MAX_BATCH`.
    """
    from suite.io import OutputPathError, check_writable

    def batch_size(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not 1 <= v <= MAX_BATCH:
            raise argparse.ArgumentTypeError(f"must be in 1 .. {MAX_BATCH}, got {v}")
        return v

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--checkpoint", default=None, help="a SAC checkpoint or run folder (default: shipped)"
    )
    p.add_argument(
        "--batch",
        type=batch_size,
        default=1,
        help=f"observations per call, 1 to {MAX_BATCH:,} (memory grows with it; default 1)",
    )
    p.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = p.parse_args(argv)
    if args.checkpoint is not None:
        from baselines.sac.checkpoint import CheckpointError
        from baselines.sac.policy import NumpyPolicy

        try:
            NumpyPolicy.load(args.checkpoint)
        except CheckpointError as e:
            p.error(f"--checkpoint: {e}")
    if args.json is not None:
        try:
            check_writable(args.json)
        except OutputPathError as e:
            p.error(f"--json {args.json}: cannot write the output: {e}")
    return args


def main(argv=None) -> int:
    """``python -m leaderboard.studies.sac_inference``: measures and prints the figures."""
    args = parse_args(argv)
    r = measure(args.checkpoint, args.batch)
    print(json.dumps(r, indent=2))
    if args.json:
        from suite.io import write_json

        write_json(args.json, r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
