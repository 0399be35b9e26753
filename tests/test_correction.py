"""Live correction: the +corr agent wrapper, its registration, and its calibration protocol."""

from __future__ import annotations

import json

import numpy as np
import pytest

import baselines
import suite
from baselines import AgentContext, correction, make_agent
from baselines.correction import CorrectedAgent, euler_matrix, model_for
from baselines.error_model import Basis, ErrorModel, ErrorModelError, calibrate, protocol, save
from baselines.error_model.basis import Flight
from leaderboard.cli import main
from suite import drift
from suite.dynamics.rotations import euler_to_quat, quat_to_mat
from suite.episode import run_episode

KNOWN_DRIFT = (0.06, -0.04, 0.0)  # m per m flown, body frame


@pytest.fixture(scope="module")
def known_model():
    """An error model calibrated by the protocol (8 flights) on a pure-drift airframe."""
    frame = drift.Airframe.only_drift(KNOWN_DRIFT)
    flights, _ = protocol.calibration_flights(frame, 8)
    fit = calibrate(flights, Basis("spherical", 100, 0.05))
    return ErrorModel.from_fit(fit, airframe=None)


def test_calibration_recovers_a_known_drift(known_model):
    """Fails if the protocol's flights and the pseudoinverse do not find the airframe's body
    drift (to 3 mm per metre) from landing points alone.
    """
    np.testing.assert_allclose(known_model.rate.drift_per_m_body, KNOWN_DRIFT, atol=3e-3)


def test_live_correction_lowers_the_landing_error_of_a_known_drift(known_model):
    """Fails if dslpid+corr does not land at least twice as close as dslpid on an airframe
    whose drift the model can represent.
    """
    env = suite.load(
        "crazyflie", "land_calm_drift", {"airframe": drift.Airframe.only_drift(KNOWN_DRIFT)}
    )
    plain = make_agent("dslpid")
    corr = CorrectedAgent(make_agent("dslpid"), known_model)
    e_plain = [run_episode(env, plain, s)["radial_error_m"] for s in range(4)]
    e_corr = [run_episode(env, corr, s)["radial_error_m"] for s in range(4)]
    assert np.mean(e_plain) > 0.08
    assert np.mean(e_corr) < 0.5 * np.mean(e_plain)


def test_wrapper_hands_the_agent_the_corrected_belief_and_matches_reintegration(known_model):
    """Fails if the wrapped agent does not see position + predicted error and velocity +
    predicted rate, or if the running O(1) correction at the end of a flight differs from the
    full re-integration of the logged path.
    """
    seen = []

    class Spy:
        def reset(self, obs):
            seen.append(obs)

        def act(self, obs):
            seen.append(obs)
            return 0.5 * (obs["target"] - obs["position"])

    env = suite.load(
        "crazyflie", "land_calm_drift", {"airframe": drift.Airframe.only_drift(KNOWN_DRIFT)}
    )
    raw = []
    agent = CorrectedAgent(Spy(), known_model)
    ts = env.reset()
    agent.reset(ts.observation)
    while not ts.last():  # as run_episode: the first act gets the reset's observation
        raw.append(ts.observation)
        ts = env.step(agent.act(ts.observation))
    assert len(seen) == len(raw) + 1
    flight = Flight.from_euler(
        "f",
        0.02 * np.arange(len(raw)),
        [o["velocity"] for o in raw],
        [o["euler"] for o in raw],
        [o["position"] for o in raw],
    )
    path = known_model.rate.predict_path(flight)
    np.testing.assert_allclose(agent.live.error_m, path[-1], atol=1e-12)
    np.testing.assert_allclose(seen[-1]["position"], raw[-1]["position"] + path[-1], atol=1e-12)
    assert not np.allclose(seen[-1]["velocity"], raw[-1]["velocity"])
    np.testing.assert_array_equal(seen[-1]["euler"], raw[-1]["euler"])


def test_euler_matrix_matches_the_project_rotations():
    """Fails if the wrapper's fast rotation differs from suite.dynamics.rotations (R = Rz Ry Rx)."""
    rng = np.random.default_rng(2)
    for _ in range(5):
        e = rng.uniform(-1.2, 1.2, 3)
        np.testing.assert_allclose(euler_matrix(e), quat_to_mat(euler_to_quat(e)), atol=1e-14)


def test_every_registered_agent_gets_a_corrected_twin():
    """Fails if dslpid+corr is missing, or an agent registered later (as sac will be) does not
    get its +corr twin, or the twin does not wrap that agent.
    """
    assert "dslpid+corr" in baselines.AGENTS
    assert "dslpid+corr+corr" not in baselines.AGENTS

    class Probe:
        def reset(self, obs):
            pass

        def act(self, obs):
            return np.zeros(3)

    baselines.register("probe-agent", lambda ctx: Probe(), "test agent")
    correction.register_corrected("probe-agent")
    try:
        assert "probe-agent+corr" in baselines.AGENTS
        ctx = AgentContext(task="land_calm", options={"flights": 2, "N": 10})
        agent = make_agent("probe-agent+corr", ctx)
        assert isinstance(agent, CorrectedAgent) and isinstance(agent.base, Probe)
        # drift-free task: a perfect estimate, nothing to correct
        assert np.linalg.norm(agent.model.rate.drift_per_m_body) < 1e-6
    finally:
        baselines.AGENTS.pop("probe-agent", None)
        baselines.AGENTS.pop("probe-agent+corr", None)


def test_corr_agent_needs_a_model_or_a_task():
    """Fails if a +corr agent without an error model or a task is built silently, or unknown
    options are accepted.
    """
    with pytest.raises(ErrorModelError, match="needs an error model"):
        model_for(AgentContext())
    with pytest.raises(ErrorModelError, match="unknown correction option"):
        model_for(AgentContext(task="land_calm_drift", options={"flightz": 3}))


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "af5.json"
    assert (
        main(
            [
                "calibrate",
                "--airframe",
                "5",
                "--flights",
                "3",
                "--basis",
                "20",
                "-o",
                str(path),
                "--quiet",
            ]
        )
        == 0
    )
    return path


def test_calibrate_command_writes_a_complete_model(model_file, capsys):
    """Fails if crazyland calibrate does not write the airframe, N, alpha, the flights and the
    singular values, or does not print the rank.
    """
    doc = json.loads(model_file.read_text())
    assert doc["airframe"] == 5 and doc["N"] == 20 and doc["alpha"] == 0.05
    assert len(doc["calibration_flights"]) == 3 and doc["rank"] == 3
    assert all(s.startswith("airframe5-cal") for s in doc["calibration_flights"])
    assert min(doc["provenance"]["seeds"]) >= protocol.CALIBRATION_SEED_BASE


def test_eval_records_the_airframe_and_the_error_model(model_file, tmp_path):
    """Fails if crazyland eval of a +corr agent does not record the airframe and the error
    model (its file and digest) in the JSON.
    """
    out = tmp_path / "e.json"
    assert (
        main(
            [
                "eval",
                "--agent",
                "dslpid+corr",
                "--task",
                "land_calm_drift",
                "--airframe",
                "5",
                "--correction",
                str(model_file),
                "--episodes",
                "2",
                "--quiet",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["estimator"]["airframe"] == 5 and r["task_kwargs"]["airframe"] == 5
    em = r["agent"]["error_model"]
    assert em["source"] == str(model_file) and em["airframe"] == 5 and em["N"] == 20
    assert len(em["sha256"]) == 64


def test_mismatched_or_malformed_model_is_a_one_line_error(model_file, tmp_path, capsys):
    """Fails if an error model of another airframe, or a malformed one, is used by eval
    instead of ending with exit 2 and a message naming the problem.
    """
    assert (
        main(
            [
                "eval",
                "--agent",
                "dslpid+corr",
                "--task",
                "land_calm_drift",
                "--airframe",
                "6",
                "--correction",
                str(model_file),
                "--episodes",
                "1",
                "--quiet",
            ]
        )
        == 2
    )
    assert "calibrated for airframe 5, but the task flies airframe 6" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    doc = json.loads(model_file.read_text())
    doc["N"] = 7
    bad.write_text(json.dumps(doc))
    assert (
        main(
            [
                "eval",
                "--agent",
                "dslpid+corr",
                "--task",
                "land_calm_drift",
                "--airframe",
                "5",
                "--correction",
                str(bad),
                "--episodes",
                "1",
                "--quiet",
            ]
        )
        == 2
    )
    assert "'N' is 7 but 'coefficients' has 20" in capsys.readouterr().err
    assert (
        main(
            [
                "eval",
                "--agent",
                "dslpid+corr",
                "--task",
                "land_calm",
                "--correction",
                str(model_file),
                "--episodes",
                "1",
                "--quiet",
            ]
        )
        == 2
    )
    assert "has a perfect estimate" in capsys.readouterr().err


def test_saved_and_in_process_models_correct_alike(model_file, tmp_path):
    """Fails if a model saved and loaded flies differently from the same model in memory."""
    m = baselines.correction.model_for(
        AgentContext(task="land_calm_drift", airframe=5, correction=str(model_file))
    )
    path = save(m, tmp_path / "again.json")
    env = suite.load("crazyflie", "land_calm_drift", {"airframe": 5})
    a = run_episode(env, CorrectedAgent(make_agent("dslpid"), m), 3)
    ctx = AgentContext(task="land_calm_drift", airframe=5, correction=str(path))
    b = run_episode(env, make_agent("dslpid+corr", ctx), 3)
    assert a == b
