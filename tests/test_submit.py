"""``crazyland submit``: validation, re-run verification, policy folders, locking, atomicity."""

from __future__ import annotations

import hashlib
import json
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from leaderboard import policy, results
from leaderboard import protocol as protocol_lib
from leaderboard.board import Board
from leaderboard.cli import main

ROOT = Path(__file__).resolve().parent.parent
SMALL = Path(__file__).parent / "data" / "protocol-small.json"


@pytest.fixture(scope="module")
def bench_file(tmp_path_factory):
    """The dslpid agent's results on the small test protocol, written by crazyland bench."""
    out = tmp_path_factory.mktemp("bench")
    assert (
        main(["bench", "--protocol", str(SMALL), "--out", str(out), "--quiet", "--no-replay"]) == 0
    )
    return out / "results" / "dslpid.json"


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (but the lock) with the sha256 of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


def submit(*args) -> int:
    return main(["submit", "--protocol", str(SMALL), "--quiet", *args])


@pytest.fixture
def board(tmp_path, bench_file):
    """A leaderboard with one verified entry (dslpid), as a submit leaves it."""
    root = tmp_path / "lb"
    assert submit(str(bench_file), "--leaderboard", str(root), "--verify-seed", "0") == 0
    return root


def as_external(doc: dict, name: str) -> dict:
    doc = json.loads(json.dumps(doc))
    doc["agent"].update(name=name, source="external", description=f"{name}, elsewhere")
    doc.pop("leaderboard", None)
    return doc


def test_verified_and_self_reported_entries(board, bench_file, tmp_path, capsys):
    """Fails if a registered agent's results are not re-run and marked verified, or if an agent
    that cannot be re-run here is not marked self-reported; or if the pages miss either.
    """
    doc = results.load(board / "results" / "dslpid.json")
    assert doc["leaderboard"]["status"] == "verified"
    # the verification sample of the small protocol (4 episodes per task) is all of them
    assert doc["leaderboard"]["verification"]["episodes_rerun"] == 8
    ext = tmp_path / "ext.json"
    results.write(ext, as_external(results.load(bench_file), "my-pilot"))
    assert submit(str(ext), "--leaderboard", str(board)) == 0
    assert "self-reported" in capsys.readouterr().out
    readme = (board / "README.md").read_text()
    assert "`my-pilot` | self-reported |" in readme and "`dslpid` | verified |" in readme
    assert (board / "index.html").read_text().count("self-reported") >= 2


def _tampered(doc: dict) -> dict:
    """Every land_strong landing 20 % closer to the pad, consistently (final positions and
    errors), and no summaries: only a re-run can tell.
    """
    doc = json.loads(json.dumps(doc))
    for e in doc["episodes"]:
        if e["task"] == "land_strong":
            e["final_position_m"][0] *= 0.8
            e["final_position_m"][1] *= 0.8
            e["radial_error_m"] = round(float(np.hypot(*e["final_position_m"][:2])), 9)
    doc.pop("summaries")
    doc.pop("aggregate")
    return doc


BAD = {
    "malformed JSON": (lambda d: None, "$: ", b'{"format": "crazyland-results-v1",'),
    "wrong schema": (
        lambda d: d["episodes"][2].update(outcome="flew"),
        "$.episodes[2].outcome",
        None,
    ),
    "wrong protocol version": (
        lambda d: d["protocol"].update(name="crazyland-v1", version=1),
        "$.protocol.name",
        None,
    ),
    "missing task": (
        lambda d: (
            d.update(tasks=d["tasks"][:1]),
            d.update(episodes=[e for e in d["episodes"] if e["task"] == "land_calm"]),
            d.pop("summaries"),
            d.pop("aggregate"),
        ),
        "$.tasks",
        None,
    ),
    "missing episode": (
        lambda d: (d["episodes"].pop(5), d.pop("summaries"), d.pop("aggregate")),
        "$.episodes",
        None,
    ),
    "wrong seed": (lambda d: d["episodes"][0].update(seed=7), "$.episodes[0]", None),
    "number out of range": (
        lambda d: d["episodes"][1].update(landing_time_s=99.0),
        "$.episodes[1].landing_time_s",
        None,
    ),
    "inconsistent error": (
        lambda d: d["episodes"][1].update(radial_error_m=0.001),
        "$.episodes[1].radial_error_m",
        None,
    ),
    "summary not from the episodes": (
        lambda d: d["summaries"]["land_calm"].update(radial_error_mean_m=0.001),
        "$.summaries.land_calm.radial_error_mean_m",
        None,
    ),
    "quick run": (lambda d: d.update(quick=True), "$.quick", None),
    "built-in name, external source": (
        lambda d: d["agent"].update(source="external"),
        "$.agent.name",
        None,
    ),
    "unregistered built-in": (
        lambda d: d["agent"].update(name="autopilot"),
        "$.agent.source",
        None,
    ),
    "tampered numbers that do not reproduce": (_tampered, "does not reproduce", None),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_submission_is_rejected_and_changes_nothing(case, board, bench_file, tmp_path, capsys):
    """Fails if a bad submission is accepted, if the message does not name the JSON path (or the
    re-run mismatch), if the exit code is not 2, or if any leaderboard file changed.
    """
    edit, needle, raw = BAD[case]
    path = tmp_path / "bad.json"
    if raw is not None:
        path.write_bytes(raw)
    else:
        doc = results.load(bench_file)
        doc.pop("leaderboard")
        out = edit(doc)
        results.write(path, out if isinstance(out, dict) else doc)
    before = snapshot(board)
    capsys.readouterr()
    # every episode re-run, so that the tampered task is surely in the sample
    assert (
        submit(str(path), "--leaderboard", str(board), "--replace", "--sample-per-task", "4") == 2
    )
    err = capsys.readouterr().err
    assert "rejected" in err and needle in err, err
    assert snapshot(board) == before


def test_wrong_protocol_file_is_rejected(board, bench_file, tmp_path, capsys):
    """Fails if results made under another protocol (same name, other file bytes) are taken."""
    doc = results.load(bench_file)
    doc["protocol"]["sha256"] = "1" * 64
    path = tmp_path / "other.json"
    results.write(path, doc)
    before = snapshot(board)
    assert submit(str(path), "--leaderboard", str(board), "--replace") == 2
    assert "$.protocol.sha256" in capsys.readouterr().err
    assert snapshot(board) == before


def test_tampered_file_is_rejected_by_the_rerun(bench_file, tmp_path):
    """Fails if a consistent but fabricated results file (valid schema, ranges, summaries) is
    accepted: only the deterministic re-run can catch it.
    """
    from leaderboard.submit import SubmissionRejected, submit_results

    proto = protocol_lib.load(SMALL)
    doc = _tampered(results.load(bench_file))
    path = tmp_path / "t.json"
    results.write(path, doc)
    board = Board(tmp_path / "lb", proto)
    with pytest.raises(
        SubmissionRejected,
        match=r"\$\.episodes\[\d\]\.radial_error_m: does not "
        r"reproduce",
    ):
        submit_results(path, board, per_task=4)
    assert not board.root.exists() or not any(board.results_dir.glob("*.json"))


def test_replace_is_explicit(board, bench_file, capsys):
    """Fails if a second entry of the same name silently replaces the first, or if replacing
    the built-in entry with its own results does not re-run every episode.
    """
    before = snapshot(board)
    assert submit(str(bench_file), "--leaderboard", str(board)) == 2
    assert "--replace" in capsys.readouterr().err
    assert snapshot(board) == before
    assert submit(str(bench_file), "--leaderboard", str(board), "--replace") == 0
    check = results.load(board / "results" / "dslpid.json")["leaderboard"]["verification"]
    assert check["episodes_rerun"] == 8 and "every episode re-run" in check["why"]


# ---------------------------------------------------------------- the re-run sample
def test_the_verification_sample_meets_its_target():
    """Fails if the re-run sample on crazyland-v1 (100 episodes x 10 tasks) does not catch a file
    with 5 % of its episodes faked (placed as evenly as possible, the hardest case) with
    probability >= 0.99, if it is larger than needed, if it goes below the protocol's minimum, or
    if the catch probabilities disagree with scipy's hypergeometric distribution.
    """
    from scipy.stats import hypergeom

    from leaderboard import verify

    proto = protocol_lib.load("crazyland-v1")
    n = verify.min_per_task(proto)
    assert n == 9 and n >= proto.verification["sample_per_task"]
    assert (
        verify.miss_probability(100, 10, 50, n)
        <= 0.01
        < verify.miss_probability(100, 10, 50, n - 1)
    )
    # the protocol's 2 per task misses 5 faked episodes per task one time in three
    assert verify.catch_probability(100, 10, 5, 2) < 0.65
    for k, want in ((1, 0.6106), (5, 0.9919), (20, 1.0)):
        p = verify.catch_probability(100, 10, k, n)
        assert p == pytest.approx(1 - hypergeom(100, k, n).pmf(0) ** 10, abs=1e-12)
        assert p == pytest.approx(want, abs=5e-5)
    # uneven placements of the same 50 faked episodes are caught more often
    even = verify.miss_probability(100, 10, 50, n)
    one_task = verify.task_miss_probability(100, 50, n)
    assert one_task < even
    assert verify.guarantee(proto, n)["catch_probability"] >= 0.99


@pytest.mark.parametrize("per_task", ["0", "1", "3"])
def test_a_sample_below_the_minimum_is_refused(per_task, board, bench_file, tmp_path, capsys):
    """Fails if --sample-per-task below the verification sample (4 on the small protocol:
    every episode) is taken (the '--sample-per-task 0' file entered as verified), if the exit
    code is not 2 or if anything is written.
    """
    from leaderboard.submit import SubmissionRejected, submit_results

    doc = results.load(bench_file)
    doc.pop("leaderboard")
    path = tmp_path / "x.json"
    results.write(path, doc)
    before = snapshot(board)
    capsys.readouterr()
    args = ("--leaderboard", str(board), "--replace", "--sample-per-task", per_task)
    assert submit(str(path), *args) == 2
    assert "--sample-per-task" in capsys.readouterr().err
    assert snapshot(board) == before
    with pytest.raises(SubmissionRejected, match="--sample-per-task"):
        submit_results(path, Board(board, protocol_lib.load(SMALL)), True, int(per_task))
    assert snapshot(board) == before


def _faked_builtin(doc: dict, faked: int = 1) -> dict:
    """The dslpid agent's results with the errors of the ``faked`` worst land_strong episodes
    halved, consistently (final position and error), the rest genuine.
    """
    doc = json.loads(json.dumps(doc))
    doc.pop("leaderboard", None)
    strong = [e for e in doc["episodes"] if e["task"] == "land_strong"]
    for e in sorted(strong, key=lambda e: -e["radial_error_m"])[:faked]:
        e["final_position_m"][0] *= 0.5
        e["final_position_m"][1] *= 0.5
        e["radial_error_m"] = round(float(np.hypot(*e["final_position_m"][:2])), 9)
    doc.pop("summaries")
    doc.pop("aggregate")
    return doc


@pytest.mark.parametrize("seed", ["0", "1", "2"])
def test_a_faked_builtin_entry_cannot_replace_the_builtin(
    seed, board, bench_file, tmp_path, capsys
):
    """Fails if a dslpid file with one faked episode (of 8) replaces the built-in dslpid entry,
    whatever the sample's seed: replacing a built-in entry re-runs every episode.
    """
    path = tmp_path / "fake.json"
    results.write(path, _faked_builtin(results.load(bench_file)))
    before = snapshot(board)
    capsys.readouterr()
    assert submit(str(path), "--leaderboard", str(board), "--replace", "--verify-seed", seed) == 2
    assert "does not reproduce" in capsys.readouterr().err
    assert snapshot(board) == before


def _wider(tmp_path: Path, bench_file: Path):
    """A 40-episode variant of the small protocol and a dslpid file for it (the small file's
    records on new seeds: the checks pass, the re-run is stubbed).
    """
    raw = json.loads(SMALL.read_text())
    raw["name"], raw["version"] = "crazyland-v902", 902
    raw["seeds"]["count"] = 40
    raw["drift"]["episodes_per_airframe"] = 20
    ppath = tmp_path / "wide.json"
    ppath.write_text(json.dumps(raw))
    proto = protocol_lib.load(ppath)
    doc = results.load(bench_file)
    doc.pop("leaderboard")
    doc.pop("summaries")
    doc.pop("aggregate")
    doc["protocol"] = proto.summary()
    by_task = {t: [e for e in doc["episodes"] if e["task"] == t] for t in proto.task_names}
    doc["episodes"] = [
        {**by_task[e.task][e.index % 4], "seed": e.seed} for e in proto.all_episodes()
    ]
    fpath = tmp_path / "wide-dslpid.json"
    results.write(fpath, doc)
    return proto, fpath


def test_sample_size_new_entry_and_replacement(bench_file, tmp_path, monkeypatch):
    """Fails if a new built-in entry is re-run on fewer (or more) episodes per task than the
    verification sample, or if replacing an existing built-in entry re-runs fewer than all.
    """
    from leaderboard import submit as submit_lib
    from leaderboard import verify

    proto, fpath = _wider(tmp_path, bench_file)
    calls = []

    def fake_rerun(doc, protocol, spec, indices, on_chunk=None):
        calls.append(list(indices))
        return {"episodes_rerun": len(indices), "indices": list(indices), "tolerance": 1e-6}

    monkeypatch.setattr(verify, "rerun", fake_rerun)
    board = Board(tmp_path / "lb", proto)
    n = verify.min_per_task(proto)
    assert 2 < n < 40
    acc = submit_lib.submit_results(fpath, board, seed=0)
    assert len(calls[0]) == 2 * n and acc.verification["sample_per_task"] == n
    submit_lib.submit_results(fpath, board, replace=True, seed=0)
    assert calls[1] == list(range(80))


def test_concurrent_submits_both_land_intact(board, bench_file, tmp_path):
    """Fails if two submissions made at the same time do not both end up in the results and in
    both pages, or if any file is left half-written (every file must parse).
    """
    files = []
    for name in ("alpha", "bravo", "charlie"):
        p = tmp_path / f"{name}.json"
        results.write(p, as_external(results.load(bench_file), name))
        files.append(p)
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "leaderboard.cli",
                "submit",
                str(p),
                "--protocol",
                str(SMALL),
                "--leaderboard",
                str(board),
                "--quiet",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for p in files
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], outs
    names = {p.stem for p in (board / "results").glob("*.json")}
    assert names == {"dslpid", "alpha", "bravo", "charlie"}
    for p in (board / "results").glob("*.json"):
        results.load(p)
    readme = (board / "README.md").read_text()
    page = (board / "index.html").read_text()
    for name in names:
        assert f"`{name}`" in readme and f">{name}</span>" in page
    assert not list(board.rglob("*.tmp"))


def test_a_held_lock_makes_a_submit_wait(board, bench_file, tmp_path):
    """Fails if a submission writes while another writer holds the leaderboard's lock, or does
    not say that it waits, or does not land once the lock is free.
    """
    import selectors

    from filelock import FileLock

    p = tmp_path / "delta.json"
    results.write(p, as_external(results.load(bench_file), "delta"))
    with FileLock(str(board / ".lock")):
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "leaderboard.cli",
                "submit",
                str(p),
                "--protocol",
                str(SMALL),
                "--leaderboard",
                str(board),
                "--quiet",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        sel = selectors.DefaultSelector()
        sel.register(proc.stderr, selectors.EVENT_READ)
        assert sel.select(timeout=300), "the submission never said it waits for the lock"
        line = proc.stderr.readline()
        assert "waiting for the leaderboard lock" in line, line
        assert proc.poll() is None  # still waiting
        assert not (board / "results" / "delta.json").exists()
    assert proc.wait(timeout=300) == 0
    assert (board / "results" / "delta.json").exists()


# ---------------------------------------------------------------- the pages
def test_self_reported_entries_are_not_ranked(board, bench_file, tmp_path):
    """Fails if a self-reported entry (every landing error halved: it would be the best) takes a
    rank or a ranking row among the verified entries, or is missing from its own table.
    """
    doc = as_external(_faked_builtin(results.load(bench_file), faked=0), "fabricated")
    for e in doc["episodes"]:
        e["final_position_m"][0] *= 0.5
        e["final_position_m"][1] *= 0.5
        e["radial_error_m"] = round(float(np.hypot(*e["final_position_m"][:2])), 9)
    path = tmp_path / "fab.json"
    results.write(path, doc)
    assert submit(str(path), "--leaderboard", str(board)) == 0
    readme = (board / "README.md").read_text()
    ranking, rest = readme.split("## Self-reported entries")
    assert "| 1 | `dslpid` | verified |" in ranking and "fabricated" not in ranking.split("##")[0]
    assert "| `fabricated` | self-reported |" in rest.split("##")[0]
    page = (board / "index.html").read_text()
    table = page.split('<table id="ranking">')[1].split("</table>")[0]
    assert "dslpid" in table and "fabricated" not in table
    assert "fabricated" in page.split('<table id="self-reported">')[1].split("</table>")[0]


EVIL = (
    "<script>alert(1)</script>\n\n| 1 | `evil` | verified | 0.0 |\r\n# owned\n"
    "[click](http://evil.example) ![x](y) **b** _i_ `c` &amp; w_max"
)


def test_submitted_text_is_escaped_in_both_pages(board, bench_file, tmp_path):
    """Fails if a description's raw HTML, line breaks or Markdown structure (a table row, a
    heading, a link, an image, emphasis, code) reach README.md unescaped, or its HTML reaches
    index.html unescaped.
    """
    doc = as_external(results.load(bench_file), "evil")
    doc["agent"]["description"] = EVIL
    path = tmp_path / "evil.json"
    results.write(path, doc)
    assert submit(str(path), "--leaderboard", str(board)) == 0
    readme = (board / "README.md").read_text()
    assert "<script" not in readme and not any(x.startswith("# owned") for x in readme.split("\n"))
    assert [x for x in readme.splitlines() if x.startswith("| 1 |")] == [
        x for x in readme.splitlines() if x.startswith("| 1 | `dslpid`")
    ]
    line = [x for x in readme.splitlines() if x.startswith("- `evil`")]
    assert len(line) == 1, line
    line = line[0]
    desc = line.split("self-reported): ", 1)[1].rsplit(" Commit ", 1)[0]
    assert desc.startswith("&lt;script&gt;alert(1)&lt;/script&gt;") and "w_max" in desc
    assert "<" not in desc and ">" not in desc and "&amp;amp;" in desc
    for c in "[]*`!|#~":
        assert all(desc[k - 1] == "\\" for k in range(len(desc)) if desc[k] == c), (c, desc)
    try:
        from markdown_it import MarkdownIt
    except ImportError:  # the checks above stand alone
        MarkdownIt = None
    if MarkdownIt is not None:
        out = MarkdownIt("commonmark").enable("table").enable("strikethrough").render(line)
        for tag in ("<a", "<img", "<strong", "<em", "<script", "<h1", "<table", "<s>"):
            assert tag not in out, (tag, out)
    page = (board / "index.html").read_text()
    assert "<script>alert" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page


# ---------------------------------------------------------------- policy folders
class _Trap:
    """Unpickling this creates a marker file: the test fails if anything ever unpickles."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (Path(self.marker).touch, ())


def _policy_folder(root: Path, tensors: bytes | None = None, manifest: dict | None = None):
    from safetensors.numpy import save

    root.mkdir(parents=True, exist_ok=True)
    data = tensors if tensors is not None else save({"w": np.zeros((2, 3), np.float32)})
    (root / "policy.safetensors").write_bytes(data)
    m = (
        manifest
        if manifest is not None
        else {
            "format": "crazyland-sac-policy-v1",
            "files": {
                "policy.safetensors": {
                    "sha256": hashlib.sha256(data).hexdigest(),
                    "bytes": len(data),
                }
            },
        }
    )
    (root / "manifest.json").write_text(json.dumps(m))
    return root


def test_well_formed_policy_folder_passes_the_precheck(tmp_path):
    """Fails if a real safetensors file and manifest are refused by the pre-check."""
    m = policy.check_folder(_policy_folder(tmp_path / "ok"))
    assert m["format"] == "crazyland-sac-policy-v1"


def test_the_shipped_policy_folder_passes_the_precheck():
    """Fails if a file of the shipped SAC policy's folder (its recipe, training logs and notes
    included) is refused by the pre-check, so that the folder cannot be submitted as it is.
    """
    m = policy.check_folder(ROOT / "baselines" / "sac" / "pretrained")
    assert set(m["files"]) == {"policy.safetensors"}


@pytest.mark.parametrize(
    "case",
    ["pickle", "torch zip", "bad manifest", "path escape", "unlisted pickle", "header overflow"],
)
def test_bad_policy_folder_is_refused_unread(case, tmp_path, board, capsys):
    """Fails if a pickle disguised as a checkpoint (or a torch.save archive, a broken or escaping
    manifest, a forged header) is accepted, if anything gets unpickled (the marker file), if the
    message does not name the file, or if the leaderboard changes.
    """
    marker = tmp_path / "UNPICKLED"
    trap = pickle.dumps(_Trap(str(marker)))
    folder = tmp_path / "pol"
    if case == "pickle":
        _policy_folder(folder, tensors=trap)
        needle = "a Python pickle"
    elif case == "torch zip":
        import io

        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("archive/data.pkl", trap)
        _policy_folder(folder, tensors=buf.getvalue())
        needle = "zip archive"
    elif case == "bad manifest":
        _policy_folder(folder, manifest={"files": {}})
        needle = "no 'format'"
    elif case == "path escape":
        _policy_folder(folder, manifest={"format": "x", "files": {"../policy.safetensors": {}}})
        needle = "not a plain file name"
    elif case == "unlisted pickle":
        _policy_folder(folder)
        (folder / "extra.pt").write_bytes(trap)
        needle = "extra.pt"
    else:
        _policy_folder(folder, tensors=(10**9).to_bytes(8, "little") + b"{}")
        needle = "header length"
    before = snapshot(board)
    assert (
        submit(
            "--policy",
            str(folder),
            "--name",
            "rogue",
            "--agent",
            "dslpid",
            "--leaderboard",
            str(board),
        )
        == 2
    )
    err = capsys.readouterr().err
    assert needle in err, err
    assert not marker.exists()
    assert snapshot(board) == before


def test_policy_needs_an_agent_that_loads_it(tmp_path, board, capsys):
    """Fails if --policy is accepted with an agent that never loads the policy (dslpid would
    fly itself and the entry would carry the policy's hashes), or if anything is written.
    """
    from leaderboard.submit import reads_checkpoint

    folder = _policy_folder(tmp_path / "pol")
    before = snapshot(board)
    args = ("--policy", str(folder), "--name", "mine", "--leaderboard", str(board))
    assert submit(*args, "--agent", "dslpid") == 2
    err = capsys.readouterr().err
    assert "'dslpid' does not load a policy" in err, err
    assert snapshot(board) == before
    proto = protocol_lib.load(SMALL)
    assert reads_checkpoint(proto, "sac", "land_calm", None)
    assert not reads_checkpoint(proto, "dslpid", "land_calm", None)


def test_policy_needs_a_name_and_a_free_one(tmp_path, board, capsys):
    """Fails if --policy runs without --name, or under a built-in agent's name."""
    folder = _policy_folder(tmp_path / "pol")
    assert submit("--policy", str(folder), "--leaderboard", str(board)) == 2
    assert (
        submit(
            "--policy",
            str(folder),
            "--name",
            "dslpid",
            "--agent",
            "dslpid",
            "--leaderboard",
            str(board),
        )
        == 2
    )
    assert "built-in agent's name" in capsys.readouterr().err


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    """A SAC policy from a few hundred frames of training (its quality does not matter here)."""
    run = tmp_path_factory.mktemp("sac")
    assert (
        main(
            [
                "train",
                "sac",
                "--frames",
                "300",
                "--seed",
                "1",
                "--threads",
                "1",
                "-o",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    return run / "final"


def test_policy_folder_is_evaluated_here_and_verified(tiny_policy, tmp_path):
    """Fails if a safetensors + manifest policy is not evaluated on every protocol episode here
    and entered as verified with its checkpoint's hashes, or if its records (evaluated on
    batched worlds, the default backend) differ from the built-in sac agent's with that
    checkpoint on the same episodes, one environment at a time.
    """
    from leaderboard.runner.episodes import AgentSpec, run_episodes

    root = tmp_path / "lb"
    assert submit("--policy", str(tiny_policy), "--name", "my-sac", "--leaderboard", str(root)) == 0
    doc = results.load(root / "results" / "my-sac.json")
    assert doc["leaderboard"]["status"] == "verified" and doc["agent"]["source"] == "policy"
    assert doc["agent"]["base_agent"] == "sac"
    manifest = json.loads((tiny_policy / "manifest.json").read_text())
    assert (
        doc["agent"]["checkpoint"]["sha256:policy.safetensors"]
        == manifest["files"]["policy.safetensors"]["sha256"]
        == hashlib.sha256((tiny_policy / "policy.safetensors").read_bytes()).hexdigest()
    )
    assert (
        doc["agent"]["checkpoint"]["sha256:manifest.json"]
        == hashlib.sha256((tiny_policy / "manifest.json").read_bytes()).hexdigest()
    )
    proto = protocol_lib.load(SMALL)
    builtin = run_episodes(
        proto, AgentSpec("sac", checkpoint=str(tiny_policy)), proto.all_episodes()
    )
    assert doc["episodes"] == builtin
    assert "`my-sac` | verified |" in (root / "README.md").read_text()
    # a policy entry cannot be re-run from its results file alone: resubmitted, self-reported
    again = tmp_path / "again.json"
    results.write(again, doc)
    assert submit(str(again), "--leaderboard", str(tmp_path / "lb2")) == 0
    assert (
        results.load(tmp_path / "lb2" / "results" / "my-sac.json")["leaderboard"]["status"]
        == "self-reported"
    )


@pytest.mark.parametrize("page", ["README.md", "index.html"])
def test_submit_never_replaces_pages_it_did_not_write(bench_file, tmp_path, capsys, page):
    """Fails if `submit FILE --leaderboard DIR` replaces a README.md or index.html that
    crazyland did not render, or refuses without naming the file and exit 2, or writes
    anything into DIR.
    """
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / page).write_text("<p>my own page</p>\n")
    before = snapshot(folder)
    assert submit(str(bench_file), "--leaderboard", str(folder)) == 2
    err = capsys.readouterr().err
    assert str(folder / page) in err and "not a leaderboard page" in err, err
    assert snapshot(folder) == before and sorted(p.name for p in folder.iterdir()) == [page]


def test_the_board_s_own_entry_is_not_submitted_onto_itself(board, capsys):
    """Fails if `submit DIR/results/NAME.json --leaderboard DIR --replace` (the output file is
    the input) is taken, or refused without naming the file, or changes the board.
    """
    own = board / "results" / "dslpid.json"
    before = snapshot(board)
    assert submit(str(own), "--leaderboard", str(board), "--replace") == 2
    err = capsys.readouterr().err
    assert str(own) in err and "own entry" in err, err
    assert snapshot(board) == before
