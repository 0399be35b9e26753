"""crazyland intrinsic: the intrinsic module's numbers (issue 3), as JSON, CSV and plots.

    crazyland intrinsic --json OUT.json [--out DIR] [--real-data DIR] [--quick]

Runs :mod:`leaderboard.studies.intrinsic` (see its docstring for every section): the reduction
of dslpid+corr against dslpid on the five drift tasks over 10 airframes x 20 landings with
bootstrap intervals, the rich basis of part 4, the curves against M (1-60) and N (1-1000), the
rank, the residual analysis, both modules on land_extreme_drift, the onboard cost, and the real
NanoBench flights (``--real-data``: a folder of flights; default the subset shipped in
``assets/data/nanobench``). Writes OUT.json and, into DIR (default: OUT's folder), the data
files ``intrinsic_curve_M.csv``, ``intrinsic_curve_N.csv``, ``intrinsic_main.csv``,
``intrinsic_landings.csv``, ``intrinsic_singular_values.csv``, ``intrinsic_real.csv`` and the
plots ``intrinsic_curve_M.png``, ``intrinsic_curve_N.png``, ``intrinsic_main.png``,
``intrinsic_singular_values.png``.
"""

from __future__ import annotations

from leaderboard.cli.common import (
    CLIError,
    check_outputs_apart,
    int_in,
    positive_int,
    writable_file,
    writable_folder,
)
from leaderboard.studies import intrinsic as study
from suite.io import atomic_write_bytes, atomic_write_text, write_json
from suite.progress import Progress

NAME = "intrinsic"
HELP = (
    "measure the intrinsic module: error-model reduction, curves in M and N, rank, "
    "onboard cost, real data"
)


def add_arguments(p) -> None:

    p.add_argument("--json", required=True, metavar="OUT", help="results JSON")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder for the CSV and PNG files (default: the JSON's folder)",
    )
    p.add_argument(
        "--airframes",
        type=int_in(1, 10_000, "each airframe is calibrated and flown on every drift task"),
        default=None,
        help="evaluation airframes 0..K-1 (default 10; --quick 2)",
    )
    p.add_argument(
        "--landings",
        type=positive_int,
        default=None,
        help="landings per airframe and task (default 20, at most 100; --quick 2)",
    )
    p.add_argument(
        "--real-data",
        default=None,
        metavar="DIR",
        help="NanoBench flights (default: the shipped subset)",
    )
    p.add_argument(
        "--sections",
        default=None,
        help="comma-separated subset of: effects, rank, main, curve_M, curve_N, "
        "residuals, onboard, real",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a smoke-test size (2 airframes x 2 landings); numbers not meaningful",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _csv(path, rows: list[dict]) -> None:
    import csv
    import io

    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def _png(fig, path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())


def _curve_rows(section: dict, key: str) -> list[dict]:
    out = []
    for r in section["rows"]:
        out.append(
            {
                key: r[key],
                "basis": r.get("basis", "spherical"),
                "N": r["N"],
                "M": r["M"],
                "reduction": round(r["reduction"], 6),
                "ci95_low": round(r["ci95"][0], 6),
                "ci95_high": round(r["ci95"][1], 6),
                "radial_mean_m": round(r["radial_mean_m"], 6),
                "belief_error_mean_m": round(r["belief_error_mean_m"], 6),
            }
        )
    return out


def _plot_curve(plt, section: dict, key: str, title: str, logx: bool):
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for basis in sorted({r.get("basis", "spherical") for r in section["rows"]}):
        rows = [r for r in section["rows"] if r.get("basis", "spherical") == basis]
        x = [r[key] for r in rows]
        y = [100 * r["reduction"] for r in rows]
        lo = [100 * r["ci95"][0] for r in rows]
        hi = [100 * r["ci95"][1] for r in rows]
        ax.plot(x, y, marker="o", label=f"{basis} basis")
        ax.fill_between(x, lo, hi, alpha=0.2)
    ax.axhline(29, color="grey", ls="--", lw=1, label="29 % (paper, real flights)")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel("landing-error reduction vs dslpid (%)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def write_outputs(result: dict, landings: list[dict], out_dir) -> list[str]:
    """The CSV and PNG files of a study result; returns the paths written."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    written = []

    def put_csv(name, rows):
        _csv(out / name, rows)
        written.append(str(out / name))

    def put_png(name, fig):
        _png(fig, out / name)
        plt.close(fig)
        written.append(str(out / name))

    if landings:
        put_csv("intrinsic_landings.csv", landings)
    if "curve_M" in result:
        put_csv("intrinsic_curve_M.csv", _curve_rows(result["curve_M"], "M"))
        put_png(
            "intrinsic_curve_M.png",
            _plot_curve(
                plt,
                result["curve_M"],
                "M",
                f"reduction against M (calibration flights), {result['curve_M']['task']}",
                logx=True,
            ),
        )
    if "curve_N" in result:
        put_csv("intrinsic_curve_N.csv", _curve_rows(result["curve_N"], "N"))
        put_png(
            "intrinsic_curve_N.png",
            _plot_curve(
                plt,
                result["curve_N"],
                "N",
                f"reduction against N (lattice points), M = 30, {result['curve_N']['task']}",
                logx=True,
            ),
        )
    if "main" in result:
        rows = []
        for task, agents in result["main"].items():
            if not isinstance(agents, dict):
                continue
            for agent, s in agents.items():
                red = next((v for k, v in s.items() if k.startswith("reduction_vs_")), None)
                rows.append(
                    {
                        "task": task,
                        "agent": agent,
                        "radial_mean_m": round(s["radial"]["mean_m"], 6),
                        "radial_ci95_low_m": round(s["radial"]["ci95_m"][0], 6),
                        "radial_ci95_high_m": round(s["radial"]["ci95_m"][1], 6),
                        "belief_error_mean_m": round(s["belief_error"]["mean_m"], 6),
                        "success_rate": s["success_rate"],
                        "reduction": None if red is None else round(red["reduction"], 6),
                        "reduction_ci95_low": None if red is None else round(red["ci95"][0], 6),
                        "reduction_ci95_high": None if red is None else round(red["ci95"][1], 6),
                    }
                )
        put_csv("intrinsic_main.csv", rows)
        tasks = [t for t, a in result["main"].items() if isinstance(a, dict)]
        agents = list(dict.fromkeys(r["agent"] for r in rows))
        fig, ax = plt.subplots(figsize=(8, 3.8))
        width = 0.8 / max(1, len(agents))
        for i, agent in enumerate(agents):
            vals = [
                next(
                    (
                        1000 * r["radial_mean_m"]
                        for r in rows
                        if r["task"] == t and r["agent"] == agent
                    ),
                    float("nan"),
                )
                for t in tasks
            ]
            err = [
                [
                    next(
                        (
                            1000 * (r["radial_mean_m"] - r["radial_ci95_low_m"])
                            for r in rows
                            if r["task"] == t and r["agent"] == agent
                        ),
                        0,
                    )
                    for t in tasks
                ],
                [
                    next(
                        (
                            1000 * (r["radial_ci95_high_m"] - r["radial_mean_m"])
                            for r in rows
                            if r["task"] == t and r["agent"] == agent
                        ),
                        0,
                    )
                    for t in tasks
                ],
            ]
            ax.bar(
                [k + i * width for k in range(len(tasks))],
                vals,
                width,
                yerr=err,
                label=agent,
                capsize=2,
            )
        ax.set_xticks([k + 0.4 - width / 2 for k in range(len(tasks))])
        ax.set_xticklabels([t.replace("_drift", "") for t in tasks], fontsize=8)
        ax.set_ylabel("mean radial landing error (mm)")
        ax.set_title(
            "drift tasks: mean radial landing error, 95 % bootstrap intervals", fontsize=10
        )
        ax.legend(fontsize=7)
        ax.grid(axis="y", alpha=0.3)
        put_png("intrinsic_main.png", fig)
    if "rank" in result:
        s = result["rank"]["singular_values"]
        put_csv(
            "intrinsic_singular_values.csv",
            [{"index": i + 1, "singular_value": v} for i, v in enumerate(s)],
        )
        fig, ax = plt.subplots(figsize=(6, 3.4))
        ax.semilogy(range(1, len(s) + 1), [max(v, 1e-18) for v in s], marker=".")
        ax.set_xlabel("index")
        ax.set_ylabel("singular value")
        ax.set_title(
            f"design matrix {result['rank']['design_shape'][0]} x "
            f"{result['rank']['design_shape'][1]} (M = {result['rank']['M']}, "
            f"N = {result['rank']['N']}): rank {result['rank']['rank']}",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
        put_png("intrinsic_singular_values.png", fig)
    if result.get("real"):
        rows = []
        for r in result["real"]["records"]:
            row = {"flight": r["flight"], "landed": r["landed"], "fold": r["fold"]}
            for k, v in r["path_rms_xy_m"].items():
                row[f"path_rms_xy_m_{k}"] = round(v, 6)
            for k, v in (r["end_xy_m"] or {}).items():
                row[f"end_xy_m_{k}"] = round(v, 6)
            rows.append(row)
        keys = list(dict.fromkeys(k for row in rows for k in row))
        put_csv("intrinsic_real.csv", [{k: row.get(k) for k in keys} for row in rows])
    return written


def _check_real_data(path: str) -> None:
    """Reads the flights of ``path`` as the study's real section does
    (:func:`baselines.error_model.realdata.load_flights`), before any flight is flown, and
    needs the 2 landed flights its flight-wise split calibrates and evaluates on.
    """
    from baselines.error_model import ErrorModelError, realdata
    from suite.flightlog import FlightLogError

    try:
        flights = realdata.load_flights([path])
    except (FlightLogError, ErrorModelError) as e:
        raise CLIError(f"--real-data: {e}") from None
    landed = sum(f.landed for f in flights)
    if landed < realdata.MIN_LANDED_FLIGHTS:
        raise CLIError(
            f"--real-data {path}: {landed} of its {len(flights)} flights landed; the real "
            f"section needs at least {realdata.MIN_LANDED_FLIGHTS} landed flights (to "
            "calibrate on some and evaluate on others)"
        )


def _real_files(path: str | None) -> list:
    """The flight-log files under ``path`` (as given when it has none: reported later)."""
    from pathlib import Path

    from suite.flightlog import FlightLogError, find_logs

    if path is None:
        return []
    try:
        return find_logs([path])
    except FlightLogError:
        return [Path(path)]


def run(args) -> int:
    from pathlib import Path

    real = args.real_data
    if real is None:
        shipped = Path(__file__).resolve().parents[2] / "assets" / "data" / "nanobench"
        real = str(shipped) if shipped.exists() else None
    elif not Path(real).exists():
        raise CLIError(f"--real-data {real}: no such folder or file")
    out_dir = Path(args.out) if args.out else Path(args.json).resolve().parent
    source = "--real-data" if args.real_data else "the shipped real data"
    check_outputs_apart(
        [(source, real), *((source, f) for f in _real_files(real))],
        [("--json", args.json), ("--out" if args.out else "--json's folder", out_dir)],
    )
    writable_file(args.json, "--json")
    if args.out:
        writable_folder(args.out, "--out")
    kw = {"real_data": real}
    if args.airframes is not None:
        kw["airframes"] = tuple(range(args.airframes))
    if args.landings is not None:
        kw["landings"] = args.landings
    if args.sections:
        valid = study.StudyConfig().sections
        chosen = tuple(s.strip() for s in args.sections.split(",") if s.strip())
        bad = [s for s in chosen if s not in valid]
        if bad or not chosen:
            raise CLIError(
                f"--sections: unknown {', '.join(bad) or '(empty)'}; valid: {', '.join(valid)}"
            )
        kw["sections"] = chosen
    try:
        cfg = study.StudyConfig.quick(**kw) if args.quick else study.StudyConfig(**kw)
    except ValueError as e:
        raise CLIError(str(e)) from None
    if args.real_data is not None and "real" not in cfg.sections:
        raise CLIError("--real-data: only with the real section (--sections ...,real)")
    if cfg.real_data is not None and "real" in cfg.sections:
        _check_real_data(cfg.real_data)  # before the flights, not after the whole study
    st = study.Study(cfg)
    bar = Progress(st.work(), "intrinsic", enabled=not args.quiet)
    st.progress = lambda n=1, note="": bar.update(n, note)
    result = st.run()
    bar.close()
    write_json(args.json, result)
    written = write_outputs(result, st.landings_csv, out_dir)
    _print_summary(result)
    print(f"wrote {args.json} and {len(written)} data/plot files in {out_dir}")
    return 0


def _print_summary(r: dict) -> None:
    main = r.get("main", {})
    for task, agents in main.items():
        if not isinstance(agents, dict):
            continue
        parts = []
        for agent, s in agents.items():
            red = next((v for k, v in s.items() if k.startswith("reduction_vs_")), None)
            txt = f"{agent} {1000 * s['radial']['mean_m']:.1f} mm"
            if red is not None:
                txt += (
                    f" ({100 * red['reduction']:+.0f} % [{100 * red['ci95'][0]:.0f}, "
                    f"{100 * red['ci95'][1]:.0f}])"
                )
            parts.append(txt)
        print(f"{task}: " + "; ".join(parts))
    if "rank" in r:
        s = r["rank"]["singular_values"]
        print(
            f"rank: singular values {', '.join(f'{x:.3g}' for x in s[:5])} ... -> rank "
            f"{r['rank']['rank']}"
        )
    if "onboard" in r:
        o = r["onboard"]
        print(
            f"onboard: {o['us_per_step']['spherical']:.1f} us/step (Python), "
            f"{o['flops_per_step']['spherical']['arithmetic']} flops, "
            f"{o['state_bytes']['spherical']} bytes of state"
        )
    if r.get("real"):
        s = r["real"]["summary"]
        print(
            "real data: end-point error "
            + ", ".join(f"{k} {1000 * v:.2f} mm" for k, v in s["end_xy_mean_m"].items())
        )
