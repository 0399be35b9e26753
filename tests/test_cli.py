"""The crazyland CLI: outputs, determinism, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from leaderboard.cli import main


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "leaderboard.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_list_json(capsys):
    """Fails if the catalogue misses a task, its w_max or version, or an agent."""
    assert main(["list", "--json"]) == 0
    cat = json.loads(capsys.readouterr().out)
    tasks = {t["task"]: t for t in cat["tasks"]}
    assert tasks["land_extreme"]["w_max_per_s"] == 2.0
    assert tasks["land_calm"]["version"] == "land_calm-v1"
    assert "dslpid" in {a["agent"] for a in cat["agents"]}


def test_eval_json_is_complete_and_byte_identical(tmp_path, capsys):
    """Fails if the eval JSON lacks a summary field or per-episode records, or if the same
    arguments give different bytes."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = [
        "eval",
        "--agent",
        "dslpid",
        "--task",
        "land_moderate",
        "--episodes",
        "3",
        "--seed",
        "7",
        "--quiet",
    ]
    assert main([*args, "--json", str(a)]) == 0
    assert main([*args, "--json", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    r = json.loads(a.read_text())
    for k in (
        "radial_error_mean_m",
        "radial_error_median_m",
        "success_rate",
        "landing_time_mean_s",
        "episodes",
    ):
        assert k in r["summary"]
    assert [e["seed"] for e in r["records"]] == [7, 8, 9]
    assert {
        "outcome",
        "radial_error_m",
        "landing_time_s",
        "touchdown_speed_m_s",
        "max_tilt_rad",
        "energy_j",
    } <= set(r["records"][0])
    assert r["task"]["version"] == "land_moderate-v1" and r["params"]["name"] == "cf2x_pybullet"
    out = capsys.readouterr().out
    assert "radial error mean" in out


@pytest.mark.parametrize(
    "args,needle",
    [
        (["eval", "--agent", "dslpid", "--task", "land_windy"], "unknown task 'land_windy'"),
        (["eval", "--agent", "pilot", "--task", "land_calm"], "unknown agent 'pilot'"),
        (
            ["eval", "--agent", "dslpid", "--task", "land_calm", "--episodes", "-3"],
            "must be at least 1",
        ),
        (
            ["eval", "--agent", "dslpid", "--task", "land_calm", "--params", "nope"],
            "unknown parameter set 'nope'",
        ),
        (
            [
                "eval",
                "--agent",
                "dslpid",
                "--task",
                "land_calm",
                "--backend",
                "local",
                "--worlds",
                "3",
            ],
            "--worlds applies to --backend vector or ray",
        ),
        (
            ["bench", "--quick", "--address", "head:6379", "--out", "unused-bench-dir"],
            "--address applies to --backend ray",
        ),
        (
            ["eval", "--agent", "dslpid", "--task", "land_calm", "--backend", "mpi"],
            "invalid choice: 'mpi'",
        ),
    ],
)
def test_bad_input_one_line_exit_2(args, needle):
    """Fails if bad input gives a traceback, a zero exit, or a message that does not say what
    is wrong."""
    r = run_cli(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_malformed_parameter_file_names_field_and_file(tmp_path):
    """Fails if a malformed parameter file is not reported with its field and its path."""
    from suite.params import PARAMS_DIR

    text = (PARAMS_DIR / "cf2x_pybullet.toml").read_text()
    bad = tmp_path / "broken.toml"
    bad.write_text(
        text.replace('name = "cf2x_pybullet"', 'name = "broken"').replace(
            "mass_kg = 0.027", "mass_kg = -1"
        )
    )
    r = run_cli(
        "eval", "--agent", "dslpid", "--task", "land_calm", "--episodes", "1", "--params", str(bad)
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "body.mass_kg" in r.stderr and str(bad) in r.stderr
    r = run_cli("model", "--params", str(bad))
    assert r.returncode == 2 and "body.mass_kg" in r.stderr


def test_perf_quick_reports_every_figure(tmp_path):
    """Fails if crazyland perf omits a figure the issue names (no thresholds: timings are not
    tested)."""
    out = tmp_path / "perf.json"
    assert main(["perf", "--quick", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    for k in (
        "bare_steps_per_s",
        "full_steps_per_s",
        "full_to_bare",
        "env_steps_per_s",
        "realtime_factor",
        "hover_rms_error_m",
        "hover_thrust_to_weight",
        "batch_bare_steps_per_s",
        "batch_full_steps_per_s",
        "batch_full_to_bare",
    ):
        assert r[k] > 0
    assert r["batch_worlds"] >= 1 and r["batch_threads"] >= 1
