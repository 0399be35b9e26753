"""The benchmark protocol, the cross-task statistics, results files and ``crazyland bench``."""

from __future__ import annotations

import copy
import html
import json
from pathlib import Path

import numpy as np
import pytest

from leaderboard import protocol as protocol_lib
from leaderboard import results, stats, validate
from leaderboard.board import Board
from leaderboard.cli import main
from leaderboard.render import pages as render
from leaderboard.results import ResultsError
from leaderboard.runner.episodes import AgentSpec, run_episodes

SMALL = Path(__file__).parent / "data" / "protocol-small.json"


@pytest.fixture(scope="module")
def small():
    return protocol_lib.load(SMALL)


@pytest.fixture(scope="module")
def small_board(tmp_path_factory, small):
    """A leaderboard made by ``crazyland bench`` on the small test protocol (dslpid)."""
    out = tmp_path_factory.mktemp("board")
    assert main(["bench", "--protocol", str(SMALL), "--out", str(out), "--quiet"]) == 0
    return out


# ---------------------------------------------------------------- the protocol file
def test_current_protocol_is_the_ten_tasks_with_fixed_seeds_and_airframes():
    """Fails if crazyland-v1 does not hold the ten tasks (five winds, with and without drift)
    at their registered versions, 100 fixed seeds per task shared by all tasks, ten airframes in
    blocks of ten on the drift tasks, the M = 30 calibration budget and the four built-in
    agents; or if a task it names is not registered (the bench would refuse to run).
    """
    p = protocol_lib.load()
    assert p.name == "crazyland-v1" and p.version == 1
    winds = sorted({t.w_max_per_s for t in p.tasks})
    assert winds == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert sorted((t.w_max_per_s, t.drift) for t in p.tasks) == sorted(
        (w, d) for w in winds for d in (False, True)
    )
    assert p.agents == ("dslpid", "dslpid+corr", "sac", "sac+corr")
    assert p.calibration_flights == 30
    eps = {t: p.episodes(t) for t in p.task_names}
    assert all(len(e) == 100 for e in eps.values())
    seeds = [e.seed for e in eps["land_calm"]]
    assert all([e.seed for e in v] == seeds for v in eps.values())
    drift = eps["land_extreme_drift"]
    assert [e.airframe for e in drift] == [a for a in p.airframes for _ in range(10)]
    assert all(e.airframe is None for e in eps["land_extreme"])
    assert len(set(p.airframes)) == 10
    p.check_tasks()  # every task registered, at the pinned version


def test_quick_subset_covers_every_task_and_airframes(small):
    """Fails if the quick subset is not the first episodes (one per airframe on drift tasks)."""
    p = protocol_lib.load()
    q = p.all_episodes(quick=True)
    assert {e.task for e in q} == set(p.task_names)
    drift = [e for e in q if e.task == "land_calm_drift"]
    assert [e.airframe for e in drift] == list(p.airframes[: p.quick_episodes_per_task])
    assert [e.seed for e in small.episodes("land_calm", quick=True)] == [100000]


def test_unregistered_task_or_agent_fails_loudly(tmp_path):
    """Fails if a protocol naming an unregistered task or built-in agent is accepted, or if the
    error does not name what is missing (the bench must never skip silently).
    """
    raw = json.loads(SMALL.read_text())
    raw["tasks"].append(
        {"task": "land_windy", "version": "land_windy-v1", "w_max_per_s": 3.0, "drift": False}
    )
    raw["agents"] = ["dslpid", "pilot"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    p = protocol_lib.load(bad)
    with pytest.raises(protocol_lib.ProtocolError, match="land_windy"):
        p.check_tasks()
    with pytest.raises(protocol_lib.ProtocolError, match="pilot"):
        p.check_agents()
    assert main(["bench", "--protocol", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert not (tmp_path / "o" / "results").exists()


def test_pinned_task_version_must_match(tmp_path):
    """Fails if a protocol pinning another version of a task is run (a changed task needs a new
    protocol version).
    """
    raw = json.loads(SMALL.read_text())
    raw["tasks"][0]["version"] = "land_calm-v0"
    bad = tmp_path / "old.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(protocol_lib.ProtocolError, match="land_calm-v0"):
        protocol_lib.load(bad).check_tasks()


@pytest.mark.parametrize(
    "edit,needle",
    [
        (lambda r: r.pop("seeds"), "missing field 'seeds'"),
        (lambda r: r["drift"].update(episodes_per_airframe=3), "must equal seeds.count"),
        (lambda r: r["tasks"].append(dict(r["tasks"][0])), "listed twice"),
    ],
)
def test_malformed_protocol_names_the_field(tmp_path, edit, needle):
    """Fails if a malformed protocol file is accepted or its error does not name the field."""
    raw = json.loads(SMALL.read_text())
    edit(raw)
    bad = tmp_path / "p.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(protocol_lib.ProtocolError, match=needle):
        protocol_lib.load(bad)


# ---------------------------------------------------------------- statistics
def test_iqm_cuts_a_quarter_off_each_end():
    """Fails if the IQM is not the mean of the middle half (rliable's trim_mean 0.25)."""
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5
    assert stats.iqm([100, 1, 2, 3]) == 2.5
    x = np.random.default_rng(0).normal(size=101)
    a = np.sort(x)
    assert stats.iqm(x) == pytest.approx(a[25:76].mean())


def test_probability_of_improvement():
    """Fails if P(X < Y) is not 1 for a uniformly better agent, 0.5 against itself, complementary
    when swapped, or its interval is not deterministic for a seed and around the estimate.
    """
    rng = np.random.default_rng(1)
    y = {t: rng.uniform(0.05, 0.1, 30) for t in ("a", "b")}
    x = {t: v - 0.06 for t, v in y.items()}
    p, ci = stats.probability_of_improvement(x, y, resamples=300)
    assert p == 1.0 and ci == (1.0, 1.0)
    p, _ = stats.probability_of_improvement(y, y, resamples=300)
    assert p == 0.5
    z = {t: rng.uniform(0.04, 0.09, 30) for t in ("a", "b")}
    p1, ci1 = stats.probability_of_improvement(z, y, resamples=300, seed=3)
    p2, ci2 = stats.probability_of_improvement(y, z, resamples=300, seed=3)
    assert p1 + p2 == pytest.approx(1.0)
    assert ci1[0] <= p1 <= ci1[1]
    assert stats.probability_of_improvement(z, y, resamples=300, seed=3) == (p1, ci1)


def test_iqm_interval_is_stratified_and_seeded():
    """Fails if the IQM interval does not contain the estimate, changes for the same seed, or
    mixes tasks (a task with one constant score must keep its weight in every resample).
    """
    by = {"a": np.full(20, 1.0), "b": np.linspace(0, 0.1, 20)}
    p, (lo, hi) = stats.iqm_with_ci(by, resamples=500, seed=0)
    assert lo <= p <= hi
    assert stats.iqm_with_ci(by, resamples=500, seed=0) == (p, (lo, hi))
    # half the pooled scores are 1.0 in every stratified resample: the IQM stays in between
    assert 0.05 < lo <= hi < 1.0


# ---------------------------------------------------------------- evaluation units
def test_an_episode_reproduces_alone_in_a_fresh_environment(small):
    """Fails if an episode's record depends on the episodes run before it in the same
    environment (the re-run verification of submissions relies on this).
    """
    eps = small.episodes("land_strong")
    together = run_episodes(small, AgentSpec("dslpid"), eps)
    alone = [run_episodes(small, AgentSpec("dslpid"), [e])[0] for e in reversed(eps)]
    assert together == list(reversed(alone))
    assert [r["seed"] for r in together] == [e.seed for e in eps]
    assert all(r["task"] == "land_strong" and r["airframe"] is None for r in together)


# ---------------------------------------------------------------- results files
def test_bench_results_pass_schema_and_protocol(small_board, small):
    """Fails if a results file written by the bench does not validate (schema, protocol, ranges,
    summaries), or lacks the provenance fields.
    """
    doc = results.load(small_board / "results" / "dslpid.json")
    validate.check(doc, small)
    assert doc["leaderboard"]["status"] == "verified"
    assert doc["complete"] and not doc["quick"]
    assert len(doc["episodes"]) == 8 and set(doc["summaries"]) == {"land_calm", "land_strong"}
    assert doc["commit"]["sha"] and doc["machine"]["cpus"] >= 1
    assert {"crazyland", "mujoco", "numpy"} <= set(doc["software"])
    assert doc["protocol"] == small.summary()


@pytest.mark.parametrize(
    "edit,path",
    [
        (lambda d: d["episodes"][3].update(outcome="flew"), "$.episodes[3].outcome"),
        (lambda d: d["episodes"][1].pop("max_tilt_rad"), "$.episodes[1]"),
        (lambda d: d["episodes"][0].update(seed=-1), "$.episodes[0].seed"),
        (lambda d: d["episodes"][2].update(pilot="me"), "$.episodes[2]"),
        (lambda d: d["agent"].update(name="../../etc"), "$.agent.name"),
        (lambda d: d.update(format="crazyland-results-v0"), "$.format"),
        (lambda d: d.pop("machine"), "$"),
    ],
)
def test_schema_rejects_with_the_json_path(small_board, edit, path):
    """Fails if a document the schema forbids is accepted, or if the error does not name the
    JSON path of the problem.
    """
    doc = results.load(small_board / "results" / "dslpid.json")
    validate.check_schema(doc)  # the untouched file passes
    bad = copy.deepcopy(doc)
    edit(bad)
    with pytest.raises(ResultsError) as e:
        validate.check_schema(bad)
    assert e.value.path == path


def test_results_text_is_canonical_and_parsing_strict(small_board):
    """Fails if a results file does not round-trip, if the same document gives other bytes, or
    if NaN, duplicate keys or non-UTF-8 input are accepted.
    """
    text = (small_board / "results" / "dslpid.json").read_text()
    doc = results.loads(text.encode())
    assert results.dumps(doc) == text
    for bad, needle in (
        (b'{"a": NaN}', "NaN"),
        (b'{"a": 1, "a": 2}', "twice"),
        (b"\xff\xfe", "UTF-8"),
        (b'{"a": ', "not valid JSON"),
    ):
        with pytest.raises(ResultsError, match=needle):
            results.loads(bad)


def test_bench_is_deterministic(tmp_path, small_board):
    """Fails if two bench runs of the same protocol write different results or pages."""
    out = tmp_path / "again"
    assert (
        main(["bench", "--protocol", str(SMALL), "--out", str(out), "--quiet", "--no-replay"]) == 0
    )
    a = results.load(small_board / "results" / "dslpid.json")
    b = results.load(out / "results" / "dslpid.json")
    a["leaderboard"].pop("replay")
    assert a == b


def test_bench_writes_pages_and_one_replay_per_agent(small_board):
    """Fails if the bench does not write the README table (a row per agent), the HTML page
    (table and plots, no network), and a replay per agent.
    """
    readme = (small_board / "README.md").read_text()
    assert "| 1 | `dslpid` | verified |" in readme
    page = (small_board / "index.html").read_text()
    assert 'id="ranking"' in page and page.count('class="plot"') >= 3
    assert "replays/dslpid.rrd" in page
    assert "http://" not in page.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert "https://" not in page
    assert (small_board / "replays" / "dslpid.rrd").stat().st_size > 10_000


def test_partial_run_never_enters_the_leaderboard(capsys):
    """Fails if a --quick or --tasks run may be written into the project's leaderboard."""
    from leaderboard.board import DEFAULT_ROOT

    before = sorted((p.name, p.stat().st_mtime_ns) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    for partial in (["--quick"], ["--tasks", "land_calm"]):
        assert (
            main(["bench", *partial, "--agents", "dslpid", "--out", str(DEFAULT_ROOT), "--quiet"])
            == 2
        )
    after = sorted((p.name, p.stat().st_mtime_ns) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    assert before == after
    assert "partial run" in capsys.readouterr().err


def test_entries_of_another_protocol_are_never_mixed(small_board, small, tmp_path):
    """Fails if a results file of another protocol shows up in the tables."""
    import shutil

    board_dir = tmp_path / "b"
    shutil.copytree(small_board, board_dir)
    doc = results.load(board_dir / "results" / "dslpid.json")
    doc["protocol"] = {"name": "crazyland-v900", "version": 900, "sha256": "0" * 64}
    doc["agent"]["name"] = "old-agent"
    results.write(board_dir / "results" / "old-agent.json", doc)
    board = Board(board_dir, small)
    shown, excluded = board.entries()
    assert [d["agent"]["name"] for d in shown] == ["dslpid"]
    assert excluded and excluded[0][0] == "old-agent.json"
    board.rebuild()
    readme = (board_dir / "README.md").read_text()
    assert "`old-agent.json`" in readme.split("## Not shown")[1]
    assert "`old-agent`" not in readme.split("## Not shown")[0]


def test_render_ranks_by_iqm(small_board, small):
    """Fails if the ranking is not by IQM (lower first) or the improvement matrix is not
    complementary.
    """
    doc = results.load(small_board / "results" / "dslpid.json")
    worse = copy.deepcopy(doc)
    worse["agent"]["name"] = "worse"
    for e in worse["episodes"]:
        e["radial_error_m"] += 0.05
    worse["aggregate"] = results.aggregate(small, worse["episodes"], ["land_calm", "land_strong"])
    order = [d["agent"]["name"] for d in render.ranked([worse, doc])]
    assert order == ["dslpid", "worse"]
    m = render.improvement_matrix(small, [doc, worse])
    assert m[("dslpid", "worse")][0] == 1.0 and m[("worse", "dslpid")][0] == 0.0


def test_workers_give_identical_results(tmp_path, small_board):
    """Fails if spreading the bench over worker processes (one environment each, the local
    backend) changes any record of the default (vector) run.
    """
    out = tmp_path / "w2"
    assert (
        main(
            [
                "bench",
                "--protocol",
                str(SMALL),
                "--out",
                str(out),
                "--quiet",
                "--no-replay",
                "--backend",
                "local",
                "--workers",
                "2",
            ]
        )
        == 0
    )
    a = results.load(small_board / "results" / "dslpid.json")
    b = results.load(out / "results" / "dslpid.json")
    assert a["episodes"] == b["episodes"] and a["summaries"] == b["summaries"]


def test_vector_backend_gives_identical_results(tmp_path, small_board):
    """Fails if the bench in one process with one environment (the local backend, the
    reference path) and on few batched worlds spread over two workers give any record other
    than the default (vector) run's.
    """
    out = tmp_path / "one"
    assert (
        main(
            [
                "bench",
                "--protocol",
                str(SMALL),
                "--out",
                str(out),
                "--quiet",
                "--no-replay",
                "--backend",
                "local",
            ]
        )
        == 0
    )
    a = results.load(small_board / "results" / "dslpid.json")
    b = results.load(out / "results" / "dslpid.json")
    assert a["episodes"] == b["episodes"] and a["summaries"] == b["summaries"]
    out = tmp_path / "vec"
    assert (
        main(
            [
                "bench",
                "--protocol",
                str(SMALL),
                "--out",
                str(out),
                "--quiet",
                "--no-replay",
                "--backend",
                "vector",
                "--worlds",
                "4",
                "--workers",
                "2",
            ]
        )
        == 0
    )
    a = results.load(small_board / "results" / "dslpid.json")
    b = results.load(out / "results" / "dslpid.json")
    assert a["episodes"] == b["episodes"] and a["summaries"] == b["summaries"]


def test_an_agent_that_cannot_be_built_fails_before_the_run(tmp_path, monkeypatch, capsys):
    """Fails if the bench starts evaluating (or writes anything) when one of its agents cannot
    be built, or if the error does not name the agent and the reason.
    """
    import baselines

    def factory(context):
        raise ValueError("no such checkpoint folder")

    monkeypatch.setitem(
        baselines.AGENTS, "broken", baselines.AgentSpec("broken", factory, "cannot be built")
    )
    out = tmp_path / "o"
    assert (
        main(
            [
                "bench",
                "--protocol",
                str(SMALL),
                "--agents",
                "dslpid,broken",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "agent 'broken' cannot be built: no such checkpoint folder" in err
    assert not out.exists()


# ---------------------------------------------------------------- where bench writes
def test_bench_writes_an_untracked_folder_by_default(tmp_path, monkeypatch, capsys):
    """Fails if a full `crazyland bench` without --out writes anywhere but bench-results/ (a
    fresh clone's `make bench` would rewrite the committed leaderboard), or if --update-board
    can be combined with --out or a partial run.
    """
    from leaderboard.board import DEFAULT_ROOT

    before = sorted((p.name, p.stat().st_mtime_ns) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--protocol", str(SMALL), "--quiet", "--no-replay"]) == 0
    assert (tmp_path / "bench-results" / "results" / "dslpid.json").is_file()
    assert (tmp_path / "bench-results" / "README.md").is_file()
    after = sorted((p.name, p.stat().st_mtime_ns) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    assert before == after
    capsys.readouterr()
    assert main(["bench", "--update-board", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "--update-board" in capsys.readouterr().err
    assert main(["bench", "--update-board", "--quick", "--agents", "dslpid", "--quiet"]) == 2
    assert "partial run" in capsys.readouterr().err
    after = sorted((p.name, p.stat().st_mtime_ns) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    assert before == after


def _disk_full(monkeypatch):
    """Every write to a temporary file (``*.tmp``) raises OSError(ENOSPC), as on a full disk."""
    import errno
    import io
    import os

    real = os.fdopen

    class Full(io.RawIOBase):
        def __init__(self, f):
            self.f = f

        def write(self, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def fileno(self):
            return self.f.fileno()

        def close(self):
            self.f.close()
            super().close()

    def fdopen(fd, *args, **kwargs):
        f = real(fd, *args, **kwargs)
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".tmp"):
            return Full(f)
        return f

    monkeypatch.setattr(os, "fdopen", fdopen)


@pytest.mark.parametrize("replay", [True, False])
def test_bench_on_a_full_disk_exits_2_and_leaves_no_temporary_file(
    replay, tmp_path, monkeypatch, capsys
):
    """Fails if a write error (ENOSPC) while bench saves its replay or its results does not end
    the command with exit code 2 and a one-line error naming the file, or leaves a temporary
    file (``*.tmp``) or a results file behind.
    """
    _disk_full(monkeypatch)
    out = tmp_path / "o"
    args = ["bench", "--protocol", str(SMALL), "--out", str(out), "--quiet"]
    assert main(args + ([] if replay else ["--no-replay"])) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err, err
    assert ("dslpid.rrd" if replay else "dslpid.json") in err, err
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert not list(out.rglob("*.json")) and not list(out.rglob("*.rrd"))


# ---------------------------------------------------------------- pages of another kind
@pytest.mark.parametrize("page", ["README.md", "index.html"])
def test_bench_never_replaces_pages_it_did_not_write(tmp_path, capsys, page):
    """Fails if `bench --pages --out DIR` (or a run into DIR) replaces a README.md or
    index.html that crazyland did not render (DIR is not a leaderboard), or refuses without
    naming the file and exit 2, or writes anything into DIR.
    """
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / page).write_text("# my project\n\nHand-written.\n")
    for argv in (["--pages"], ["--quiet", "--no-replay"]):
        code = main(["bench", *argv, "--protocol", str(SMALL), "--out", str(folder)])
        err = capsys.readouterr().err
        assert code == 2 and str(folder / page) in err and "not a leaderboard page" in err, err
        assert sorted(p.name for p in folder.iterdir()) == [page]
        assert (folder / page).read_text() == "# my project\n\nHand-written.\n"


def test_a_board_s_own_pages_are_rebuilt(small_board, small, tmp_path, capsys):
    """Fails if the pages crazyland renders (a new folder's, the small board's, the project's
    committed leaderboard/README.md and index.html) are not recognised as its own, so that
    `bench --pages` would refuse a real board.
    """
    import shutil

    root = Path(render.__file__).resolve().parents[1]
    for name in ("README.md", "index.html"):
        with (root / name).open("rb") as f:
            assert render.rendered(name, f.read(render.SIGNATURE_BYTES).decode()), name
    new = tmp_path / "new"
    assert main(["bench", "--pages", "--protocol", str(SMALL), "--out", str(new)]) == 0
    assert main(["bench", "--pages", "--protocol", str(SMALL), "--out", str(new)]) == 0
    board = tmp_path / "copy"
    shutil.copytree(small_board, board)
    for name in ("README.md", "index.html"):  # the project's pages in place of the small's
        shutil.copy(root / name, board / name)
    Board(board, small).check_pages()
    assert main(["bench", "--pages", "--protocol", str(SMALL), "--out", str(board)]) == 0
    assert (board / "README.md").read_bytes() == (small_board / "README.md").read_bytes()
    assert not render.rendered("README.md", "# crazyland leaderboard: protocol x\n\nmine\n\n")
    assert not render.rendered("index.html", "<!DOCTYPE html>\n<html><title>x</title>")


@pytest.mark.parametrize(
    "text,why",
    [
        ("{}", "no 'protocol' field"),
        ('{"protocol": 3}', "'protocol' is not an object"),
        ('{"protocol": {}}', "no 'protocol.name' string"),
        ("[]", "a JSON list, not an object"),
    ],
)
def test_a_results_file_without_a_protocol_says_what_is_missing(
    small_board, small, tmp_path, text, why
):
    """Fails if a results file without its protocol is listed as a bare KeyError text
    ("unreadable ('protocol')") rather than what it lacks, or breaks the page.
    """
    import shutil

    board_dir = tmp_path / "b"
    shutil.copytree(small_board, board_dir)
    (board_dir / "results" / "empty.json").write_text(text)
    board = Board(board_dir, small)
    board.rebuild()
    readme = (board_dir / "README.md").read_text()
    assert f"- `empty.json`: unreadable ({why})" in readme.split("## Not shown")[1]
    page = (board_dir / "index.html").read_text()
    assert f"empty.json: unreadable ({html.escape(why)})" in page


@pytest.mark.parametrize(
    "drop,why",
    [
        ("agent", "$: 'agent' is a required property"),
        ("episodes", "$: 'episodes' is a required property"),
        ("aggregate", "no 'aggregate'"),
        ("summaries", "no 'summaries'"),
    ],
)
def test_a_broken_results_file_of_the_protocol_is_listed_not_rendered(
    small_board, small, tmp_path, drop, why
):
    """Fails if a results file of the board's own protocol that breaks the schema or lacks a
    field the pages read (dropped here from a real entry) crashes the rebuild (a KeyError in
    the renderer), is shown as an entry, or is listed without the reason.
    """
    import shutil

    board_dir = tmp_path / "b"
    shutil.copytree(small_board, board_dir)
    entry = sorted((board_dir / "results").glob("*.json"))[0]
    doc = json.loads(entry.read_text())
    doc.pop(drop)
    if drop != "agent":
        doc["agent"]["name"] = "broken"
    (board_dir / "results" / "broken.json").write_text(json.dumps(doc))
    board = Board(board_dir, small)
    shown, excluded = board.entries()
    assert ("broken.json", f"not a valid results file ({why})") in excluded
    assert len(shown) == len(list((small_board / "results").glob("*.json")))
    board.rebuild()
    readme = (board_dir / "README.md").read_text()
    assert f"- `broken.json`: not a valid results file ({why})" in readme.split("## Not shown")[1]
