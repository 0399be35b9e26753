"""The leaderboard's pages, generated from its results files: ``README.md`` and ``index.html``.

Both are pure functions of the protocol and the entries (no clock, no host): the same results
give the same bytes. ``index.html`` is self-contained (inline CSS and SVG, one small inline
script that only reports what rendered; no network at view time) and holds

* the ranking: IQM of the radial landing error over all tasks with its stratified-bootstrap
  95 % interval, mean error, success rate, probability of improvement over the reference agent;
* per task: mean, median and 90th percentile of the radial error and the success rate, each
  with its bootstrap 95 % interval;
* the landing error against the wind intensity per agent, with and without drift (intervals);
* the landing points around the pad, one panel per agent;
* the drift-versus-wind matrix of mean errors, one block per agent;
* the probability-of-improvement matrix.

Only ``verified`` entries are ranked and plotted; ``self-reported`` ones (checked, not re-run
here) are listed in a table of their own, unranked. An agent registered unranked (the
``oracle``, told the true state and wind: :func:`baselines.is_ranked`) is shown in the plots and
per-task tables but takes no rank and is never the P(better) reference. The headroom table
gives, per task, each agent's mean error and the share of the oracle-to-``dslpid`` gap it closes,
(dslpid - agent) / (dslpid - oracle). Entries made under another protocol are
never put in these tables; they are listed apart. Every text that comes from a results file is
escaped: :func:`html.escape` in the page, :func:`md_text` / :func:`md_code` in the README.
"""

from __future__ import annotations

import math
import re
from html import escape

from leaderboard import stats
from leaderboard.protocol import Protocol
from leaderboard.render import svg

REFERENCE_AGENT = "dslpid"

#: The first line of every README.md rendered here starts with README_TITLE and its third line
#: with README_GENERATED; every index.html opens with HTML_HEAD and has HTML_TITLE in its head:
#: what tells the pages of a board from files someone else wrote (:func:`rendered`).
README_TITLE = "# crazyland leaderboard: protocol "
README_GENERATED = (
    "Generated from `results/*.json` by `crazyland bench` and `crazyland submit`; do not "
    "edit by hand."
)
HTML_HEAD = (
    '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">\n<title>crazyland leaderboard: '
)
HTML_TITLE = "<h1>crazyland leaderboard <small>protocol "
#: the opening of a page that holds its signature (the title comes after the inline CSS and
#: script, about 1.3 kB in)
SIGNATURE_BYTES = 65_536


def rendered(name: str, opening: str) -> bool:
    """Whether a board page called ``name`` (``README.md`` or ``index.html``) whose first
    :data:`SIGNATURE_BYTES` bytes are ``opening`` is one :func:`readme` or :func:`html` wrote.
    """
    if name == "README.md":
        lines = opening.split("\n", 3)
        return (
            len(lines) > 3
            and lines[0].startswith(README_TITLE)
            and lines[1] == ""
            and lines[2].startswith(README_GENERATED)
        )
    if name == "index.html":
        return opening.startswith(HTML_HEAD) and HTML_TITLE in opening
    return False


def _mm(x, digits: int = 1) -> str:
    return "-" if x is None else f"{1000 * x:.{digits}f}"


def _ci_mm(ci) -> str:
    if not ci or ci[0] is None:
        return ""
    return f"[{_mm(ci[0])}, {_mm(ci[1])}]"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


_MD_BREAKS = re.compile(r"[\x00-\x1f\x7f\x85\u2028\u2029]+")
_MD_SPECIAL = re.compile(r"[\\`*\[\]<>&|!~{}#]|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])")
_MD_CODE_SAFE = re.compile(r"[A-Za-z0-9_.+\-:,()/ ]*")


def md_text(text) -> str:
    """``text`` as literal Markdown on one line: line breaks and control characters become a
    space; ``< > &`` become HTML entities; Markdown's structural characters (backslash,
    backtick, ``* [ ] | ! ~ { } #`` and ``_`` where it could start or end emphasis) are
    backslash-escaped.
    """
    s = _MD_BREAKS.sub(" ", str(text))

    def one(m):
        c = m.group(0)
        return {"<": "&lt;", ">": "&gt;", "&": "&amp;"}.get(c, "\\" + c)

    return _MD_SPECIAL.sub(one, s)


def md_code(text) -> str:
    """``text`` as a Markdown code span when it is plain (names, hashes, file names), else as
    :func:`md_text`.
    """
    s = str(text)
    return f"`{s}`" if _MD_CODE_SAFE.fullmatch(s) else md_text(s)


def verified(entries: list[dict]) -> list[dict]:
    """The entries that are ranked: status ``verified``."""
    return [d for d in entries if _status(d) == "verified"]


def unranked(entries: list[dict]) -> list[dict]:
    """The entries that are not verified (self-reported), by name."""
    return sorted(
        (d for d in entries if _status(d) != "verified"), key=lambda d: d["agent"]["name"]
    )


def ranked(entries: list[dict]) -> list[dict]:
    return sorted(entries, key=lambda d: (d["aggregate"]["iqm_radial_error_m"], d["agent"]["name"]))


def rankable(doc: dict) -> bool:
    """Whether an entry may take a rank: every agent but the registered unranked ones (the
    oracle, told privileged information).
    """
    import baselines

    return baselines.is_ranked(doc["agent"]["name"])


def split_rankable(entries: list[dict]) -> tuple[list[dict], list[dict]]:
    """(the entries that take a rank, the unranked references), order kept."""
    return [d for d in entries if rankable(d)], [d for d in entries if not rankable(d)]


def gap_share(agent_m, reference_m, oracle_m) -> float | None:
    """The share of the oracle-to-reference gap an agent closes: (ref - agent) / (ref - oracle);
    None when a mean is missing or the oracle is not better than the reference.
    """
    if agent_m is None or reference_m is None or oracle_m is None:
        return None
    gap = reference_m - oracle_m
    if not gap > 0:
        return None
    return (reference_m - agent_m) / gap


def headroom(protocol: Protocol, entries: list[dict], refs: list[dict]) -> dict:
    """Per task, the mean error of the oracle, every ranked agent and ``dslpid`` (that order:
    oracle, the others by IQM, dslpid last) with each one's share of the oracle-to-dslpid gap.

    Returns ``{"names": [...], "rows": [(task, [(mean, ci, share), ...]), ...]}``; empty names
    when there is no oracle or no ``dslpid`` entry.
    """
    oracle = refs[0] if refs else None
    base = next((d for d in entries if d["agent"]["name"] == REFERENCE_AGENT), None)
    if oracle is None or base is None:
        return {"names": [], "rows": []}
    cols = [oracle] + [d for d in entries if d is not base] + [base]
    out = []
    for t in protocol.task_names:
        o, b = oracle["summaries"].get(t), base["summaries"].get(t)
        if o is None or b is None:
            continue
        cells = []
        for d in cols:
            s = d["summaries"].get(t)
            if s is None:
                cells.append((None, None, None))
                continue
            share = gap_share(
                s["radial_error_mean_m"], b["radial_error_mean_m"], o["radial_error_mean_m"]
            )
            cells.append((s["radial_error_mean_m"], s["radial_error_mean_ci95_m"], share))
        out.append((t, cells))
    return {"names": [d["agent"]["name"] for d in cols], "rows": out}


def _share(x) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _status(doc: dict) -> str:
    return doc.get("leaderboard", {}).get("status", "unchecked")


def _scores(protocol: Protocol, doc: dict, tasks) -> dict:
    return stats.scores_by_task(doc["episodes"], tasks, protocol.max_radial_error_m)


def shared_tasks(entries: list[dict]) -> list[str]:
    if not entries:
        return []
    sets = [[t["task"] for t in d["tasks"]] for d in entries]
    return [t for t in sets[0] if all(t in s for s in sets[1:])]


def improvement_matrix(protocol: Protocol, entries: list[dict]) -> dict:
    """P(row < column) with intervals, for every ordered pair of entries, on shared tasks."""
    tasks = shared_tasks(entries)
    b = protocol.bootstrap
    scores = {d["agent"]["name"]: _scores(protocol, d, tasks) for d in entries}
    out = {}
    names = [d["agent"]["name"] for d in entries]
    for i, a in enumerate(names):
        for c in names[i + 1 :]:
            p, (lo, hi) = stats.probability_of_improvement(
                scores[a],
                scores[c],
                int(b["aggregate_resamples"]),
                int(b["seed"]),
                float(b["level"]),
            )
            out[(a, c)] = (p, (lo, hi))
            out[(c, a)] = (1 - p, (1 - hi, 1 - lo))
    return out


def _reference(entries: list[dict]) -> str | None:
    names = [d["agent"]["name"] for d in entries]
    if REFERENCE_AGENT in names:
        return REFERENCE_AGENT
    return names[0] if names else None


def _partial_note(entries: list[dict]) -> str:
    partial = [d["agent"]["name"] for d in entries if not d["complete"]]
    if not partial:
        return ""
    quick = any(d["quick"] for d in entries)
    kind = "--quick run" if quick else "partial run"
    return (
        f"This is a {kind} ({', '.join(partial)}): fewer episodes or tasks than the protocol; "
        "not leaderboard results."
    )


# ---------------------------------------------------------------- README.md
def _poi_against(protocol: Protocol, doc: dict, ref_doc: dict) -> tuple:
    """P(doc lands closer than ref_doc) with its interval."""
    return improvement_matrix(protocol, [doc, ref_doc])[
        (doc["agent"]["name"], ref_doc["agent"]["name"])
    ]


def _headroom_md(protocol: Protocol, entries: list[dict], refs: list[dict]) -> list[str]:
    room = headroom(protocol, entries, refs)
    if not room["names"]:
        return []
    names = room["names"]
    lines = [
        "",
        "## Headroom per task: mean radial error (mm) and share of the oracle-to-dslpid gap",
        "",
        f"(dslpid - agent) / (dslpid - oracle) on each task's mean error: 0 % is `dslpid`, "
        f"100 % the oracle, over 100 % a lower mean than the oracle's. `{md_text(names[0])}` is "
        "told the true state and wind (not ranked).",
        "",
        "| task | " + " | ".join(md_code(n) for n in names) + " |",
        "|" + "---|" * (1 + len(names)),
    ]
    for t, cells in room["rows"]:
        row = ["-" if m is None else f"{_mm(m)} {_ci_mm(ci)} ({_share(sh)})" for m, ci, sh in cells]
        lines.append(f"| `{t}` | " + " | ".join(row) + " |")
    return lines


def readme(protocol: Protocol, entries: list[dict], excluded: list[tuple[str, str]]) -> str:
    note = _partial_note(entries)
    others = unranked(entries)
    entries, refs = split_rankable(ranked(verified(entries)))
    ref = _reference(entries)
    poi = improvement_matrix(protocol, entries) if len(entries) > 1 else {}
    shown = entries + refs
    tasks = [t for t in protocol.task_names if any(t in d["summaries"] for d in shown)]
    lines = [
        f"{README_TITLE}{protocol.name}",
        "",
        f"{README_GENERATED} `index.html` beside this file has the same tables and the plots.",
        "",
        f"Protocol `{protocol.name}` (`protocol/{protocol.name}.json`, sha256 "
        f"`{protocol.sha256[:12]}`): {len(protocol.task_names)} tasks x "
        f"{protocol.episodes_per_task} episodes, drift tasks on "
        f"{len(protocol.airframes)} airframes, calibration budget "
        f"{protocol.calibration_flights} measured landings per airframe. Errors are radial "
        "landing errors (true position at touchdown, xy distance to the pad centre) in mm; "
        "[brackets]: bootstrap 95 % intervals. IQM: interquartile mean over every episode of "
        "every task (rliable), lower is better.",
        "",
    ]
    if note:
        lines += [f"> **{md_text(note)}**", ""]
    if not entries and not others:
        lines += ["No results yet: run `crazyland bench`.", ""]
    elif not entries:
        lines += ["No verified results yet: run `crazyland bench`.", ""]
    else:
        head = ["rank", "agent", "status", "IQM error (mm)", "mean error (mm)", "success"]
        if ref:
            head.append(f"P(better than {ref})")
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for k, d in enumerate(entries, 1):
            a = d["aggregate"]
            row = [
                str(k),
                md_code(d["agent"]["name"]),
                md_text(_status(d)),
                f"{_mm(a['iqm_radial_error_m'])} {_ci_mm(a['iqm_radial_error_ci95_m'])}",
                _mm(a["mean_radial_error_m"]),
                _pct(a["success_rate"]),
            ]
            if ref:
                name = d["agent"]["name"]
                if name == ref:
                    row.append("-")
                else:
                    p, (lo, hi) = poi[(name, ref)]
                    row.append(f"{p:.2f} [{lo:.2f}, {hi:.2f}]")
            lines.append("| " + " | ".join(row) + " |")
        if refs:
            lines += [
                "",
                "Not ranked (told privileged information no onboard sensor has): "
                + "; ".join(
                    f"{md_code(d['agent']['name'])} IQM "
                    f"{_mm(d['aggregate']['iqm_radial_error_m'])} "
                    f"{_ci_mm(d['aggregate']['iqm_radial_error_ci95_m'])} mm, mean "
                    f"{_mm(d['aggregate']['mean_radial_error_m'])} mm, success "
                    f"{_pct(d['aggregate']['success_rate'])}"
                    for d in refs
                )
                + ".",
            ]
        lines += _headroom_md(protocol, entries, refs)
        lines += ["", "## Mean radial error per task (mm)", ""]
        names = [d["agent"]["name"] for d in shown]
        lines += [
            "| task | w_max (1/s) | drift | " + " | ".join(md_code(n) for n in names) + " |",
            "|" + "---|" * (3 + len(names)),
        ]
        for t in tasks:
            spec = protocol.task(t)
            cells = []
            for d in shown:
                s = d["summaries"].get(t)
                cells.append(
                    "-"
                    if s is None
                    else f"{_mm(s['radial_error_mean_m'])} {_ci_mm(s['radial_error_mean_ci95_m'])}"
                )
            lines.append(
                f"| `{t}` | {spec.w_max_per_s:g} | {'yes' if spec.drift else 'no'} | "
                + " | ".join(cells)
                + " |"
            )
        lines += ["", "## Success rate per task", ""]
        lines += [
            "| task | " + " | ".join(md_code(n) for n in names) + " |",
            "|" + "---|" * (1 + len(names)),
        ]
        for t in tasks:
            cells = [
                ("-" if d["summaries"].get(t) is None else _pct(d["summaries"][t]["success_rate"]))
                for d in shown
            ]
            lines.append(f"| `{t}` | " + " | ".join(cells) + " |")
    if others:
        if entries:
            lines.append("")
        lines += [
            "## Self-reported entries (not re-run here, unranked)",
            "",
            "These passed the schema, protocol and consistency checks but could not be re-run "
            "here: their numbers are the submitter's and they take no rank.",
            "",
        ]
        head = ["agent", "status", "IQM error (mm)", "mean error (mm)", "success"]
        ref_doc = next((d for d in entries if d["agent"]["name"] == ref), None)
        if ref_doc is not None:
            head.append(f"P(better than {ref})")
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for d in others:
            a = d["aggregate"]
            row = [
                md_code(d["agent"]["name"]),
                md_text(_status(d)),
                f"{_mm(a['iqm_radial_error_m'])} {_ci_mm(a['iqm_radial_error_ci95_m'])}",
                _mm(a["mean_radial_error_m"]),
                _pct(a["success_rate"]),
            ]
            if ref_doc is not None:
                p, (lo, hi) = _poi_against(protocol, d, ref_doc)
                row.append(f"{p:.2f} [{lo:.2f}, {hi:.2f}]")
            lines.append("| " + " | ".join(row) + " |")
    if entries or others:
        lines += ["", "## Entries", ""]
        for d in shown + others:
            c = d["commit"]
            lines.append(
                f"- {md_code(d['agent']['name'])} ({md_text(d['agent']['source'])}, "
                f"{md_text(_status(d))}): {md_text(d['agent']['description'])} Commit "
                f"{md_code(str(c['sha'])[:10])}"
                f"{' (uncommitted changes)' if c.get('dirty') else ''}, "
                f"{md_text(d['machine'].get('cpus', '?'))} CPUs."
            )
    if excluded:
        lines += ["", "## Not shown", ""]
        lines += [f"- {md_code(name)}: {md_text(why)}" for name, why in excluded]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- plots
def plot_error_vs_wind(protocol: Protocol, entries: list[dict]) -> str:
    """Mean radial error (mm) against w_max, one line per agent, two panels (drift no/yes)."""
    panels = []
    winds = sorted({t.w_max_per_s for t in protocol.tasks})
    for drift in (False, True):
        tasks = [t for t in protocol.tasks if t.drift == drift]
        present = [d for d in entries if any(t.task in d["summaries"] for t in tasks)]
        if not present:
            continue
        hi = 0.0
        for d in present:
            for t in tasks:
                s = d["summaries"].get(t.task)
                if s and s["radial_error_mean_ci95_m"][1] is not None:
                    hi = max(hi, 1000 * s["radial_error_mean_ci95_m"][1])
        ax = svg.Axes(
            420,
            280,
            (min(winds) - 0.15, max(winds) + 0.15),
            (0, max(hi * 1.1, 1.0)),
            title=("drifting airframe" if drift else "perfect estimate"),
            xlabel="wind intensity w_max (1/s)",
            ylabel="mean radial error (mm)",
        )
        ax.frame(xticks=winds)
        n = len(present)
        for k, d in enumerate(present):
            c = svg.color(entries.index(d))
            off = (k - (n - 1) / 2) * 0.04
            xs, ys = [], []
            for t in sorted(tasks, key=lambda t: t.w_max_per_s):
                s = d["summaries"].get(t.task)
                if not s or s["radial_error_mean_m"] is None:
                    continue
                x = t.w_max_per_s + off
                lo, up = s["radial_error_mean_ci95_m"]
                ax.errorbar(x, 1000 * lo, 1000 * up, c)
                ax.circle(
                    x,
                    1000 * s["radial_error_mean_m"],
                    3.5,
                    c,
                    title=f"{d['agent']['name']} {t.task}: "
                    f"{_mm(s['radial_error_mean_m'])} mm {_ci_mm([lo, up])}",
                )
                xs.append(x)
                ys.append(1000 * s["radial_error_mean_m"])
            ax.polyline(xs, ys, c, dash="" if not drift else "4 2")
        panels.append(
            ax.svg(
                "landing error against wind intensity"
                + (", drifting airframe" if drift else ", perfect estimate")
            )
        )
    return "".join(panels)


def plot_landings(protocol: Protocol, entries: list[dict]) -> str:
    """Final xy positions around the pad, one panel per agent (filled: perfect estimate, ring:
    drifting airframe; colour: wind intensity).
    """
    winds = sorted({t.w_max_per_s for t in protocol.tasks})
    wind_color = {w: svg.sequential(i, len(winds)) for i, w in enumerate(winds)}
    drift = {t.task: t.drift for t in protocol.tasks}
    wmax = {t.task: t.w_max_per_s for t in protocol.tasks}
    r = 0.05
    for d in entries:
        for e in d["episodes"]:
            fp = e["final_position_m"]
            if fp[0] is not None and math.isfinite(fp[0]) and math.isfinite(fp[1]):
                r = max(r, abs(fp[0]), abs(fp[1]))
    r = min(1.2 * r, 2.6)
    out = []
    for d in entries:
        ax = svg.Axes(
            340,
            350,
            (-r, r),
            (-r, r),
            title=d["agent"]["name"],
            xlabel="x (m)",
            ylabel="y (m)",
            margin=(44, 10, 26, 34),
            equal=True,
        )
        ax.frame()
        if r >= 0.2:  # Eq. 8's c: the reward's precision radius
            ax.data_circle(0, 0, 0.2, "#999", dash="3 2")
        for e in d["episodes"]:
            fp = e["final_position_m"]
            if fp[0] is None or fp[1] is None:
                continue
            c = wind_color[wmax[e["task"]]]
            title = (
                f"{e['task']} seed {e['seed']}"
                f"{'' if e['airframe'] is None else ' airframe ' + str(e['airframe'])}: "
                f"{e['outcome']}, {_mm(e['radial_error_m'])} mm"
            )
            if drift[e["task"]]:
                ax.circle(fp[0], fp[1], 2.4, "none", stroke=c, title=title)
            else:
                ax.circle(fp[0], fp[1], 2.0, c, title=title, opacity=0.75)
        ax.parts.append(
            f'<path d="M{ax.x(0) - 5:.1f},{ax.y(0):.1f}h10M{ax.x(0):.1f},'
            f'{ax.y(0) - 5:.1f}v10" stroke="#000"/>'
        )
        out.append(ax.svg(f"landing points of {d['agent']['name']} around the pad"))
    items = [(f"w_max {w:g}", wind_color[w]) for w in winds]
    return f'<div>{svg.legend(items, 500)}</div><div class="plots">{"".join(out)}</div>'


def plot_drift_matrix(protocol: Protocol, entries: list[dict]) -> str:
    """Mean radial error per (drift, wind) cell, one block of two rows per agent."""
    winds = sorted({t.w_max_per_s for t in protocol.tasks})
    cell_w, cell_h, left, top = 64, 26, 150, 34
    by = {(t.drift, t.w_max_per_s): t.task for t in protocol.tasks}
    values = [
        d["summaries"][t]["radial_error_mean_m"]
        for d in entries
        for t in d["summaries"]
        if d["summaries"][t]["radial_error_mean_m"] is not None
    ]
    lo, hi = (min(values), max(values)) if values else (0.0, 1.0)
    parts = []
    for j, w in enumerate(winds):
        parts.append(
            f'<text x="{left + j * cell_w + cell_w / 2}" y="{top - 8}" '
            f'text-anchor="middle">w_max {w:g}</text>'
        )
    row = 0
    drifts = sorted({t.drift for t in protocol.tasks})
    for d in entries:
        for drift in drifts:
            y = top + row * cell_h
            label = f"{d['agent']['name']} {'drift' if drift else 'no drift'}"
            parts.append(
                f'<text x="{left - 6}" y="{y + 17}" text-anchor="end">{escape(label)}</text>'
            )
            for j, w in enumerate(winds):
                task = by.get((drift, w))
                s = d["summaries"].get(task) if task else None
                v = s["radial_error_mean_m"] if s else None
                parts.append(
                    f'<rect class="cell" x="{left + j * cell_w}" y="{y}" '
                    f'width="{cell_w - 2}" height="{cell_h - 2}" '
                    f'fill="{svg.heat(v, lo, hi)}"><title>{escape(str(task))}: '
                    f"{_mm(v)} mm</title></rect>"
                )
                parts.append(
                    f'<text x="{left + j * cell_w + cell_w / 2 - 1}" y="{y + 17}" '
                    f'text-anchor="middle">{_mm(v)}</text>'
                )
            row += 1
        row += 0.3
    height = int(top + row * cell_h + 8)
    return svg.svg(
        left + len(winds) * cell_w + 10,
        height,
        "".join(parts),
        "mean radial error (mm), drift against wind",
    )


# ---------------------------------------------------------------- index.html
_CSS = """
body{font-family:sans-serif;margin:24px auto;max-width:1200px;color:#222;padding:0 12px}
table{border-collapse:collapse;margin:8px 0 18px}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right;font-size:13px}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.verified{color:#08660b;font-weight:bold}.self-reported{color:#a35a00}
.note{background:#fff4d6;border:1px solid #e0b44a;padding:6px 10px}
.plots{display:flex;flex-wrap:wrap;gap:10px;align-items:flex-start}
.small{color:#666;font-size:12px} code{font-size:12px}
"""

_SELFTEST = """
(function(){
  var errors=[];
  window.addEventListener('error',function(e){errors.push(String(e.message));});
  window.addEventListener('load',function(){
    var svgs=document.querySelectorAll('svg.plot'),drawn=0,marks=0;
    svgs.forEach(function(s){var b=s.getBBox();if(b.width>0&&b.height>0)drawn++;
      marks+=s.querySelectorAll('.mark,.cell').length;});
    var rows=document.querySelectorAll('#ranking tbody tr').length;
    document.body.setAttribute('data-render',JSON.stringify({plots:svgs.length,drawn:drawn,
      marks:marks,rows:rows,errors:errors}));
  });
})();
"""


def _table_html(head: list[str], rows: list[list[str]], table_id: str = "") -> str:
    idattr = f' id="{table_id}"' if table_id else ""
    h = "".join(f'<th class="{"l" if i < 2 else ""}">{escape(c)}</th>' for i, c in enumerate(head))
    body = "".join(
        "<tr>"
        + "".join(f'<td class="{"l" if i < 2 else ""}">{c}</td>' for i, c in enumerate(r))
        + "</tr>"
        for r in rows
    )
    return f"<table{idattr}><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _references_html(refs: list[dict], replays: dict[str, str]) -> str:
    """The table of the unranked references (the oracle): shown, never ranked."""
    head = ["agent", "status", "IQM error (mm)", "mean error (mm)", "success", "replay"]
    rows = []
    for d in refs:
        a = d["aggregate"]
        st = _status(d)
        rel = replays.get(d["agent"]["name"])
        rows.append(
            [
                f'<span title="{escape(d["agent"]["description"])}">'
                f"{escape(d['agent']['name'])}</span>",
                f'<span class="{escape(st)}">{escape(st)}</span>',
                f"{_mm(a['iqm_radial_error_m'])} {_ci_mm(a['iqm_radial_error_ci95_m'])}",
                _mm(a["mean_radial_error_m"]),
                _pct(a["success_rate"]),
                f'<a href="{escape(rel)}">.rrd</a>' if rel else "-",
            ]
        )
    return (
        "<h2>Not ranked: the oracle reference</h2>"
        '<p class="small">Told the true state and the true wind at the drone (privileged '
        "observations no onboard sensor has): on the drift tasks, what the belief's drift "
        "costs; on the drift-free tasks onboard agents may land closer, so it is a reference, "
        "not a bound. Shown in the plots and per-task tables; it takes no rank and is never "
        "the P(better) reference.</p>" + _table_html(head, rows, "references")
    )


def _headroom_html(room: dict) -> str:
    """Per task, each agent's mean error with its share of the oracle-to-dslpid gap."""
    rows = [
        [escape(t)]
        + [
            "-" if m is None else f"{_mm(m)} {_ci_mm(ci)} <b>{_share(sh)}</b>"
            for m, ci, sh in cells
        ]
        for t, cells in room["rows"]
    ]
    return (
        "<h2>Headroom per task</h2>"
        '<p class="small">Mean radial error (mm) [bootstrap 95 %] and, in bold, the share of '
        "the oracle-to-dslpid gap each agent closes, (dslpid - agent) / (dslpid - oracle): "
        f"0 % is dslpid, 100 % the oracle ({escape(room['names'][0])}, not ranked), over "
        "100 % a lower mean than the oracle's.</p>"
        + _table_html(["task"] + [escape(n) for n in room["names"]], rows, "headroom")
    )


def _self_reported_html(protocol: Protocol, others: list[dict], ranked_: list[dict], ref) -> str:
    """The table of the unranked (self-reported) entries."""
    head = ["agent", "status", "IQM error (mm)", "mean error (mm)", "success"]
    ref_doc = next((d for d in ranked_ if d["agent"]["name"] == ref), None)
    if ref_doc is not None:
        head.append(f"P(better than {ref})")
    rows = []
    for d in others:
        a = d["aggregate"]
        st = _status(d)
        row = [
            f'<span title="{escape(d["agent"]["description"])}">'
            f"{escape(d['agent']['name'])}</span>",
            f'<span class="{escape(st)}">{escape(st)}</span>',
            f"{_mm(a['iqm_radial_error_m'])} {_ci_mm(a['iqm_radial_error_ci95_m'])}",
            _mm(a["mean_radial_error_m"]),
            _pct(a["success_rate"]),
        ]
        if ref_doc is not None:
            p, (lo, hi) = _poi_against(protocol, d, ref_doc)
            row.append(f"{p:.2f} [{lo:.2f}, {hi:.2f}]")
        rows.append(row)
    return (
        "<h2>Self-reported entries (not re-run here, unranked)</h2>"
        '<p class="small">These passed the schema, protocol and consistency checks but could '
        "not be re-run here: their numbers are the submitter's and they take no rank.</p>"
        + _table_html(head, rows, "self-reported")
    )


def html(
    protocol: Protocol,
    entries: list[dict],
    excluded: list[tuple[str, str]],
    replays: dict[str, str] | None = None,
) -> str:
    note = _partial_note(entries)
    others = unranked(entries)
    entries, refs = split_rankable(ranked(verified(entries)))
    replays = replays or {}
    ref = _reference(entries)
    poi = improvement_matrix(protocol, entries) if len(entries) > 1 else {}
    names = [d["agent"]["name"] for d in entries]
    shown = entries + refs
    shown_names = [d["agent"]["name"] for d in shown]
    tasks = [t for t in protocol.task_names if any(t in d["summaries"] for d in shown)]
    out = [
        f"{HTML_HEAD}{escape(protocol.name)}</title>",
        f"<style>{_CSS}</style><script>{_SELFTEST}</script></head><body>",
        f"{HTML_TITLE}{escape(protocol.name)}</small></h1>",
        f'<p class="small">{escape(protocol.raw.get("description", ""))} Protocol file sha256 '
        f"<code>{protocol.sha256[:12]}</code>. Radial landing error: xy distance of the true "
        "position at touchdown from the pad centre, mm; [brackets]: bootstrap 95 % intervals. "
        "IQM: interquartile mean over every episode of every task (rliable), lower is better. "
        "P(better): probability that the agent lands closer than the reference on a random "
        "episode of a random task.</p>",
    ]
    if note:
        out.append(f'<p class="note">{escape(note)}</p>')
    out.append("<h2>Ranking</h2>")
    head = ["rank", "agent", "status", "IQM error (mm)", "mean error (mm)", "success"]
    if ref:
        head.append(f"P(better than {ref})")
    head.append("replay")
    rows = []
    for k, d in enumerate(entries, 1):
        a = d["aggregate"]
        st = _status(d)
        name = d["agent"]["name"]
        row = [
            str(k),
            f'<span title="{escape(d["agent"]["description"])}">{escape(name)}</span>',
            f'<span class="{escape(st)}">{escape(st)}</span>',
            f"{_mm(a['iqm_radial_error_m'])} {_ci_mm(a['iqm_radial_error_ci95_m'])}",
            _mm(a["mean_radial_error_m"]),
            _pct(a["success_rate"]),
        ]
        if ref:
            if name == ref:
                row.append("-")
            else:
                p, (lo, hi) = poi[(name, ref)]
                row.append(f"{p:.2f} [{lo:.2f}, {hi:.2f}]")
        rel = replays.get(name)
        row.append(f'<a href="{escape(rel)}">.rrd</a>' if rel else "-")
        rows.append(row)
    out.append(_table_html(head, rows, "ranking"))
    out.append(
        '<p class="small">Status: <b>verified</b> entries were run here (crazyland bench, '
        "a policy evaluated by crazyland submit --policy, or a results file whose sampled "
        "episodes reproduced when re-run); <b>self-reported</b> ones passed every check "
        "but could not be re-run here. Replays: the protocol's replay episode of each "
        "built-in agent, written by crazyland bench beside this page (not kept in git); "
        "open one with <code>rerun replays/AGENT.rrd</code>, record any other episode "
        "with <code>crazyland replay</code>.</p>"
    )
    if refs:
        out.append(_references_html(refs, replays))
    room = headroom(protocol, entries, refs)
    if room["names"]:
        out.append(_headroom_html(room))
    if others:
        out.append(_self_reported_html(protocol, others, entries, ref))
    if entries:
        out.append('<h2>Landing error against wind intensity</h2><div class="plots">')
        out.append(svg.legend([(n, svg.color(i)) for i, n in enumerate(shown_names)], 600))
        out.append('</div><div class="plots">' + plot_error_vs_wind(protocol, shown) + "</div>")
        out.append("<h2>Drift against wind: mean radial error (mm)</h2>")
        out.append('<div class="plots">' + plot_drift_matrix(protocol, shown) + "</div>")
        out.append(
            '<h2>Landing points around the pad</h2><p class="small">Filled: perfect '
            "estimate; ring: drifting airframe; colour: wind intensity; dashed circle (when "
            "in range): 0.2 m, the reward's precision radius c; cross: the pad "
            "centre.</p>"
        )
        out.append(plot_landings(protocol, shown))
        out.append("<h2>Per task</h2>")
        head = [
            "task",
            "agent",
            "mean (mm)",
            "median (mm)",
            "p90 (mm)",
            "success",
            "landing time (s)",
            "touchdown (m/s)",
        ]
        rows = []
        for t in tasks:
            for d in shown:
                s = d["summaries"].get(t)
                if s is None:
                    continue
                rows.append(
                    [
                        escape(t),
                        escape(d["agent"]["name"]),
                        f"{_mm(s['radial_error_mean_m'])} {_ci_mm(s['radial_error_mean_ci95_m'])}",
                        f"{_mm(s['radial_error_median_m'])} "
                        f"{_ci_mm(s['radial_error_median_ci95_m'])}",
                        f"{_mm(s['radial_error_p90_m'])} {_ci_mm(s['radial_error_p90_ci95_m'])}",
                        f"{_pct(s['success_rate'])} [{_pct(s['success_rate_ci95'][0])}, "
                        f"{_pct(s['success_rate_ci95'][1])}]",
                        "-"
                        if s["landing_time_mean_s"] is None
                        else f"{s['landing_time_mean_s']:.2f}",
                        "-"
                        if s["touchdown_speed_mean_m_s"] is None
                        else f"{s['touchdown_speed_mean_m_s']:.2f}",
                    ]
                )
        out.append(_table_html(head, rows, "per-task"))
        if len(entries) > 1:
            out.append(
                '<h2>Probability of improvement</h2><p class="small">P(row lands '
                "closer than column), averaged over the shared tasks, with stratified "
                "bootstrap 95 % intervals.</p>"
            )
            rows = []
            for a in names:
                cells = [escape(a)]
                for c in names:
                    if a == c:
                        cells.append("-")
                    else:
                        p, (lo, hi) = poi[(a, c)]
                        cells.append(f"{p:.2f} [{lo:.2f}, {hi:.2f}]")
                rows.append(cells)
            out.append(_table_html(["row \\ column"] + names, rows, "improvement"))
    else:
        none = "No verified results yet" if others else "No results yet"
        out.append(f"<p>{none}: run <code>crazyland bench</code>.</p>")
    if entries or others:
        out.append("<h2>Entries</h2><ul>")
        for d in shown + others:
            c = d["commit"]
            out.append(
                f"<li><b>{escape(d['agent']['name'])}</b> ({escape(d['agent']['source'])},"
                f" {escape(_status(d))}): {escape(d['agent']['description'])} commit "
                f"<code>{escape(c['sha'][:10])}</code>"
                f"{' (uncommitted changes)' if c.get('dirty') else ''}, "
                f"{escape(str(d['machine'].get('cpus', '?')))} CPUs, "
                f"{len(d['episodes'])} episodes.</li>"
            )
        out.append("</ul>")
    if excluded:
        out.append("<h2>Not shown</h2><ul>")
        out += [f"<li>{escape(n)}: {escape(w)}</li>" for n, w in excluded]
        out.append("</ul>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
