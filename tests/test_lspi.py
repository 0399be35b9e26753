"""The LSPI study (leaderboard.studies.lspi): its greedy action, LSTDQ and the smoke run."""

from __future__ import annotations

import numpy as np
import pytest

from leaderboard.studies import lspi as L


def _random_quadratic(rng, concave: bool):
    m = rng.normal(size=(3, 3))
    a = -(m @ m.T) - 0.1 * np.eye(3) if concave else 0.5 * (m + m.T)
    g = rng.normal(scale=3.0, size=(40, 3))
    return g, a


def test_greedy_u_maximises_the_quadratic_over_the_box():
    """Fails if greedy_u leaves the box [-1, 1]^3, or if any of 20,000 random points of the
    box (or of a 21^3 grid) gives a larger g . u + u^T A u than its answer for a concave A
    (a wrong face solve, a missed face or a wrong sign in the stationary point).
    """
    rng = np.random.default_rng(1)
    g, a = _random_quadratic(rng, concave=True)
    u = L.greedy_u(g, a, eps=0.0)
    assert u.shape == g.shape and np.all(np.abs(u) <= 1.0)
    q = np.sum(g * u, 1) + np.einsum("ni,ij,nj->n", u, a, u)
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 21)] * 3), -1).reshape(-1, 3)
    pts = np.concatenate([rng.uniform(-1, 1, (20_000, 3)), grid])
    q_pts = g @ pts.T + np.einsum("pi,ij,pj->p", pts, a, pts)[None, :]
    assert np.all(q >= q_pts.max(axis=1) - 1e-9)


def test_greedy_u_makes_a_non_concave_quadratic_concave_first():
    """Fails if an indefinite A is not regularised (its eigenvalues clipped to <= -eps): the
    answer must then maximise the concave matrix's quadratic, must lie in the box, and a zero
    linear term must give u = 0 (the regularised A has its maximum at the origin).
    """
    rng = np.random.default_rng(2)
    g, a = _random_quadratic(rng, concave=False)
    ac = L.concave(a)
    assert np.all(np.linalg.eigvalsh(ac) <= -L.EIG_EPS + 1e-12)
    u = L.greedy_u(g, a)
    assert np.all(np.abs(u) <= 1.0)
    pts = rng.uniform(-1, 1, (20_000, 3))
    q = np.sum(g * u, 1) + np.einsum("ni,ij,nj->n", u, ac, u)
    q_pts = g @ pts.T + np.einsum("pi,ij,pj->p", pts, ac, pts)[None, :]
    assert np.all(q >= q_pts.max(axis=1) - 1e-9)
    assert np.allclose(L.greedy_u(np.zeros((3, 3)), a), 0.0)


def test_q_quadratic_is_the_linear_q_of_phi():
    """Fails if phi's layout and q_quadratic's reading of the weights disagree: c + g . u +
    u^T A u must equal w . phi(f, u) for random weights, features and actions.
    """
    rng = np.random.default_rng(3)
    k = 5
    w = rng.normal(size=L.n_phi(k))
    f = rng.normal(size=(30, k))
    u = rng.uniform(-1, 1, (30, 3))
    c, g, a = L.q_quadratic(w, f)
    q = c + np.sum(g * u, 1) + np.einsum("ni,ij,nj->n", u, a, u)
    assert L.phi(f, u).shape == (30, L.n_phi(k))
    assert np.allclose(q, L.phi(f, u) @ w)


def test_lstdq_recovers_the_exact_q_of_a_tabular_mdp():
    """Fails if LSTDQ does not solve the Bellman equation of the evaluated policy: on a
    deterministic 4-state, 2-action MDP with one-hot features (one transition per pair, one
    terminal pair), its weights must equal Q^pi = (I - gamma P_pi)^-1 R, solved directly.
    """
    ns, na, gamma = 4, 2, 0.9
    rng = np.random.default_rng(4)
    nxt = rng.integers(0, ns, (ns, na))
    r = rng.normal(size=(ns, na))
    pi = rng.integers(0, na, ns)
    terminal = np.zeros((ns, na), dtype=bool)
    terminal[2, 1] = True

    def onehot(s, a):
        x = np.zeros(ns * na)
        x[s * na + a] = 1.0
        return x

    pairs = [(s, a) for s in range(ns) for a in range(na)]
    x = np.array([onehot(s, a) for s, a in pairs])
    x_next = np.array([onehot(nxt[s, a], pi[nxt[s, a]]) for s, a in pairs])
    boot = np.array([0.0 if terminal[s, a] else 1.0 for s, a in pairs])
    reward = np.array([r[s, a] for s, a in pairs])
    w = L.lstdq(x, x_next, reward, boot, gamma)
    p = x_next * boot[:, None]
    q_exact = np.linalg.solve(np.eye(ns * na) - gamma * p, reward)
    assert np.allclose(w, q_exact, atol=1e-10)


def test_lspi_finds_the_best_action_of_a_one_step_problem():
    """Fails if lspi's policy improvement does not follow the fitted Q: with gamma 0 and the
    reward 2 u . u0(f) - |u|^2 (the u-dependent part of -|u - u0|^2) with u0 linear in f and
    inside the box, Q is exactly representable and the greedy action must be u0.
    """
    rng = np.random.default_rng(5)
    f = rng.uniform(-1, 1, (2_000, 2))
    u0 = 0.4 * f[:, [0, 1, 0]] * np.array([1.0, -1.0, 0.5])
    u = rng.uniform(-1, 1, (2_000, 3))
    reward = np.sum(2 * u * u0 - u * u, 1)
    ws = L.lspi(f, u, reward, f, np.ones(len(f)), 2, gamma=0.0, ridge=0.0)
    assert np.allclose(L.greedy_policy_u(ws[-1], f), u0, atol=1e-8)


def test_each_lspi_iteration_evaluates_the_previous_greedy_policy():
    """Fails if lspi's iterations do not chain: with gamma > 0 the first solve must evaluate
    u = 0 at s' and each later one the greedy policy of the weights before it (a learner that
    kept evaluating u = 0, or the same weights, passes the gamma-0 test above but not this)."""
    rng = np.random.default_rng(7)
    n = 3_000
    f = rng.uniform(-1, 1, (n, 2))
    f_next = np.clip(f + rng.normal(0, 0.1, f.shape), -1, 1)
    u = rng.uniform(-1, 1, (n, 3))
    u0 = 0.4 * f[:, [0, 1, 0]] * np.array([1.0, -1.0, 0.5])
    reward = np.sum(2 * u * u0 - u * u, 1)
    boot = (rng.uniform(size=n) > 0.05).astype(float)
    gamma, ridge = 0.9, 1e-6
    ws = L.lspi(f, u, reward, f_next, boot, 3, gamma=gamma, ridge=ridge)
    x = L.phi(f, u)
    prev = None
    for w in ws:
        nxt = L.phi(f_next, L.greedy_policy_u(prev, f_next))
        assert np.array_equal(w, L.lstdq(x, nxt, reward, boot, gamma, ridge * n))
        prev = w
    assert not np.allclose(L.greedy_policy_u(ws[0], f_next), 0.0)  # iteration 2 saw a new policy


def test_quick_run_is_end_to_end_and_deterministic():
    """Fails if ``python -m leaderboard.studies.lspi --quick`` does not collect, fit, validate
    and evaluate, or if two runs with the same seed give different weights or figures (global
    random state, an unseeded draw).
    """
    a = L.main(["--quick"])
    b = L.main(["--quick"])
    assert len(a["candidates"]) == 3 and a["chosen"] in range(3)
    for (la, wa), (lb, wb) in zip(a["candidates"], b["candidates"], strict=True):
        assert la == lb
        assert (wa is None and wb is None) or np.array_equal(wa, wb)
    assert a["validation_mm"] == b["validation_mm"]
    assert a["table"] == b["table"]
    assert set(a["table"]) == {(n, t) for n in {k[0] for k in a["table"]} for t in L.TASKS}


# ---- online LSPI ----
def _base():
    from baselines.sac import PRETRAINED
    from baselines.sac.policy import NumpyPolicy

    return NumpyPolicy.load(PRETRAINED)


def test_accumulated_lstdq_statistics_equal_one_batch_solve():
    """Fails if the LSTDQ sums of disjoint chunks of transitions do not add up to the sums of
    all of them, or if solving the accumulated sums with a ridge differs from lstdq on the
    whole batch (a wrong sign of the bootstrap term, a dropped chunk, a ridge applied twice).
    """
    rng = np.random.default_rng(8)
    n, d = 500, 12
    x, x_next = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    r, boot = rng.normal(size=n), (rng.uniform(size=n) > 0.1).astype(float)
    a_sum, b_sum = np.zeros((d, d)), np.zeros(d)
    for sl in np.array_split(np.arange(n), 7):
        a, b = L.lstdq_statistics(x[sl], x_next[sl], r[sl], boot[sl], 0.9)
        a_sum, b_sum = a_sum + a, b_sum + b
    a_all, b_all = L.lstdq_statistics(x, x_next, r, boot, 0.9)
    assert np.allclose(a_sum, a_all) and np.allclose(b_sum, b_all)
    assert np.allclose(a_all, x.T @ (x - 0.9 * boot[:, None] * x_next))
    w = L.solve_lstdq(a_sum, b_sum, 0.3)
    assert np.allclose(w, L.lstdq(x, x_next, r, boot, 0.9, ridge=0.3), rtol=1e-10, atol=1e-12)


def test_exploration_follows_its_schedule_and_mode():
    """Fails if epsilon-greedy does not keep the greedy u at epsilon 0 and replace every row
    at epsilon 1 with a point of the box, if the Gaussian mode does not add its noise and clip,
    if the number of draws depends on the exploration (the noise stream would shift with the
    schedule), or if the decay is not a factor per 1,000 transitions.
    """
    greedy = np.random.default_rng(9).uniform(-1, 1, (200, 3))
    for mode in ("epsilon", "gauss"):
        r0, r1 = np.random.default_rng(10), np.random.default_rng(10)
        assert np.array_equal(L.explore_u(greedy, mode, 0.0, r0), greedy.astype(np.float32))
        u = L.explore_u(greedy, mode, 1.0, r1)
        assert np.all(np.abs(u) <= 1.0) and np.all(np.any(u != greedy.astype(np.float32), 1))
        assert r0.uniform() == r1.uniform()
    u = L.explore_u(greedy, "gauss", 5.0, np.random.default_rng(11))
    assert 0.5 < np.mean(np.abs(u) == 1.0) < 1.0
    assert L.exploration_scale(0.8, 1.0, 12_345) == 0.8
    assert np.isclose(L.exploration_scale(0.8, 0.5, 3_000), 0.1)


def test_olspi_with_one_update_and_no_decay_is_one_offline_lspi_step():
    """Fails if online LSPI with update-every = the whole budget and constant Gaussian
    exploration does not fly exactly the offline study's batch (the prior plus the same noise
    draws, the same seeds and transitions), make one update, or if that update differs from
    the first offline LSPI iteration (LSTDQ of u = 0 at s') with the same per-transition ridge.
    """
    base = _base()
    frames, ridge = 1_000, 0.1
    run = L.olspi(base, frames, frames, ridge, "gauss", 0.5, 1.0, 9_000_000, 20,
                  np.random.default_rng(3))  # fmt: skip
    data = L.collect(base, frames, 0.5, 9_000_000, 20, np.random.default_rng(3))
    for k in ("f", "u", "r", "f_next", "boot", "episodes"):
        assert np.array_equal(run["data"][k], data[k]), k
    assert run["updates"] == 1
    assert [n for n, _ in run["snapshots"]] == [260, 500, 760, 1_000]
    assert all(w is None for _, w in run["snapshots"][:-1])
    w_off = L.lspi(data["f"], data["u"], data["r"], data["f_next"], data["boot"], 1,
                   L.GAMMA, ridge)[0]  # fmt: skip
    assert np.allclose(run["snapshots"][-1][1], w_off, rtol=1e-8, atol=1e-10)


def test_olspi_improves_online_from_statistics_it_never_resets():
    """Fails if online LSPI does not act with the greedy policy of its latest weights (with
    epsilon 0.5 about half the actions must be that greedy u), if an update does not solve the
    sums of every transition so far, each bootstrapped with the greedy u of the weights in
    force when it was flown (a learner that reset its sums at each update, or re-evaluated old
    transitions with the new policy, fails), or if the update schedule is not every 100.
    """
    base = _base()
    frames, every, nw, ridge = 600, 100, 20, 0.1
    run = L.olspi(base, frames, every, ridge, "epsilon", 0.5, 1.0, 9_000_000, nw,
                  np.random.default_rng(4))  # fmt: skip
    d = run["data"]
    assert run["updates"] == 6
    w, greedy_rows = None, 0
    a_sum, b_sum = 0.0, 0.0
    for step in range(frames // nw):
        sl = slice(step * nw, (step + 1) * nw)
        greedy_rows += np.sum(
            np.all(d["u"][sl] == L.greedy_policy_u(w, d["f"][sl]).astype(np.float32), 1)
        )
        nxt = L.phi(d["f_next"][sl], L.greedy_policy_u(w, d["f_next"][sl]))
        a, b = L.lstdq_statistics(L.phi(d["f"][sl], d["u"][sl]), nxt, d["r"][sl], d["boot"][sl])
        a_sum, b_sum = a_sum + a, b_sum + b
        n = (step + 1) * nw
        if n % every == 0:
            w = L.solve_lstdq(a_sum, b_sum, ridge * n)
    assert 0.4 < greedy_rows / frames < 0.6
    assert np.allclose(run["snapshots"][-1][1], w, rtol=1e-8, atol=1e-10)
    assert not np.allclose(L.greedy_policy_u(w, d["f"]), 0.0)


def test_quick_online_run_is_end_to_end():
    """Fails if ``python -m leaderboard.studies.lspi --online --quick`` does not learn online,
    validate its snapshots against the prior and evaluate the prior (and the chosen fit)."""
    a = L.main(["--quick", "--online"])
    assert a["candidates"][0] == ("prior (u = 0)", None)
    assert [c[0] for c in a["candidates"][1:]] == [
        f"online ridge 0.001 at {n}" for n in (500, 1000, 1500, 2000)
    ]
    assert len(a["validation_mm"]) == 5 and a["chosen"] in range(5)
    assert ("prior (u = 0)", "land_calm") in a["table"]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--online", "--update-every", "0"], "--update-every"),
        (["--update-every", "100"], "--update-every"),
        (["--epsilon", "0.5"], "--epsilon"),
        (["--online", "--iterations", "3"], "--iterations"),
        (["--online", "--epsilon", "1.5"], "--epsilon"),
        (["--online", "--decay", "0"], "--decay"),
        (["--online", "--decay", "nan"], "--decay"),
        (["--online", "--sigma", "0.2"], "--sigma"),
        (["--online", "--explore", "boltzmann"], "--explore"),
        (["--online", "--transitions", "0"], "--frames"),
    ],
)
def test_bad_online_options_are_refused_naming_them(argv, flag, capsys):
    """Fails if a bad or misplaced option of the online study is not refused with exit code 2
    and a message naming it (before any flight), e.g. an online option given to the offline
    study being silently ignored."""
    with pytest.raises(SystemExit) as exc:
        L.parse_args(argv)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--quick", "--seed", "-5"], "--seed"),
        (["--quick", "--eval-seed", "-5"], "--eval-seed"),
        (["--quick", "--collect-seed", "-5"], "--collect-seed"),
        (["--eval-seed", "4294967290"], "--eval-seed"),
        (["--compare", "foo"], "--compare"),
        (["--compare", "sac,pd_dob+corr"], "--compare"),
        (["--ridges", "inf"], "--ridges"),
        (["--ridges", "1e-3,nan"], "--ridges"),
        (["--sigma", "inf"], "--sigma"),
        (["--sigma", "0"], "--sigma"),
    ],
)
def test_bad_seeds_agents_and_numbers_are_refused_naming_them(argv, flag, capsys):
    """Fails if a negative seed or one whose episodes run past 2^32 - 1, a --compare agent the
    study cannot fly, or a --ridges or --sigma value that is inf, nan (or a sigma of 0: no
    exploration) is accepted instead of exit code 2 with a message naming the option."""
    with pytest.raises(SystemExit) as exc:
        L.parse_args(argv)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err


def test_default_options_pass_the_checks():
    """Fails if the up-front checks refuse the study's defaults (its agents, ridges, sigma and
    seeds) or a ridge of 0 (plain LSTDQ)."""
    args = L.parse_args(["--ridges", "0,1e-3"])
    assert args.compare == ["sac", "pd_dob", "dslpid"] and args.ridges == [0.0, 1e-3]
    assert args.sigma == 0.5 and args.seed == 0
