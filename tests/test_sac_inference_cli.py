"""The SAC inference-cost study's command line (leaderboard.studies.sac_inference): bad input
is refused before any measuring."""

from __future__ import annotations

import pytest

from leaderboard.studies import sac_inference as study


def _bad_manifest(tmp_path):
    folder = tmp_path / "ckpt"
    folder.mkdir()
    (folder / "manifest.json").write_text("{not json")
    return str(folder)


def _a_file(tmp_path):
    (tmp_path / "policy.txt").write_text("weights")
    return str(tmp_path / "policy.txt")


@pytest.mark.parametrize(
    ("make_argv", "field"),
    [
        (lambda t: ["--checkpoint", "/nonexistent/run"], "--checkpoint"),
        (lambda t: ["--checkpoint", _bad_manifest(t)], "--checkpoint"),
        (lambda t: ["--checkpoint", _a_file(t)], "--checkpoint"),
        (lambda t: ["--json", str(t)], "--json"),
        (lambda t: ["--json", str(t / "policy.txt" / "x.json")] if _a_file(t) else [], "--json"),
        (lambda t: ["--json", "/proc/x.json"], "--json"),
        (lambda t: ["--batch", "0"], "--batch"),
        (lambda t: ["--batch", "-1"], "--batch"),
        (lambda t: ["--batch", "100000000"], "--batch"),
    ],
)
def test_bad_input_is_refused_before_measuring(tmp_path, capsys, monkeypatch, make_argv, field):
    """Fails if a missing checkpoint, a folder with a broken manifest, a file in place of the
    checkpoint folder, a --json path that is a folder, lies under a file or in /proc, or a
    batch below 1 or above MAX_BATCH (whose memory would not fit) reaches the measuring, or is
    refused with anything but exit code 2 and a message naming the option."""

    def measured(*a, **k):
        raise AssertionError("measure() ran on bad input")

    monkeypatch.setattr(study, "measure", measured)
    with pytest.raises(SystemExit) as e:
        study.main(make_argv(tmp_path))
    assert e.value.code == 2
    assert field in capsys.readouterr().err


def test_good_input_reaches_the_measuring(tmp_path, monkeypatch):
    """Fails if the up-front checks refuse the shipped policy, the largest batch or a writable
    --json file, or if the figures are not written to --json."""
    import json

    from baselines.sac import PRETRAINED

    got = {}

    def measured(checkpoint, batch):
        got.update(checkpoint=checkpoint, batch=batch)
        return {"batch": batch}

    monkeypatch.setattr(study, "measure", measured)
    out = tmp_path / "r.json"
    argv = ["--checkpoint", str(PRETRAINED), "--batch", str(study.MAX_BATCH), "--json", str(out)]
    assert study.main(argv) == 0
    assert got == {"checkpoint": str(PRETRAINED), "batch": study.MAX_BATCH}
    assert json.loads(out.read_text()) == {"batch": study.MAX_BATCH}
