"""The LSPI study (leaderboard.studies.lspi): its greedy action, LSTDQ and the smoke run."""

from __future__ import annotations

import numpy as np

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
