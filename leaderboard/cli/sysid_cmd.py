"""crazyland sysid: fit the declared model to flight logs, trace the residual to the effect
the model lacks, add it to a new parameter set, report the held-out error before and after.
"""

from __future__ import annotations

NAME = "sysid"
HELP = (
    "identify the model from flight logs: fit, rank candidate effects on held-out "
    "flights, add the best to a new parameter set, report the error before and after"
)


#: The longest --window and --horizon, s: an hour, longer than any flight log a window or a
#: rollout could span (a finite bound keeps their sample counts whole numbers).
MAX_SECONDS = 3600.0


def _positive_float(text: str, hi: float = MAX_SECONDS, why: str = "") -> float:
    """An argparse value: a finite number in (0, ``hi``]."""
    import argparse
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {v}")
    if v > hi:
        raise argparse.ArgumentTypeError(f"must be at most {hi:g}{why}, got {text}")
    return v


def _seconds(text: str) -> float:
    return _positive_float(text, why=" s (an hour, longer than any flight log)")


def add_arguments(p) -> None:
    from leaderboard.cli.common import int_at_least, nonneg_int

    p.add_argument(
        "logs",
        nargs="+",
        metavar="LOGS",
        help="flight logs (.parquet/.csv, canonical or NanoBench) or folders of them",
    )
    p.add_argument(
        "--params",
        default="cf2x_pybullet",
        help="parameter set under test: name or .toml path (default cf2x_pybullet)",
    )
    p.add_argument(
        "--report", metavar="DIR", default=None, help="write report.md, sysid.json and plots here"
    )
    p.add_argument("--json", metavar="OUT", default=None, help="write the result JSON here")
    p.add_argument(
        "--params-out",
        metavar="PATH",
        default=None,
        help="where to write the new parameter set (.toml named after it; default "
        "DIR/<params>-fitted.toml with --report, else none)",
    )
    p.add_argument(
        "--name",
        default=None,
        help="with --params-out or --report: name of the new parameter set (default: the "
        "file name of --params-out)",
    )
    p.add_argument(
        "--thrust-stand",
        metavar="DIR",
        default=None,
        help="Bitcraze thrust-stand CSVs: the declared motor map and kf for PWM logs",
    )
    p.add_argument("--folds", type=int_at_least(2), default=5, help="flight-wise folds (default 5)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="folds and bootstrap (default 0)")
    p.add_argument(
        "--horizon",
        type=_seconds,
        default=0.2,
        help=f"open-loop rollout horizon of the held-out error, s (default 0.2, at most "
        f"{MAX_SECONDS:g})",
    )
    p.add_argument(
        "--window",
        type=_seconds,
        default=0.05,
        help=f"residual window, s (default 0.05, at most {MAX_SECONDS:g})",
    )
    p.add_argument(
        "--max-effects", type=nonneg_int, default=3, help="most effects to add (default 3)"
    )
    p.add_argument(
        "--bootstrap",
        type=int_at_least(10),
        default=200,
        help="bootstrap draws for the intervals (default 200)",
    )
    p.add_argument(
        "--validate",
        action="store_true",
        help="hold out flights (by flight), identify on the rest and replay the held-out ones "
        "through the MuJoCo simulator with the given and the identified set",
    )
    p.add_argument(
        "--holdout",
        type=_fraction,
        default=None,
        help=f"with --validate: fraction of the flights held out (default {HOLDOUT})",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")


#: the default --holdout
HOLDOUT = 0.2


def _fraction(text: str) -> float:
    import argparse

    v = _positive_float(text, hi=1.0)
    if not v < 1:
        raise argparse.ArgumentTypeError(f"must be below 1, got {v}")
    return v


def _check_options(args, out_params, logs: list) -> None:
    """The checks of the options against each other, before any output or log is touched:
    options the run would ignore, an output that is one of the files it reads (``logs``).
    """
    from pathlib import Path

    from leaderboard.cli.common import CLIError, check_outputs_apart, params_file

    if args.holdout is not None and not args.validate:
        raise CLIError("--holdout: only with --validate (the fraction of flights it holds out)")
    if args.name is not None and out_params is None:
        raise CLIError(
            "--name: only with --params-out or --report (it names the parameter set written)"
        )
    stand = sorted(Path(args.thrust_stand).glob("*.csv")) if args.thrust_stand else []
    check_outputs_apart(
        [
            ("--params", params_file(args.params)),
            *(("LOGS", f) for f in logs),
            *(("--thrust-stand", f) for f in stand),
        ],
        [("--json", args.json), ("--report", args.report), ("--params-out", out_params)],
    )


def _check_count(args, log_files: list) -> None:
    """Refuses fewer flights than the run splits by flight, naming LOGS and the files."""
    from leaderboard.cli.common import CLIError
    from suite.sysid import trace, validate

    need = validate.MIN_FLIGHTS if args.validate else trace.MIN_FLIGHTS
    if len(log_files) < need:
        why = (
            "--validate: 2 to identify on, 1 held out"
            if args.validate
            else "a flight-wise held-out split"
        )
        raise CLIError(
            f"LOGS: need at least {need} flights ({why}), got {len(log_files)}: "
            + ", ".join(map(str, log_files))
        )


def run(args) -> int:
    import sys
    import time
    from pathlib import Path

    from leaderboard.cli.common import CLIError, table, writable_file, writable_folder
    from suite import flightlog
    from suite import params as params_lib
    from suite.flightlog import thrust_stand
    from suite.io import write_json
    from suite.sysid import SysidConfig, SysidError, identify, paramset, report

    t0 = time.perf_counter()
    params_lib.load(args.params)  # fail early, naming the file and field
    out_params = args.params_out
    if out_params is None and args.report:
        stem = Path(args.params).stem
        out_params = str(Path(args.report) / f"{args.name or stem + '-fitted'}.toml")
    try:
        log_files, log_error = flightlog.find_logs(args.logs), None
    except flightlog.FlightLogError as e:  # reported after the outputs are checked
        log_files, log_error = [Path(p) for p in args.logs], e
    _check_options(args, out_params, log_files)
    if args.json:
        writable_file(args.json, "--json")
    if args.report:
        writable_folder(args.report, "--report")
    if args.params_out:
        writable_file(args.params_out, "--params-out")
    if log_error is not None:
        raise CLIError(f"LOGS: {log_error}") from None
    _check_count(args, log_files)
    try:
        logs = flightlog.load_many(log_files)
        stand = thrust_stand.read_folder(args.thrust_stand) if args.thrust_stand else None
    except flightlog.FlightLogError as e:
        raise CLIError(str(e)) from None
    if out_params is not None:
        out_params = Path(out_params)
        if out_params.suffix != ".toml":
            raise CLIError(f"--params-out {out_params}: must be a .toml file")
        if args.name and out_params.stem != args.name:
            raise CLIError(
                f"--params-out {out_params}: a parameter set's file must be named "
                f"after it ({args.name}.toml)"
            )
    cfg = SysidConfig(
        window_s=args.window,
        horizon_s=args.horizon,
        folds=args.folds,
        seed=args.seed,
        max_effects=args.max_effects,
        bootstrap=args.bootstrap,
    )

    def say(msg):
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    validation = None
    try:
        if args.validate:
            from suite.sysid import validate

            validation = validate.validate(
                logs,
                args.params,
                cfg,
                stand,
                HOLDOUT if args.holdout is None else args.holdout,
                args.name,
                progress=say,
            )
            result = validation.result
        else:
            result = identify(logs, args.params, cfg, thrust_stand=stand, progress=say)
    except SysidError as e:
        raise CLIError(str(e)) from None
    command = (
        "crazyland sysid " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "crazyland sysid"
    )
    doc = result.report
    doc["params_out"] = None
    if out_params is not None and (doc["effects_added"] or doc["declared_moved"]):
        doc["params_out"] = paramset.write(result, out_params, args.name, command=command)
    doc["run_time_s"] = time.perf_counter() - t0
    doc["command"] = command

    rows = [
        [r["name"], f"{r['explained_fraction_heldout']:.4f}", "yes" if r["expressible"] else "no"]
        for r in doc["rounds"][0]["ranking"]
    ]
    print(table(rows, ["candidate (round 1)", "explained (held-out)", "expressible"]))
    for eff in doc["effects_added"]:
        print(
            f"added {eff['name']}: "
            + ", ".join(
                f"{k} = {v:.5g} [{eff['params_ci'][k][0]:.5g}, {eff['params_ci'][k][1]:.5g}]"
                for k, v in eff["params"].items()
            )
        )
    if not doc["effects_added"]:
        print("added no undeclared effect")
    for m in doc["declared_moved"]:
        print(
            f"declared parameter moved: {m['finding']} ({m['term']}.{m['param']} "
            f"{m['declared']:.5g} -> {m['fitted']:.5g} [{m['ci95'][0]:.5g}, "
            f"{m['ci95'][1]:.5g}] by flight)"
        )
    for m in doc.get("declared_moved_unconfirmed", []):
        print(
            f"declared parameter moved on too few flights, not a finding: {m['finding']} "
            f"({m['term']}.{m['param']})"
        )
    if doc["too_few_flights"]:
        print(f"too few flights: {doc['rounds'][-1].get('stop', '')}")
    ratio = doc["regression_heldout_error_ratio"]
    print(
        f"regression {doc['heldout_metric']['name']} (held-out folds): declared model "
        f"refitted {1000 * doc['regression_heldout_error_declared_refit']:.2f} mm, "
        f"identified model {1000 * doc['regression_heldout_error_identified']:.2f} mm"
        + (f" (ratio {ratio:.3f})" if ratio is not None else "")
    )
    if validation is None:
        print(
            f"simulator replay, the set as given ({doc['params_in']['name']}), every flight: "
            f"{1000 * doc['heldout_error_before']:.2f} mm (--validate: the identified set "
            "on held-out flights)"
        )
    else:
        v = doc["validation"]
        print(
            f"simulator replay of {len(v['heldout_flights'])} held-out flights "
            f"({v['metric']['name']}): given set {v['given_set']} "
            f"{1000 * v['simulator_given']:.2f} mm, identified set "
            f"{1000 * v['simulator_identified']:.2f} mm (ratio {v['simulator_ratio']:.3f}); "
            f"the regression on the same flights: declared refit "
            f"{1000 * v['regression_declared_refit']:.2f} mm, identified "
            f"{1000 * v['regression_identified']:.2f} mm"
        )
    print(report.exclusion_line(doc["excluded_samples"]))
    if doc["params_out"]:
        print(f"wrote parameter set {doc['params_out']}")
    if args.report:
        files = report.write_report(result, args.report, validation)
        print(f"wrote {files['markdown']}")
    if args.json:
        write_json(args.json, report.public(doc))
        print(f"wrote {args.json}")
    print(f"run time {doc['run_time_s']:.1f} s ({len(doc['flights'])} flights)")
    return 0
