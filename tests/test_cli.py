"""The crazyland CLI: outputs, determinism, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from leaderboard.cli import command_modules, main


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
    arguments give different bytes.
    """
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
    is wrong.
    """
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


def test_model_exports_model_2_and_refuses_its_missing_variants(tmp_path):
    """Fails if `crazyland model --model-version 2` does not write a model 2 MJCF that loads
    (rotor actuators on a joint transmission, the plugin's rotor wrench on), or if a variant
    model 2 does not have is not a one-line error with exit code 2 before anything is written.
    """
    import mujoco

    import suite  # noqa: F401 - registers the plugin the exported model needs

    out = tmp_path / "m2.xml"
    assert main(["model", "--model-version", "2", "-o", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert list(m.actuator_trntype) == [mujoco.mjtTrn.mjTRN_JOINT] * 4
    assert "rotor_wrench" in out.read_text()
    bad = tmp_path / "bare2.xml"
    r = run_cli("model", "--model-version", "2", "--variant", "bare", "-o", str(bad))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--variant bare" in r.stderr and not bad.exists()


def test_perf_quick_reports_every_figure(tmp_path):
    """Fails if crazyland perf omits a figure the issue names (no thresholds: timings are not
    tested).
    """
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


# ---- early, clean errors ----------------------------------------------------------------------


def _free_port() -> int:
    """A loopback TCP port with nothing listening (bound, read and closed again)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _no_work(monkeypatch, target: str) -> None:
    """Makes ``target`` (module:attribute, the command's long work) fail the test if called."""
    import importlib

    mod, attr = target.split(":")
    obj = importlib.import_module(mod)
    *path, last = attr.split(".")
    for p in path:
        obj = getattr(obj, p)

    def started(*a, **k):
        raise AssertionError(f"{target} ran: the error was not found before the work")

    original = getattr(obj, last)
    monkeypatch.setattr(obj, last, started)
    # a command module that imported the function by name holds it too: replace it there
    for name in command_modules():
        cmd = importlib.import_module(f"leaderboard.cli.{name}")
        for key, value in list(vars(cmd).items()):
            if value is original:
                monkeypatch.setattr(cmd, key, started)


def _one_line_exit_2(capsys, argv, *needles) -> str:
    """Runs ``crazyland ARGV`` in this process; returns stderr after checking that it is one
    ``crazyland: error:`` line naming every needle, with exit code 2.
    """
    try:
        code = main(argv)
    except SystemExit as e:  # argparse
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("crazyland: error:"), err
    for n in needles:
        assert n in lines[0], (n, err)
    return err


EVAL = ["eval", "--agent", "dslpid", "--task", "land_calm", "--quiet"]


@pytest.mark.parametrize(
    "argv,needles",
    [
        ([*EVAL, "--episodes", "1000000000"], ["--episodes", "at most 1000000"]),
        ([*EVAL, "--seed", "4294967296"], ["--seed", "at most 4294967295"]),
        ([*EVAL, "--episodes", "2", "--seed", "4294967295"], ["4294967296", "2^32 - 1"]),
        ([*EVAL, "--airframe", str(2**40)], ["--airframe", "at most 4294967295"]),
        (
            ["fly", "--agent", "dslpid", "--task", "land_calm", "--log", "d", "--episodes", "9"]
            + ["--seed", "4294967290"],
            ["4294967298", "--seed at most 4294967287"],
        ),
        (["calibrate", "--airframe", "1", "--flights", "1000000000", "-o", "m.json"], ["10000"]),
        (["perf", "--batch-worlds", "100000000"], ["--batch-worlds", "at most 65536"]),
        ([*EVAL, "--workers", "100000000"], ["--workers", "at most 4096"]),
    ],
)
def test_counts_and_seed_ranges_are_checked_up_front(capsys, monkeypatch, argv, needles):
    """Fails if a count or a seed range past its limit (--episodes 1000000000 built the whole
    seed list, 5 GB; seeds past 2^32 failed after the run with exit 1) starts the work or is
    not refused on one line with exit 2 naming the limit.
    """
    for target in (
        "leaderboard.runner.evaluate:evaluate_named",
        "suite.flightlog.simulated:fly",
        "baselines.error_model.protocol:calibration_flights",
        "leaderboard.perf:run",
    ):
        _no_work(monkeypatch, target)
    _one_line_exit_2(capsys, argv, *needles)


WORK = {
    "eval": "leaderboard.runner.evaluate:evaluate_named",
    "model": "suite.model:resolved_xml",
    "fly": "suite.flightlog.simulated:fly",
    "replay": "leaderboard.replay:record_episode",
    "calibrate": "baselines.error_model.protocol:calibration_flights",
    "perf": "leaderboard.perf:run",
    "train": "baselines.sac.sac:train",
    "intrinsic": "leaderboard.studies.intrinsic:Study.run",
    "submit": "leaderboard.submit:submit_results",
    "sysid": "suite.sysid:identify",
    "bench": "leaderboard.runner.episodes:run_episodes",
}


@pytest.mark.parametrize(
    "argv,out",
    [
        ([*EVAL, "--json", "{blocker}/r.json"], "{blocker}/r.json"),
        (["model", "-o", "{blocker}/m.xml"], "{blocker}/m.xml"),
        (["fly", "--agent", "dslpid", "--task", "land_calm", "--log", "{blocker}/a.csv"], None),
        (
            ["fly", "--agent", "dslpid", "--task", "land_calm", "--log", "{blocker}", "--episodes"],
            2,
        ),
        (["replay", "--agent", "dslpid", "--task", "land_calm", "--seed", "0"], "{blocker}/r.rrd"),
        (["calibrate", "--airframe", "1", "--quiet", "-o", "{blocker}/m.json"], None),
        (["perf", "--quick", "--json", "{blocker}/p.json"], None),
        (["perf", "--scaling", "--quick", "--plot", "{blocker}/p.svg"], None),
        (["train", "sac", "--episodes", "1", "--quiet", "-o", "{blocker}/run"], None),
        (["train", "sac", "--episodes", "1", "--quiet", "-o", "{blocker}"], None),
        (["intrinsic", "--quick", "--quiet", "--json", "{blocker}/i.json"], None),
        (["intrinsic", "--quick", "--quiet", "--json", "i.json", "--out", "{blocker}/d"], None),
        (["submit", "results.json", "--leaderboard", "{blocker}/board"], None),
        (["sysid", "logs", "--json", "{blocker}/s.json"], None),
        (["sysid", "logs", "--report", "{blocker}/report"], None),
        (["bench", "--quick", "--no-replay", "--out", "{blocker}/out"], None),
    ],
)
def test_an_unwritable_output_is_refused_before_the_work(tmp_path, capsys, monkeypatch, argv, out):
    """Fails if an output that cannot be written (here: under a plain file, so it would be
    'internal error: FileExistsError' after the whole run, exit 1) is not refused before the
    work with exit 2 and its path, or if the file in the way is touched.
    """
    blocker = tmp_path / "blocker"
    blocker.write_text("keep\n")
    argv = [a.replace("{blocker}", str(blocker)) for a in argv]
    if argv[0] == "replay":
        argv += ["-o", out.replace("{blocker}", str(blocker))]
    elif argv[-1] == "--episodes":
        argv.append(str(out))
    monkeypatch.chdir(tmp_path)
    _no_work(monkeypatch, WORK[argv[0]])
    path = next(a for a in argv if str(blocker) in a)
    _one_line_exit_2(capsys, argv, path, "cannot write")
    assert blocker.read_text() == "keep\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


def test_unreachable_ray_address_is_an_error_within_seconds(capsys, monkeypatch):
    """Fails if --backend ray --address with nothing listening (a loopback port) is not a
    one-line exit 2 naming the address before the work (ray.init retried it for over a
    minute).
    """
    address = f"127.0.0.1:{_free_port()}"
    _no_work(monkeypatch, WORK["eval"])
    _one_line_exit_2(
        capsys, [*EVAL, "--backend", "ray", "--address", address], address, "cannot connect"
    )
    _one_line_exit_2(capsys, [*EVAL, "--backend", "ray", "--address", "head"], "HOST:PORT")


@pytest.mark.parametrize(
    "argv",
    [
        [*EVAL, "--params", "{p}"],
        ["model", "--params", "{p}"],
        ["fly", "--agent", "dslpid", "--task", "land_calm", "--log", "a.csv", "--params", "{p}"],
        ["perf", "--quick", "--params", "{p}"],
    ],
)
@pytest.mark.parametrize(
    "old,new,needle",
    [
        ("mass_kg = 0.027", "mass_kg = 1e300", "body.mass_kg': must be <= 10.0"),
        (
            "inertia_kg_m2 = [1.4e-5, 1.4e-5, 2.17e-5]",
            "inertia_kg_m2 = [1e-20, 1e-20, 1e-20]",
            "body.inertia_kg_m2': must be >= 1e-08",
        ),
    ],
)
def test_implausible_parameters_are_the_same_error_on_every_command(
    tmp_path, capsys, monkeypatch, argv, old, new, needle
):
    """Fails if an implausible parameter set (a mass of 1e300 kg, accepted before; an inertia
    MuJoCo refuses, 'internal error' exit 1 on model) is not refused with the field and the
    bound, exit 2, by every command that takes --params.
    """
    from suite.params import PARAMS_DIR

    text = (PARAMS_DIR / "cf2x_pybullet.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('name = "cf2x_pybullet"', 'name = "bad"').replace(old, new))
    monkeypatch.chdir(tmp_path)
    _no_work(monkeypatch, WORK[argv[0]])
    _one_line_exit_2(capsys, [a.replace("{p}", str(bad)) for a in argv], needle, str(bad))


def test_deeply_nested_json_is_an_input_error(tmp_path, capsys, monkeypatch):
    """Fails if a JSON input nested deeper than Python's recursion limit (an error model, a
    results file) is an 'internal error: RecursionError' (exit 1) rather than one line with
    exit 2 that names the file.
    """
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    _no_work(monkeypatch, WORK["eval"])
    argv = ["eval", "--agent", "dslpid+corr", "--task", "land_calm", "--correction", str(deep)]
    _one_line_exit_2(capsys, argv, str(deep))
    _one_line_exit_2(capsys, ["submit", str(deep), "--leaderboard", str(tmp_path / "b")], str(deep))


def test_a_closed_pipe_exits_quietly():
    """Fails if `crazyland list --json` into a pipe whose reader has gone prints a traceback or
    an internal error (BrokenPipeError) instead of ending quietly with 141 (128 + SIGPIPE).
    """
    p = subprocess.Popen(
        [sys.executable, "-m", "leaderboard.cli", "list", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    p.stdout.close()  # the reader goes before the first write (start-up takes a second)
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141 and err == "", err


def test_train_into_an_existing_file_is_refused(tmp_path, capsys, monkeypatch):
    """Fails if `train -o FILE` is an 'internal error: FileExistsError' after the set-up, or if
    the file is changed.
    """
    f = tmp_path / "notes.txt"
    f.write_text("keep\n")
    _no_work(monkeypatch, WORK["train"])
    _one_line_exit_2(capsys, ["train", "sac", "-o", str(f)], str(f), "not a folder")
    assert f.read_text() == "keep\n"


@pytest.mark.parametrize(
    "argv,needle",
    [
        ([*EVAL, "--correction", "m.json"], "--correction applies to the +corr agents"),
        ([*EVAL, "--checkpoint", "ckpt"], "--checkpoint applies to the learned agents"),
        (
            [*EVAL[:2], "dslpid+corr", *EVAL[3:], "--checkpoint", "ckpt"],
            "--checkpoint applies to the learned agents",
        ),
        (
            ["replay", "--agent", "dslpid", "--task", "land_calm", "--seed", "0", "-o", "r.rrd"]
            + ["--correction", "m.json"],
            "--correction applies",
        ),
        (["perf", "--quick", "--plot", "p.svg"], "--plot applies to --scaling"),
    ],
)
def test_an_option_the_agent_ignores_is_refused(tmp_path, capsys, monkeypatch, argv, needle):
    """Fails if an option the agent would silently drop (--correction on dslpid, --checkpoint
    on a non-learned agent, --plot without --scaling) is accepted.
    """
    monkeypatch.chdir(tmp_path)
    for w in ("eval", "replay", "perf"):
        _no_work(monkeypatch, WORK[w])
    _one_line_exit_2(capsys, argv, needle)


def test_options_an_agent_uses_are_accepted():
    """Fails if the option check refuses what an agent does read."""
    from leaderboard.cli.common import check_agent_options

    check_agent_options("sac", checkpoint="ckpt")
    check_agent_options("sac+corr", checkpoint="ckpt", correction="m.json")
    check_agent_options("dslpid+corr", correction="m.json")


def test_version(capsys):
    """Fails if `crazyland --version` is not the installed package's version."""
    from importlib.metadata import version

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"crazyland {version('crazyland')}"


def test_calibrate_progress_names_the_seed_as_a_seed(tmp_path, capsys):
    """Fails if the calibration progress bar shows a flight's seed as if it were a count
    ('landed 1000000029').
    """
    out = tmp_path / "m.json"
    assert (
        main(
            ["calibrate", "--airframe", "1", "--flights", "1", "--model", "body3"]
            + [
                "-o",
                str(out),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "seed 1000000000" in err and "landed 1000000000" not in err, err


def test_eval_parses_the_parameter_set_once(monkeypatch, capsys):
    """Fails if one `crazyland eval --params` parses and checks the set more than once (it was
    three times: the CLI's check, the worker's environment, the result's environment).
    """
    from suite import params as params_lib

    monkeypatch.setattr(params_lib, "_LOADED", {}, raising=False)
    calls = []
    real = params_lib.from_dict
    monkeypatch.setattr(params_lib, "from_dict", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main([*EVAL, "--episodes", "1", "--params", "cf2x_pybullet"]) == 0
    assert len(calls) == 1


@pytest.mark.parametrize("command", ["eval", "fly"])
def test_the_agent_gets_the_task_s_parameter_set(command, monkeypatch, tmp_path):
    """Fails if ``crazyland eval`` or ``fly`` with ``--params`` builds the agent without the
    task's configuration (``AgentContext.landing``): ``pd_dob`` would then estimate the
    disturbance with the default set's hover rotor speed.
    """
    import baselines
    from leaderboard.cli import eval_cmd, fly_cmd

    seen = []
    real = baselines.make_agent

    def spy(name, context=None):
        seen.append(context)
        return real(name, context)

    class Stop(Exception):
        pass

    def stop(*args, **kwargs):
        raise Stop

    monkeypatch.setattr(baselines, "make_agent", spy)
    monkeypatch.setattr(eval_cmd, "evaluate_named", stop)
    monkeypatch.setattr(fly_cmd.simulated, "fly", stop)
    argv = [command, "--agent", "pd_dob", "--task", "land_calm", "--params", "nanobench-fitted"]
    if command == "fly":
        argv += ["--log", str(tmp_path / "f.csv")]
    main(argv)
    assert seen and all(c.landing.params == "nanobench-fitted" for c in seen)


# ---------------------------------------------------------------- an output that is an input
NANOBENCH = Path(__file__).resolve().parent.parent / "assets" / "data" / "nanobench"
SET = (
    Path(__file__).resolve().parent.parent
    / "assets"
    / "crazyflie"
    / "params"
    / "cf2x_pybullet.toml"
)


def _logs(tmp_path: Path, n: int = 3) -> Path:
    """A folder with ``n`` of the shipped NanoBench flights (copies)."""
    import shutil

    logs = tmp_path / "logs"
    logs.mkdir()
    for f in sorted(NANOBENCH.glob("*.parquet"))[:n]:
        shutil.copy(f, logs / f.name)
    return logs


SAME_PATH = [
    (["model", "--params", "{x}", "-o", "{x}"], "x.toml", "model", ["-o", "--params"]),
    (["model", "--params", "{x}", "-o", "{link}"], "x.toml", "model", ["-o", "--params"]),
    (
        ["eval", "--agent", "dslpid+corr", "--task", "land_calm", "--correction", "{x}"]
        + ["--json", "{x}"],
        "m.json",
        "eval",
        ["--json", "--correction"],
    ),
    (["eval", *EVAL[1:], "--params", "{x}", "--json", "{x}"], "x.toml", "eval", ["--json"]),
    (
        ["replay", "--agent", "dslpid+corr", "--task", "land_calm", "--seed", "0"]
        + ["--correction", "{x}", "-o", "{x}"],
        "m.rrd",
        "replay",
        ["-o", "--correction"],
    ),
    (
        ["fly", "--agent", "dslpid", "--task", "land_calm", "--params", "{x}", "--log", "{x}"],
        "x.toml",
        "fly",
        ["--log", "--params"],
    ),
    (["perf", "--quick", "--params", "{x}", "--json", "{x}"], "x.toml", "perf", ["--json"]),
    (["sysid", "{logs}", "--params", "{x}", "--params-out", "{x}"], "x.toml", "sysid", []),
    (["sysid", "{logs}", "--json", "{log}"], None, "sysid", ["--json", "LOGS"]),
    (["sysid", "{logs}", "--report", "{log}"], None, "sysid", ["--report", "LOGS"]),
    (["sysid", "{log}", "{log2}", "{log3}", "--json", "{log2}"], None, "sysid", ["LOGS"]),
    (["submit", "{x}", "--leaderboard", "{dir}"], "README.md", "submit", ["FILE"]),
    (
        ["intrinsic", "--quick", "--json", "{dir}/i.json", "--real-data", "{dir}"],
        "a.csv",
        "intrinsic",
        ["--real-data"],
    ),
]


@pytest.mark.parametrize("argv,name,command,needles", SAME_PATH)
def test_an_output_that_is_an_input_is_refused(
    tmp_path, capsys, monkeypatch, argv, name, command, needles
):
    """Fails if an output path that names one of the command's input files (the same path, or
    a symbolic link to it) is not refused on one line naming both options, exit 2, before the
    work; or if the input file is changed (model -o X.toml overwrote --params X.toml; eval
    --json M.json the error model; sysid --params-out P.toml the set under test).
    """
    monkeypatch.chdir(tmp_path)
    logs = _logs(tmp_path)
    first, second, third = sorted(logs.iterdir())
    folder = tmp_path / "dir"
    folder.mkdir()
    x = None
    if name is not None:
        x = (folder if command in ("submit", "intrinsic") else tmp_path) / name
        text = SET.read_text().replace('name = "cf2x_pybullet"', f'name = "{x.stem}"')
        x.write_text(text if name.endswith(".toml") else "keep\n")
        (tmp_path / "link").symlink_to(x)
    subs = {
        "{x}": str(x),
        "{link}": str(tmp_path / "link"),
        "{logs}": str(logs),
        "{log}": str(first),
        "{log2}": str(second),
        "{log3}": str(third),
        "{dir}": str(folder),
    }
    argv = [subs.get(a, a) for a in argv]
    argv = [a.replace("{dir}", str(folder)) for a in argv]
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    _no_work(monkeypatch, WORK[command])
    if command == "sysid":
        _no_work(monkeypatch, "suite.sysid.validate:validate")
        _no_work(monkeypatch, "suite.flightlog:load_many")
    err = _one_line_exit_2(capsys, argv, "one path", "overwrite", *needles)
    if command == "sysid" and "--params-out" in argv:
        assert "--params-out" in err and "--params" in err.replace("--params-out", "")
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before


def test_same_file_sees_links_and_other_spellings(tmp_path):
    """Fails if the shared path check misses a hard link, a relative spelling or a symbolic
    link, or calls two different files (or a file and a new path) the same.
    """
    from leaderboard.cli.common import same_file

    a = tmp_path / "a.json"
    a.write_text("{}")
    (tmp_path / "hard.json").hardlink_to(a)
    (tmp_path / "soft.json").symlink_to(a)
    (tmp_path / "b.json").write_text("{}")
    assert same_file(a, tmp_path / "hard.json")
    assert same_file(a, tmp_path / "soft.json")
    assert same_file(a, tmp_path / "sub" / ".." / "a.json")
    assert not same_file(a, tmp_path / "b.json")
    assert not same_file(a, tmp_path / "new.json")
    assert same_file(tmp_path / "new.json", tmp_path / "." / "new.json")


# ---------------------------------------------------------------- options a run ignores
SYSID = ["sysid", "{logs}", "--quiet"]


@pytest.mark.parametrize(
    "argv,needles",
    [
        ([*SYSID, "--window", "inf"], ["--window", "finite"]),
        ([*SYSID, "--horizon", "inf"], ["--horizon", "finite"]),
        ([*SYSID, "--window", "1e300"], ["--window", "at most 3600"]),
        ([*SYSID, "--horizon", "nan"], ["--horizon", "finite"]),
        ([*SYSID, "--holdout", "0.3"], ["--holdout", "only with --validate"]),
        ([*SYSID, "--name", "mine"], ["--name", "only with --params-out or --report"]),
        (["sysid", "{log}", "--quiet"], ["LOGS", "at least 2 flights", "{log}"]),
        (["sysid", "{log}", "{log}x", "--quiet"], ["LOGS", "{log}x"]),
        (["sysid", "{log}", "{log2}", "--validate"], ["LOGS", "at least 3 flights"]),
    ],
)
def test_sysid_refuses_what_it_cannot_use_before_the_work(
    tmp_path, capsys, monkeypatch, argv, needles
):
    """Fails if sysid takes an infinite or huge --window / --horizon (OverflowError, exit 1,
    after the logs were read), ignores --holdout without --validate or --name without an
    output that it names, or reports too few flights without naming LOGS and the file.
    """
    logs = _logs(tmp_path)
    first, second, _ = sorted(logs.iterdir())
    subs = {"{logs}": str(logs), "{log}": str(first), "{log2}": str(second)}
    argv = [subs.get(a, a.replace("{log}", str(first))) for a in argv]
    needles = [subs.get(n, n.replace("{log}", str(first))) for n in needles]
    for target in (WORK["sysid"], "suite.sysid.validate:validate", "suite.flightlog:load_many"):
        _no_work(monkeypatch, target)
    _one_line_exit_2(capsys, argv, *needles)


@pytest.mark.parametrize(
    "argv,needles",
    [
        (["perf", "--scaling", "--quick", "--steps", "5"], ["--steps", "--scaling"]),
        (
            ["perf", "--scaling", "--quick", "--steps", "5", "--repeats", "3"]
            + ["--batch-worlds", "8"],
            ["--steps, --repeats, --batch-worlds", "not used by --scaling"],
        ),
        (["perf", "--scaling", "--batch-worlds", "8"], ["--batch-worlds"]),
        (["perf", "--quick", "--steps", "5"], ["--steps", "--quick"]),
        (["perf", "--quick", "--repeats", "3"], ["--repeats", "--quick"]),
        (["perf", "--quick", "--batch-worlds", "128"], ["--batch-worlds 128", "at most 64"]),
    ],
)
def test_perf_refuses_options_its_mode_does_not_use(capsys, monkeypatch, argv, needles):
    """Fails if perf silently drops --steps / --repeats / --batch-worlds in a mode that sets
    them itself (--scaling; --quick) and starts measuring, instead of one line naming them.
    """
    _no_work(monkeypatch, "leaderboard.perf:run")
    _no_work(monkeypatch, "leaderboard.perf:scaling")
    _one_line_exit_2(capsys, argv, *needles)


def test_perf_quick_takes_the_worlds_it_is_given(monkeypatch, capsys):
    """Fails if perf --quick --batch-worlds 8 does not measure 8 worlds, or if the defaults
    of a quick and a full run change.
    """
    from leaderboard import perf

    seen = []

    def run(params, **kw):
        seen.append(kw)
        raise KeyboardInterrupt  # stop here: the sizes are what is checked

    monkeypatch.setattr(perf, "run", run)
    for argv in (["--quick", "--batch-worlds", "8"], ["--quick"], []):
        assert main(["perf", *argv]) == 130
    sizes = [(k["steps"], k["repeats"], k["batch_worlds"]) for k in seen]
    assert sizes == [(10_000, 1, 8), (10_000, 1, 64), (100_000, 5, 1024)]


def test_fly_refuses_a_format_its_file_contradicts(tmp_path, capsys, monkeypatch):
    """Fails if fly --format csv --log x.parquet writes Parquet and drops --format silently,
    or if a --format that repeats the file's suffix is refused.
    """
    monkeypatch.chdir(tmp_path)
    _no_work(monkeypatch, WORK["fly"])
    fly = ["fly", "--agent", "dslpid", "--task", "land_calm"]
    _one_line_exit_2(
        capsys, [*fly, "--format", "csv", "--log", "x.parquet"], "--format csv", "x.parquet"
    )
    _one_line_exit_2(capsys, [*fly, "--format", "parquet", "--log", "x.CSV"], "--format parquet")
    assert main([*fly, "--format", "csv", "--log", "x.csv"]) == 1  # the work (stubbed) ran
    assert "ran: the error was not found" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag", ["--agents", "--tasks"])
def test_bench_empty_list_names_its_flag(capsys, monkeypatch, flag):
    """Fails if `bench --agents ,` (or --tasks) says 'an empty list was given' without the
    flag it came from.
    """
    _no_work(monkeypatch, WORK["bench"])
    _one_line_exit_2(
        capsys, ["bench", "--quick", flag, ",", "--out", "unused-dir"], flag, "empty list"
    )


def test_a_stray_argument_points_to_the_command_s_help(capsys):
    """Fails if `crazyland list extra` sends the user to `crazyland --help` (the top level)
    rather than `crazyland list --help`, or is not one line with exit 2.
    """
    _one_line_exit_2(
        capsys, ["list", "extra"], "unrecognized arguments: extra", "crazyland list --help"
    )


# ---------------------------------------------------------------- intrinsic --real-data
@pytest.mark.parametrize("case", ["garbage folder", "bad csv", "json", "one flight"])
def test_intrinsic_checks_real_data_before_the_study(tmp_path, capsys, monkeypatch, case):
    """Fails if a --real-data that cannot be read (a folder without logs, a CSV without the
    schema's columns, a JSON file, one flight: no split) starts the study (it failed after the
    whole run with 'internal error: FlightLogError', exit 1) instead of one line naming
    --real-data and the problem, exit 2.
    """
    import shutil

    if case == "garbage folder":
        data = tmp_path / "junk"
        data.mkdir()
        (data / "notes.txt").write_text("no flights\n")
        needle = "no .parquet or .csv"
    elif case == "bad csv":
        data = tmp_path / "bad.csv"
        data.write_text("a,b\n1,2\n")
        needle = "missing required column"
    elif case == "json":
        data = tmp_path / "flights.json"
        data.write_text('{"t": [0, 1]}')
        needle = ".json"
    else:
        data = tmp_path / "one.parquet"
        shutil.copy(sorted(NANOBENCH.glob("*.parquet"))[0], data)
        needle = "at least 2 landed flights"
    _no_work(monkeypatch, WORK["intrinsic"])
    argv = ["intrinsic", "--quick", "--quiet", "--json", str(tmp_path / "i.json")]
    _one_line_exit_2(capsys, [*argv, "--real-data", str(data)], "--real-data", needle)
    assert not (tmp_path / "i.json").exists()


def test_a_flight_log_error_is_an_input_error(tmp_path, capsys, monkeypatch):
    """Fails if a FlightLogError that reaches the command line (a log that turns bad during a
    study) is 'internal error' with exit 1 rather than its message with exit 2.
    """
    from leaderboard.studies import intrinsic
    from suite.flightlog import FlightLogError

    def bad(self):
        raise FlightLogError("flights/x.csv: column 'px' is not numeric")

    monkeypatch.setattr(intrinsic.Study, "run", bad)
    argv = ["intrinsic", "--quick", "--quiet", "--sections", "rank"]
    _one_line_exit_2(capsys, [*argv, "--json", str(tmp_path / "i.json")], "flights/x.csv")


def test_intrinsic_real_data_needs_its_section(tmp_path, capsys, monkeypatch):
    """Fails if --real-data is accepted (and ignored) when --sections leaves out real."""
    _no_work(monkeypatch, WORK["intrinsic"])
    argv = ["intrinsic", "--quick", "--sections", "rank", "--real-data", str(NANOBENCH)]
    _one_line_exit_2(capsys, [*argv, "--json", str(tmp_path / "i.json")], "--real-data", "real")
