"""``pd_dob``: pd's law plus the feed-forward of the onboard disturbance estimate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from records import assert_reproduces

import baselines
from baselines import pd, pd_dob
from baselines.features import disturbance_start, disturbance_step
from leaderboard import protocol as protocol_lib
from leaderboard.runner.episodes import AgentSpec, run_episodes

RESULTS = Path(__file__).resolve().parents[1] / "leaderboard" / "results"


def _sequence(n_worlds: int, n_steps: int, seed: int = 0) -> list[dict]:
    """A sequence of batched observations, smooth enough to look like flight."""
    rng = np.random.default_rng(seed)
    obs, out = None, []
    for _ in range(n_steps):
        step = {
            "position": rng.uniform(-1, 1, (n_worlds, 3)),
            "velocity": rng.uniform(-0.5, 0.5, (n_worlds, 3)),
            "target": np.zeros((n_worlds, 3)),
            "euler": rng.uniform(-0.2, 0.2, (n_worlds, 3)),
            "rotor_speeds": rng.uniform(1800.0, 2600.0, (n_worlds, 4)),
        }
        if obs is not None:
            step = {k: 0.8 * obs[k] + 0.2 * v for k, v in step.items()}
        obs = step
        out.append(obs)
    return out


def _row(obs: dict, k: int) -> dict:
    return {key: v[k] for key, v in obs.items()}


def test_law_is_pd_minus_kd_times_the_features_estimate():
    """Fails if an action (no descent gate) is not pd's law minus kd times the estimate of
    baselines.features.disturbance_start/step (x and y only), or kd = 0 differs from pd."""
    seq = _sequence(1, 6)
    dist = pd_dob.onboard_disturbance()
    agent = pd_dob.DisturbanceObserverLanding(dist, kd=0.07, gate_height_m=0.0)
    plain = pd_dob.DisturbanceObserverLanding(dist, kd=0.0, gate_height_m=0.0)
    agent.reset()
    plain.reset()
    state = None
    for obs in seq:
        one = _row(obs, 0)
        state = (
            disturbance_start(one, dist) if state is None else disturbance_step(state, one, dist)
        )
        want = pd.LinearLanding().act(one)
        np.testing.assert_array_equal(plain.act(one), want)
        ff = np.array([0.07 * state[0], 0.07 * state[1], 0.0])
        np.testing.assert_allclose(agent.act(one), want - ff, rtol=0, atol=1e-15)
    assert np.any(state[0:2] != 0)  # the sequence moves the estimate


def test_descent_gate_raises_only_the_height_target_with_the_horizontal_error():
    """Fails if the gate changes x or y, if it does not raise a_z by kz * gate_height_m *
    clip((e_xy - gate_error_m) / gate_width_m, 0, 1) (closed below gate_error_m, full from
    gate_error_m + gate_width_m), if the height error enters e, or if the default agent has no
    gate."""
    dist = pd_dob.onboard_disturbance()
    kw = {"gate_height_m": 0.05, "gate_error_m": 0.02, "gate_width_m": 0.04}
    gated = pd_dob.DisturbanceObserverLanding(dist, **kw)
    plain = pd_dob.DisturbanceObserverLanding(dist, gate_height_m=0.0)
    for e_m, share in ((0.0, 0.0), (0.02, 0.0), (0.04, 0.5), (0.06, 1.0), (0.5, 1.0)):
        one = {
            "position": np.array([0.6 * e_m, -0.8 * e_m, 0.3]),
            "velocity": np.array([0.1, 0.0, -0.2]),
            "target": np.zeros(3),
            "euler": np.zeros(3),
            "rotor_speeds": np.full(4, 2200.0),
        }
        gated.reset()
        plain.reset()
        a, b = gated.act(one), plain.act(one)
        np.testing.assert_array_equal(a[0:2], b[0:2])
        np.testing.assert_allclose(a[2] - b[2], pd.KZ * 0.05 * share, rtol=0, atol=1e-12)
    default = pd_dob.DisturbanceObserverLanding(dist).action_map
    assert (default.gate_height_m, default.gate_error_m, default.gate_width_m) == (
        pd_dob.GATE_HEIGHT_M,
        pd_dob.GATE_ERROR_M,
        pd_dob.GATE_WIDTH_M,
    )
    assert pd_dob.GATE_HEIGHT_M > 0


def test_batch_rows_are_the_single_world_actions_with_staggered_episodes():
    """Fails if row k of a batched action differs (bit for bit) from world k flown alone, when
    the worlds start their episodes at different steps (the per-world state is not reset or is
    shared between worlds)."""
    n, steps = 4, 8
    seq = _sequence(n, steps, seed=1)
    starts = {0: [0], 1: [0, 5], 2: [3], 3: [0, 2, 6]}  # the steps where world i starts anew
    batched = pd_dob.make(None)
    singles = [pd_dob.make(None) for _ in range(n)]
    for t, obs in enumerate(seq):
        live = np.array([i for i in range(n) if min(starts[i]) <= t])
        for i in live:
            if t in starts[i]:
                batched.reset(_row(obs, i), world=int(i))
                singles[i].reset(_row(obs, i))
        rows = {k: v[live] for k, v in obs.items()}
        got = batched.act(rows, worlds=live)
        for k, i in enumerate(live):
            np.testing.assert_array_equal(got[k], singles[i].act(_row(obs, i)))


def test_registered_ranked_with_its_twin_and_benched():
    """Fails if pd_dob or its +corr twin is not registered, is unranked, asks for privileged
    observations, or is missing from the default bench."""
    for name in ("pd_dob", "pd_dob+corr"):
        assert name in baselines.AGENTS and baselines.is_ranked(name)
        assert baselines.agent_task_kwargs(name) == {}
    assert {"pd_dob", "pd_dob+corr"} <= set(protocol_lib.load().bench_agents)
    with pytest.raises(ValueError, match="kd"):
        pd_dob.DisturbanceObserverLanding(pd_dob.onboard_disturbance(), kd=-0.1)


def test_deterministic_and_batched_equals_one_world_at_a_time():
    """Fails if two runs of the same protocol episodes give different records, or the batched
    vector backend's records differ from one episode at a time on the dm_control path."""
    proto = protocol_lib.load()
    eps = proto.episodes("land_extreme")[:2] + proto.episodes("land_strong_drift")[:1]
    vec = run_episodes(proto, AgentSpec("pd_dob"), eps, backend="vector", worlds=3)
    again = run_episodes(proto, AgentSpec("pd_dob"), eps, backend="vector", worlds=3)
    local = run_episodes(proto, AgentSpec("pd_dob"), eps, backend="local")
    assert vec == again
    assert vec == local


@pytest.mark.parametrize("agent", ["pd_dob"])
def test_reproduces_its_protocol_records(agent):
    """Fails if pd_dob, re-run on a few protocol episodes, does not give the committed board's
    records, byte for byte on the platform that recorded them (the agent changed, or the board
    is stale)."""
    doc = json.loads((RESULTS / f"{agent}.json").read_text())
    proto = protocol_lib.load()
    assert doc["protocol"]["sha256"] == proto.sha256
    want = {(e["task"], e["seed"]): e for e in doc["episodes"]}
    eps = proto.episodes("land_calm")[:2]
    got = run_episodes(proto, AgentSpec(agent), eps, backend="vector", worlds=2)
    tol = float(proto.verification["tolerance"])
    for e, r in zip(eps, got, strict=True):
        assert_reproduces(r, want[(e.task, e.seed)], doc, tol)


def test_torchrl_policy_gives_the_agents_actions_on_the_torchrl_env():
    """Fails if the torchrl pd_dob policy, rolled out on the torchrl-wrapped task, acts other
    than the numpy agent on the same observations, or make_torchrl_policy does not pick it."""
    pytest.importorskip("torchrl")
    import torch

    from baselines.torchrl_env import make_torchrl_env
    from baselines.torchrl_policies import DisturbanceObserverPolicy, make_torchrl_policy

    assert isinstance(make_torchrl_policy("pd_dob"), DisturbanceObserverPolicy)
    env = make_torchrl_env("land_extreme", seed=3)
    with torch.no_grad():
        td = env.rollout(60, make_torchrl_policy("pd_dob"), break_when_any_done=True)
    agent = pd_dob.make(None)
    agent.reset()
    keys = DisturbanceObserverPolicy.OBS
    for t in range(td.shape[0]):
        obs = {k: td[k][t].numpy().astype(np.float64) for k in keys}
        want = agent.act(obs).astype(np.float32)
        np.testing.assert_array_equal(td["action"][t].numpy(), want)


def test_gate_tuning_refuses_two_stages_at_once(capsys):
    """Fails if ``tune_reference --dob --gate`` does not stop with exit code 2 and a message
    naming both options, before any flight."""
    from leaderboard.studies import tune_reference

    with pytest.raises(SystemExit) as e:
        tune_reference.main(["--dob", "--gate"])
    assert e.value.code == 2
    assert "--dob and --gate" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--seeds", "0"], "--first-seed and --seeds"),
        (["--gate", "--first-seed", "99990", "--seeds", "20"], "--first-seed and --seeds"),
        (["--worlds", "0"], "--worlds 0"),
    ],
)
def test_tuning_refuses_bad_seed_ranges_and_world_counts(args, needle, capsys):
    """Fails if a seed range outside the training seeds or a world count below 1 does not stop
    ``tune_reference`` with exit code 2 and a message naming the option, before any flight."""
    from leaderboard.studies import tune_reference

    with pytest.raises(SystemExit) as e:
        tune_reference.main(args)
    assert e.value.code == 2
    assert needle in capsys.readouterr().err


def test_the_estimate_takes_the_task_s_parameter_set_and_control_step():
    """Fails if ``pd_dob`` (or its ``+corr`` twin) builds its disturbance estimate from the
    default parameter set and control step when the task flies another set or rate: under
    ``crazyland eval --params`` the thrust acceleration would use the wrong hover rotor speed.
    """
    from baselines import AgentContext, make_agent
    from suite import params as params_lib
    from suite.landing import LandingConfig

    cfg = LandingConfig(params="nanobench-fitted", control_rate_hz=100.0)
    other = params_lib.load("nanobench-fitted")
    for name in ("pd_dob", "pd_dob+corr"):
        agent = make_agent(name, AgentContext(task="land_calm", landing=cfg))
        dist = getattr(agent, "base", agent).dist
        assert dist.hover_rotor_speed_rad_s == other.hover_rotor_speed_rad_s
        assert dist.gravity_m_s2 == other.gravity_m_s2
        assert dist.control_dt_s == 0.01
    corrected = make_agent("pd_dob+corr", AgentContext(task="land_calm", landing=cfg))
    assert corrected.control_dt_s == 0.01
    default = make_agent("pd_dob", AgentContext(task="land_calm")).dist
    assert default == pd_dob.onboard_disturbance()
    assert default.hover_rotor_speed_rad_s != other.hover_rotor_speed_rad_s
