"""The sysid report: Markdown, JSON and plots of one run of the loop.

``write_report(result, folder)`` writes ``report.md`` (data used and excluded, the declared
fit, the residual before, the ranking of every round, the effects added with their
intervals, the residual after, the held-out error before and after per flight and overall),
``sysid.json`` (the result document, :func:`public`) and PNG plots (matplotlib, when
installed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from suite.io import atomic_write_bytes, atomic_write_text, write_json
from suite.sysid.data import NOT_FLIGHT


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    return x


def public(report: dict) -> dict:
    """The result document as JSON-safe data (NaN as null)."""
    return _clean(report)


def exclusion_parts(excluded: dict) -> tuple[dict[str, int], dict[str, int]]:
    """(per log check, not flight) sample counts of a result's ``excluded_samples``."""
    reasons = excluded["reasons"]
    checks = {k: v for k, v in reasons.items() if k not in NOT_FLIGHT}
    return checks, {k: v for k, v in reasons.items() if k in NOT_FLIGHT}


def exclusion_line(excluded: dict) -> str:
    """One line on the samples left out: the log checks' union (a sample failing several
    checks counts once), the per-check counts (which overlap), the not-flight samples.
    """
    checks, not_flight = exclusion_parts(excluded)
    per_check = ", ".join(f"{k} {v}" for k, v in checks.items()) or "none"
    line = (
        f"excluded samples: {excluded['count']} failed the log checks, each counted once "
        f"(per check, a sample can fail several: {per_check})"
    )
    if not_flight:
        line += (
            f"; {sum(not_flight.values())} more left out as not flight ("
            + ", ".join(f"{k} {v}" for k, v in not_flight.items())
            + ")"
        )
    return line


def _mm(x) -> str:
    return (
        "-"
        if x is None or (isinstance(x, float) and not math.isfinite(x))
        else f"{1000 * x:.2f} mm"
    )


def markdown(result: dict) -> str:
    r = result
    lines = ["# crazyland sysid report", ""]
    lines += [
        f"Parameter set under test: `{r['params_in']['name']}` "
        f"({r['params_in']['source']}); inputs: {r['inputs']}; "
        f"{len(r['flights'])} flights; run time {r['run_time_s']:.1f} s.",
        "",
    ]
    ex = r["excluded_samples"]
    lines += [
        "## Data",
        "",
        f"Samples used: {r['samples_used']}. Excluded by the log quality checks: {ex['count']} "
        "(a sample counts once here however many checks it fails; the counts per check below "
        "overlap).",
        "",
    ]
    checks, not_flight = exclusion_parts(ex)
    if checks:
        lines += ["| check | samples |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(checks.items())] + [""]
    lines.append(
        f"Left out as not flight (samples that pass the checks): {sum(not_flight.values())}."
    )
    if not_flight:
        lines += ["", "| reason | samples |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(not_flight.items())]
    if r["flights_dropped"]:
        lines += [
            "",
            "Flights dropped: " + ", ".join(f"{k} ({v})" for k, v in r["flights_dropped"].items()),
        ]
    lines += [
        "",
        "Folds (held-out flights, split by flight): " + "; ".join(", ".join(f) for f in r["folds"]),
        "",
    ]
    if r.get("thrust_stand"):
        ts = r["thrust_stand"]
        lines += [
            "## Thrust stand",
            "",
            f"kf = {ts['kf_n_per_rpm2']:.4g} N/rpm^2 (RMS {1000 * ts['kf_rms_n']:.2f} mN "
            f"per rotor), rpm = {ts['pwm_only']['rpm_const']:.1f} + "
            f"{ts['pwm_only']['rpm_per_pwm']:.4f} pwm at {ts['pwm_only']['vbat_ref_v']:.2f}"
            f" V; battery term {ts['with_battery']['thrust_per_volt']:.3f} of thrust per "
            f"volt at PWM 50,000 ({ts['samples']} samples).",
            "",
        ]
    lines += ["## Declared model, fitted", "", "| term | parameter | value |", "|---|---|---|"]
    for term, entry in r["declared_fit"].items():
        for k, v in entry["params"].items():
            lines.append(f"| {term} | {k} | {v:.6g} |")
    lines += [
        "",
        "## Residual (RMS over windows, all flights)",
        "",
        "| channel | before | after |",
        "|---|---|---|",
    ]
    for ch, v in r["residual_rms"]["before"].items():
        lines.append(f"| {ch} | {v:.4g} | {r['residual_rms']['after'][ch]:.4g} |")
    lines += ["", f"Units: {r['residual_rms']['unit']}.", ""]
    lines += ["## Candidate effects ranked by held-out explained fraction", ""]
    for rnd in r["rounds"]:
        lines += [
            f"Round {rnd['round']}: added **{rnd['added'] or 'nothing'}**"
            + (f" ({rnd['stop']})" if rnd.get("stop") else ""),
            "",
            "| rank | effect | explained fraction (held-out) | simulator can express | note |",
            "|---|---|---|---|---|",
        ]
        for i, row in enumerate(rnd["ranking"], 1):
            note = row.get("rejected", "")
            if "heldout_error_with_m" in row and not note:
                note = f"held-out error with it {_mm(row['heldout_error_with_m'])}"
            lines.append(
                f"| {i} | {row['name']} | {row['explained_fraction_heldout']:.4f} | "
                f"{'yes' if row['expressible'] else 'no'} | {note} |"
            )
        lines.append("")
    if r["effects_skipped"]:
        lines += [
            "Not searched: " + "; ".join(f"{k} ({v})" for k, v in r["effects_skipped"].items()),
            "",
        ]
    if r.get("declared_moved"):
        lines += [
            "## Declared parameters the fit moves (findings)",
            "",
            "Each is written into the new set unless it falls outside the schema (the set's "
            "comment then says why).",
            "",
        ]
        lines += ["| finding | parameter | declared | fitted | 95 % interval (by flight) |"]
        lines += ["|---|---|---|---|---|"]
        for m in r["declared_moved"]:
            lines.append(
                f"| {m['finding']} | {m['term']}.{m['param']} | {m['declared']:.6g} | "
                f"{m['fitted']:.6g} | [{m['ci95'][0]:.6g}, {m['ci95'][1]:.6g}] |"
            )
        lines.append("")
    if r.get("declared_moved_unconfirmed"):
        lines += [
            f"Declared parameters the fit moves on {len(r['flights'])} flights, too few for an "
            "interval over flights, so not findings and not written: "
            + "; ".join(m["finding"] for m in r["declared_moved_unconfirmed"]),
            "",
        ]
    if r.get("indoor_mocap"):
        lines += [
            "Indoor flights under motion capture: a steady wind (or constant force) is only "
            "added on overwhelming evidence.",
            "",
        ]
    lines += ["## Effects added", ""]
    if not r["effects_added"]:
        lines += [
            "None: nothing the simulator can express explains enough of the held-out residual.",
            "",
        ]
    for eff in r["effects_added"]:
        lines.append(
            f"- **{eff['name']}**: "
            + ", ".join(
                f"{k} = {v:.6g} [{eff['params_ci'].get(k, [math.nan] * 2)[0]:.6g}, "
                f"{eff['params_ci'].get(k, [math.nan] * 2)[1]:.6g}] {eff['units'].get(k, '')}"
                for k, v in eff["params"].items()
            )
        )
    lines += ["", "Intervals: 95 % bootstrap over flights (whole flights resampled).", ""]
    if r.get("sindy_terms"):
        lines += [
            "Sparse regression (SINDy) of the final residual keeps "
            f"{len(r['sindy_terms'])} terms; the largest: "
            + ", ".join(
                f"{t['channel']}: {t['coefficient']:.3g} {t['feature']}"
                for t in sorted(r["sindy_terms"], key=lambda t: -abs(t["coefficient"]))[:6]
            ),
            "",
        ]
    lines += _validation_lines(r)
    m = r["heldout_metric"]
    lines += [
        "## The regression's own held-out error",
        "",
        f"Metric: `{m['name']}` ({m['unit']}): {m['description']}. Declared model refitted: "
        f"{_mm(r['regression_heldout_error_declared_refit'])}; identified model: "
        f"{_mm(r['regression_heldout_error_identified'])}"
        + (
            f", ratio {r['regression_heldout_error_ratio']:.3f}."
            if r.get("regression_heldout_error_ratio") is not None
            else "."
        ),
        "",
        "| flight | declared, refitted | identified |",
        "|---|---|---|",
    ]
    per = r["regression_heldout_error_per_flight"]
    for fid, b in per["declared_refit"].items():
        lines.append(f"| {fid} | {_mm(b)} | {_mm(per['identified'][fid])} |")
    lines += ["", f"New parameter set: {r.get('params_out') or 'none written'}.", ""]
    return "\n".join(lines)


def _validation_lines(r: dict) -> list[str]:
    """The simulator's error: the validation's table, or the given set's replay alone."""
    v = r.get("validation")
    if v is None:
        return [
            "## The simulator's error",
            "",
            f"The set as given (`{r['params_in']['name']}`) replayed through the MuJoCo "
            f"simulator on every flight: {_mm(r['heldout_error_before'])} "
            f"(`heldout_error_before`; {r['heldout_error_kind']}).",
            "",
        ]
    lines = [
        "## The simulator's error on held-out flights",
        "",
        f"Metric: `{v['metric']['name']}` ({v['metric']['unit']}): "
        f"{v['metric']['description']}. Split: {v['split']}; identified on "
        f"{v['training_flights']} flights.",
        "",
        f"Simulator, the set as given (`{v['given_set']}`): {_mm(v['simulator_given'])}; "
        f"simulator, the identified set (`{v['identified_set']}`): "
        f"{_mm(v['simulator_identified'])}; ratio {v['simulator_ratio']:.3f}. "
        f"The regression on the same flights and start points: declared model refitted "
        f"{_mm(v['regression_declared_refit'])}, identified model "
        f"{_mm(v['regression_identified'])}.",
        "",
        f"Hover margin (maximum thrust / weight): given {v['hover_margin_given']:.3f}, "
        f"identified {v['hover_margin_identified']:.3f}.",
        "",
        "| flight | starts | simulator, given set | simulator, identified set | "
        "regression, declared refit | regression, identified | commands above the rotor "
        "limit (given / identified) |",
        "|---|---|---|---|---|---|---|",
    ]
    for fid, f in v["per_flight"].items():
        lines.append(
            f"| {fid} | {f['starts']} | {_mm(f['simulator_given'])} | "
            f"{_mm(f['simulator_identified'])} | {_mm(f['regression_declared_refit'])} | "
            f"{_mm(f['regression_identified'])} | {100 * f['commands_above_limit_given']:.1f} % "
            f"/ {100 * f['commands_above_limit_identified']:.1f} % |"
        )
    return lines + [""]


def _replay_plots(validation, save, plt) -> None:
    """Simulated against measured centre-of-mass paths for the kept held-out flights."""
    for fid, rep in validation.replays.items():
        fd = validation.flights[fid]
        fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
        for c, ax in enumerate(axes):
            ax.plot(fd.t - fd.t[0], fd.p[:, c], "k-", lw=0.8, label="measured")
            for key, color in (("given", "tab:red"), ("identified", "tab:blue")):
                r = rep[key]
                for i, k in enumerate(r.starts):
                    tt = fd.t[k : k + r.steps + 1] - fd.t[0]
                    ax.plot(
                        tt,
                        r.paths_m[i, :, c],
                        "-",
                        color=color,
                        lw=1.0,
                        label=f"simulator, {key} set" if (i == 0 and c == 0) else None,
                    )
            ax.set_ylabel(f"{'xyz'[c]} (m)")
        axes[0].legend(fontsize=7, loc="best")
        axes[0].set_title(f"{fid}: {r.steps}-sample open-loop replays from logged states")
        axes[-1].set_xlabel("time (s)")
        save(fig, f"replay_{fid}.png")


def _plots(result: dict, folder: Path, model=None, validation=None) -> list[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is in the viz/dev environment
        return []
    import io

    out = []

    def save(fig, name):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        atomic_write_bytes(folder / name, buf.getvalue())
        out.append(name)

    ranking = result["rounds"][0]["ranking"]
    fig, ax = plt.subplots(figsize=(7, 0.35 * len(ranking) + 1))
    names = [r["name"] for r in ranking][::-1]
    vals = [max(r["explained_fraction_heldout"], -0.1) for r in ranking][::-1]
    ax.barh(
        names, vals, color=["tab:blue" if r["expressible"] else "tab:gray" for r in ranking][::-1]
    )
    ax.axvline(result["config"]["min_explained"], color="k", lw=0.8, ls="--")
    ax.set_xlabel("explained fraction of the held-out residual (round 1; clipped at -0.1)")
    save(fig, "ranking.png")

    per = result["regression_heldout_error_per_flight"]
    ids = list(per["declared_refit"])
    b = [1000 * (per["declared_refit"][i] or 0) for i in ids]
    a = [1000 * (per["identified"][i] or 0) for i in ids]
    fig, ax = plt.subplots(figsize=(max(6, 0.18 * len(ids) + 2), 3.5))
    x = np.arange(len(ids))
    ax.bar(x - 0.2, b, 0.4, label="regression, declared model refitted")
    ax.bar(x + 0.2, a, 0.4, label="regression, identified model")
    ax.set_xticks(x, ids, rotation=90, fontsize=6)
    ax.set_ylabel(f"held-out rollout error after {result['config']['horizon_s']} s (mm)")
    ax.legend()
    save(fig, "regression_heldout_error.png")
    if validation is not None:
        _replay_plots(validation, save, plt)

    if model is not None:
        design = model.design
        rb, ra = model.res_before, model.res_after
        h = np.concatenate(
            [
                fd.p[(fd.windows[:, 0] + fd.windows[:, 1]) // 2, 2]
                for fd in design.flights
                if fd.windows.shape[0]
            ]
        )
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(h, rb[:, 2], ".", ms=1, alpha=0.4, label="before")
        ax.plot(h, ra[:, 2], ".", ms=1, alpha=0.4, label="after")
        ax.set_xscale("log")
        ax.set_xlabel("centre-of-mass height above the floor (m)")
        ax.set_ylabel("vertical acceleration residual (m/s^2)")
        ax.legend(markerscale=8)
        save(fig, "residual_vs_height.png")
    return out


def write_report(result, folder, validation=None) -> dict[str, str]:
    """Writes report.md, sysid.json and the plots of a :class:`~suite.sysid.trace.SysidResult`
    (with the simulator replays of a :class:`~suite.sysid.validate.Validation`) into
    ``folder``; returns their paths.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plots = _plots(result.report, folder, result.model, validation)
    text = markdown(result.report)
    if plots:
        text += "\n## Plots\n\n" + "\n".join(f"![{p}]({p})" for p in plots) + "\n"
    atomic_write_text(folder / "report.md", text)
    write_json(folder / "sysid.json", public(result.report))
    return {
        "markdown": str(folder / "report.md"),
        "json": str(folder / "sysid.json"),
        "plots": [str(folder / p) for p in plots],
    }
