"""crazyland calibrate: fly the calibration protocol for one airframe and save its error model.

    crazyland calibrate --airframe 3 --flights 30 --basis 500 [--alpha 0.05] -o MODEL.json

Flies ``--flights`` calibration flights (random paths ending in a landing, calm air, seeds far
from the evaluation seeds; :mod:`baselines.error_model.protocol`), measures each true landing
point, fits the error model by pseudoinverse (Eq. 3-4) and writes the error-model JSON
atomically. ``--model`` picks the basis: ``spherical`` (the paper's Eq. 2 on an N-point
Fibonacci lattice), ``body3`` (the equivalent 3-parameter fit) or ``rich`` (Eq. 2 plus the
body-frame velocity gain and yaw drift found in part 4). Prints the design matrix's leading
singular values (the rank note) and the fit residual.
"""

from __future__ import annotations

from baselines.error_model import Basis, protocol, required_flights, save
from leaderboard.cli.common import CLIError, int_in, seed_int, writable_file
from suite.progress import Progress

NAME = "calibrate"
HELP = "fly M calibration flights of an airframe and fit its error model (writes MODEL.json)"

#: upper limits of --flights and --basis: the design matrix (3 M x N doubles) stays under 1 GB
MAX_FLIGHTS = 10_000
MAX_BASIS = 4_000


def _positive_float(text: str) -> float:
    import argparse
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def add_arguments(p) -> None:

    p.add_argument("--airframe", type=seed_int, required=True, help="airframe id (seed)")
    p.add_argument(
        "--flights",
        type=int_in(1, MAX_FLIGHTS, "the design matrix has 3 rows a flight"),
        default=protocol.DEFAULT_FLIGHTS,
        help=f"calibration flights M (default {protocol.DEFAULT_FLIGHTS}, at most {MAX_FLIGHTS})",
    )
    p.add_argument(
        "--basis",
        type=int_in(1, MAX_BASIS, "the design matrix has a column a point"),
        default=protocol.DEFAULT_N,
        help=f"Fibonacci lattice points N (default {protocol.DEFAULT_N}, at most {MAX_BASIS})",
    )
    p.add_argument(
        "--alpha",
        type=_positive_float,
        default=protocol.DEFAULT_ALPHA,
        help=f"scale alpha of Eq. 2 (default {protocol.DEFAULT_ALPHA})",
    )
    p.add_argument(
        "--model",
        choices=["spherical", "body3", "rich"],
        default="spherical",
        help="basis: spherical (Eq. 2, default), body3 (3 parameters), rich (Eq. 2 "
        "plus the body-frame velocity gain and yaw drift of part 4)",
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="MODEL.json", help="where to write the error model"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import numpy as np

    writable_file(args.output, "-o")

    n = 3 if args.model == "body3" else args.basis
    basis = Basis(args.model, n, args.alpha)
    need = required_flights(basis)
    if args.flights < need:
        raise CLIError(
            f"--flights {args.flights}: the {args.model} basis needs at least {need} "
            f"calibration flights ({basis.rank_bound} unknowns, 3 equations a flight)"
        )
    bar = Progress(args.flights, f"calibrating airframe {args.airframe}", enabled=not args.quiet)

    def progress(rec):
        bar.update(note=f"last landed: seed {rec['seed']}")

    flights, discarded = protocol.calibration_flights(
        args.airframe, args.flights, progress=progress
    )
    bar.close()
    model = protocol.calibrate_airframe(
        args.airframe, args.flights, basis, pool=flights, discarded=discarded
    )
    save(model, args.output)
    s = np.asarray(model.singular_values)
    shown = ", ".join(f"{x:.3g}" for x in s[:6])
    print(
        f"airframe {args.airframe}: {args.flights} flights ({discarded} discarded), basis "
        f"{args.model} N = {n}, alpha = {args.alpha}"
    )
    print(
        f"design matrix {3 * args.flights} x {basis.size}: singular values (largest first) "
        f"{shown}{', ...' if len(s) > 6 else ''}; rank {model.rank}"
    )
    print(
        f"landing error RMS {1000 * model.prefit_residual_m:.1f} mm before, fit residual "
        f"{1000 * model.fit_residual_m:.1f} mm; body drift w = "
        f"{np.round(model.rate.drift_per_m_body, 4).tolist()} m/m"
    )
    print(f"wrote {args.output}")
    return 0
