r"""LSPI in the shipped SAC's action space: the paper's first attempt, as a cheap comparison.

Least-squares policy iteration (Lagoudakis and Parr, JMLR 4, 2003) with LSTDQ on a fixed batch
of transitions, in the same features and action map as the shipped ``sac`` (read from its
checkpoint: :class:`baselines.features.FeatureNorm` with the disturbance estimate, and the
"linear" prior of pd_dob's law plus a 0.1 m residual u in [-1, 1]^3 with the near-target
rescaling), so only the learner differs. The action-value is linear in

    phi(f, u) = [1, f, u, f (x) u, u0^2, u1^2, u2^2, u0 u1, u0 u2, u1 u2]

(f the k features), a quadratic in u for each state: Q = c(f) + g(f) . u + u^T A u. The greedy
action maximises it over the box [-1, 1]^3 exactly (:func:`greedy_u`: A's eigenvalues clipped
to <= -eps so it is concave, then every face of the box tried in closed form).

The study (``main``) collects transitions on ``land_extreme`` with the training draw of w_max
(0 to 2 1/s, as SAC trains) from the prior plus Gaussian exploration u ~ N(0, sigma) on seeds
9,000,000.., with the task's reward times 0.01 and gamma 0.95 (the SAC recipe's); fits
``--iterations`` LSPI iterations on that batch for each ridge of ``--ridges`` (each LSTDQ
re-solved with the new greedy policy at s'; terminating transitions do not bootstrap, a
timeout does); picks, among the prior alone (u = 0) and every fit, the one with the lowest
mean radial error on validation seeds 7,000,000.. of land_calm and land_extreme; and flies the
prior, the chosen fit, ``sac``, ``pd_dob`` and ``dslpid`` on seeds 0..99 of both tasks
(batched worlds), printing the mean radial error with a bootstrap 95 % interval, the landed
fraction and the paired per-seed difference from the prior with its interval.

With ``--online`` the learner is online LSPI (Busoniu, Ernst, De Schutter and Babuska, ACC
2010; :func:`olspi`) instead: the same worlds and seeds, flown by the greedy policy of the
current weights with exploration (``--explore epsilon``: with probability epsilon, decaying
by ``--decay`` per 1,000 transitions, a u uniform in the box; ``gauss``: N(0, sigma) added);
every transition adds to LSTDQ sums that are never reset, and every ``--update-every``
transitions the weights are re-solved and the policy improved. Its candidates for the same
validation are the weights in force after each quarter of ``--transitions``, per ridge::

    python -m leaderboard.studies.lspi            # the study (docs/sac.md quotes it)
    python -m leaderboard.studies.lspi --online [--update-every K] [--transitions N]
    python -m leaderboard.studies.lspi --quick    # a few-second smoke run
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import numpy as np

from baselines.features import (
    ACTION_DIM,
    DISTURBANCE_KEY,
    STEP_KEY,
    disturbance_of,
    disturbance_start,
    disturbance_step,
    features,
    to_action,
)
from suite.episode import SEED_MAX

#: the SAC recipe's reward scale and discount
REWARD_SCALE = 0.01
GAMMA = 0.95
#: the u-quadratic's eigenvalues are clipped to at most -EIG_EPS (a strictly concave Q in u)
EIG_EPS = 1e-3
_PAIRS = ((0, 1), (0, 2), (1, 2))


# ---- pure functions: features, greedy action, LSTDQ ----
def n_phi(k: int) -> int:
    """The length of phi for k state features: 1 + k + 3 + 3 k + 6."""
    return 1 + k + ACTION_DIM + ACTION_DIM * k + 6


def phi(f: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The LSPI basis of (n, k) features f and (n, 3) actions u: (n, n_phi(k)) float64."""
    f = np.asarray(f, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    n = f.shape[0]
    cross = (f[:, :, None] * u[:, None, :]).reshape(n, -1)
    quad = np.concatenate([u * u, np.stack([u[:, i] * u[:, j] for i, j in _PAIRS], axis=1)], 1)
    return np.concatenate([np.ones((n, 1)), f, u, cross, quad], axis=1)


def q_quadratic(w: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Q(f, u) = c + g . u + u^T A u for weights ``w`` and (n, k) features: c (n,), g (n, 3)
    and the symmetric A (3, 3), which does not depend on f.
    """
    f = np.asarray(f, dtype=np.float64)
    n, k = f.shape
    w = np.asarray(w, dtype=np.float64)
    c = w[0] + f @ w[1 : 1 + k]
    o = 1 + k
    w_u = w[o : o + 3]
    w_fu = w[o + 3 : o + 3 + 3 * k].reshape(k, 3)
    g = w_u + f @ w_fu
    q = w[o + 3 + 3 * k :]
    a = np.diag(q[:3])
    for (i, j), v in zip(_PAIRS, q[3:], strict=True):
        a[i, j] = a[j, i] = 0.5 * v
    return c, g, a


def concave(a: np.ndarray, eps: float = EIG_EPS) -> np.ndarray:
    """The symmetric matrix ``a`` with its eigenvalues clipped to at most -eps."""
    lam, vec = np.linalg.eigh(0.5 * (a + a.T))
    return (vec * np.minimum(lam, -eps)) @ vec.T


def _faces() -> list[tuple[np.ndarray, np.ndarray]]:
    """Every face of [-1, 1]^3: (free coordinates mask, the fixed coordinates' values)."""
    out = []
    for pattern in itertools.product((None, -1.0, 1.0), repeat=ACTION_DIM):
        free = np.array([p is None for p in pattern])
        fixed = np.array([0.0 if p is None else p for p in pattern])
        out.append((free, fixed))
    return out


_FACES = _faces()


def greedy_u(g: np.ndarray, a: np.ndarray, eps: float = EIG_EPS) -> np.ndarray:
    """The maximiser over u in [-1, 1]^3 of g . u + u^T A u, (n, 3), for (n, 3) g, A (3, 3).

    A is made concave (:func:`concave`); on each of the 27 faces of the box the stationary
    point of the free coordinates is solved in closed form (2 A_ff u_f = -(g_f + 2 A_fc u_c)),
    kept where it lies in the box, and the best kept point of all faces is returned (the
    vertices always qualify). For a concave quadratic this is the exact box maximum.
    """
    g = np.asarray(g, dtype=np.float64)
    a = concave(np.asarray(a, dtype=np.float64), eps)
    n = g.shape[0]
    best_u = np.zeros((n, ACTION_DIM))
    best_q = np.full(n, -np.inf)
    for free, fixed in _FACES:
        u = np.broadcast_to(fixed, (n, ACTION_DIM)).copy()
        ok = np.ones(n, dtype=bool)
        if free.any():
            ff = np.ix_(free, free)
            rhs = -(g[:, free] + 2.0 * fixed[~free] @ a[np.ix_(~free, free)])
            u[:, free] = np.linalg.solve(2.0 * a[ff], rhs.T).T
            ok = np.all(np.abs(u[:, free]) <= 1.0 + 1e-12, axis=1)
        q = np.sum(g * u, axis=1) + np.einsum("ni,ij,nj->n", u, a, u)
        take = ok & (q > best_q)
        best_u[take] = u[take]
        best_q[take] = q[take]
    return np.clip(best_u, -1.0, 1.0)


def greedy_policy_u(w: np.ndarray | None, f: np.ndarray) -> np.ndarray:
    """The greedy u of weights ``w`` at (n, k) features (u = 0 for ``w`` None: the prior)."""
    f = np.asarray(f, dtype=np.float64)
    if w is None:
        return np.zeros((f.shape[0], ACTION_DIM))
    _, g, a = q_quadratic(w, f)
    return greedy_u(g, a)


def lstdq_statistics(
    phi_sa: np.ndarray,
    phi_next: np.ndarray,
    reward: np.ndarray,
    bootstrap: np.ndarray,
    gamma: float = GAMMA,
) -> tuple[np.ndarray, np.ndarray]:
    """The LSTDQ sums of a set of transitions: A = Phi^T (Phi - gamma b Phi') and b = Phi^T r.

    ``phi_sa`` (n, d): phi of each transition's state and action; ``phi_next`` (n, d): phi of
    the next state and the evaluated policy's action there; ``bootstrap`` (n,): 1 where the
    next state's value counts, 0 at a terminating transition. Sums of disjoint sets add up.
    """
    x = np.asarray(phi_sa, dtype=np.float64)
    nxt = np.asarray(phi_next, dtype=np.float64) * (gamma * np.asarray(bootstrap, float))[:, None]
    return x.T @ (x - nxt), x.T @ np.asarray(reward, dtype=np.float64)


def solve_lstdq(a: np.ndarray, b: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """The weights w of (A + ridge I) w = b for LSTDQ sums A (d, d) and b (d,)."""
    return np.linalg.solve(a + ridge * np.eye(a.shape[0]), b)


def lstdq(
    phi_sa: np.ndarray,
    phi_next: np.ndarray,
    reward: np.ndarray,
    bootstrap: np.ndarray,
    gamma: float = GAMMA,
    ridge: float = 0.0,
) -> np.ndarray:
    """LSTDQ weights: solve (Phi^T (Phi - gamma b Phi') + ridge I) w = Phi^T r (the arguments
    as for :func:`lstdq_statistics`).
    """
    return solve_lstdq(*lstdq_statistics(phi_sa, phi_next, reward, bootstrap, gamma), ridge)


def lspi(
    f: np.ndarray,
    u: np.ndarray,
    reward: np.ndarray,
    f_next: np.ndarray,
    bootstrap: np.ndarray,
    iterations: int,
    gamma: float = GAMMA,
    ridge: float = 1e-3,
) -> list[np.ndarray]:
    """LSPI on one batch: the weights after each of ``iterations`` LSTDQ solves, the first
    evaluating the prior (u = 0 at s'), each later one the greedy policy of the one before.
    The ridge is scaled by the number of transitions (per-sample regularisation).
    """
    x = phi(f, u)
    ws: list[np.ndarray] = []
    w = None
    for _ in range(iterations):
        nxt = phi(f_next, greedy_policy_u(w, f_next))
        w = lstdq(x, nxt, reward, bootstrap, gamma, ridge * len(x))
        ws.append(w)
    return ws


# ---- the agent: the shipped SAC's features and action map, u from the LSPI weights ----
class LSPIPolicy:
    """The SAC checkpoint's features and action map with u = the greedy action of ``w``
    (None: u = 0, the prior). Used inside :class:`baselines.sac.policy.SACAgent`, which keeps
    the step count and the disturbance estimate per episode, as for the shipped policy.
    """

    def __init__(self, base, w: np.ndarray | None):
        self.base = base
        self.norm = base.norm
        self.action_map = base.action_map
        self.w = None if w is None else np.asarray(w, dtype=np.float64)

    def check_observation(self, observation) -> None:
        """The base policy's observation check."""
        self.base.check_observation(observation)

    def float_observation(self, observation) -> dict:
        """The observation keys the features read, as float32."""
        return self.base.float_observation(observation)

    def act(self, observation, steps=0, disturbance=None) -> np.ndarray:
        """Position difference (m, world frame), (n, 3) or (3,)."""
        obs = self.float_observation(observation)
        single = obs["position"].ndim == 1
        if single:
            obs = {k: v[None] for k, v in obs.items()}
            disturbance = None if disturbance is None else np.asarray(disturbance)[None]
        feats = state_features(obs, steps, disturbance, self.norm)
        u = greedy_policy_u(self.w, feats).astype(np.float32)
        a = action_of(u, obs, feats, self.base).astype(np.float64)
        return a[0] if single else a


def state_features(obs: dict, steps, disturbance_state, norm) -> np.ndarray:
    """The (n, k) float32 features of float32 observations with step counts and estimate."""
    n = obs["position"].shape[0]
    o = dict(obs)
    o[STEP_KEY] = np.broadcast_to(np.asarray(steps, dtype=np.float32).reshape(-1, 1), (n, 1))
    if norm.disturbance is not None:
        o[DISTURBANCE_KEY] = np.asarray(disturbance_state, dtype=np.float32)[:, 0:2]
    return features(o, norm)


def action_of(u: np.ndarray, obs: dict, feats: np.ndarray, base) -> np.ndarray:
    """The action map of u (float32), as the SAC policy applies it."""
    return to_action(
        u,
        obs["position"],
        obs["target"],
        base.action_map,
        velocity_m_s=obs["velocity"],
        disturbance_m_s2=disturbance_of(feats, base.norm),
    )


# ---- collection, evaluation ----
def rollout(base, frames: int, seed0: int, nworlds: int, choose_u, observe) -> int:
    """Fly ``frames`` transitions on land_extreme (w_max drawn over 0-2 1/s) with batched
    worlds, episodes seeded seed0, seed0 + 1, ...; returns the number of episodes ended.

    Each batch step asks ``choose_u(f, n)`` for the (m, 3) float32 u at the (m, k) features f
    of the running worlds, n the transitions flown before it, and hands ``observe`` the step's
    transitions (dict of f, u, r, f_next, boot; the last step cut to ``frames``) and n after it.
    """
    from suite.batched.vector import VectorLanding
    from suite.termination import RUNNING, terminates

    env = VectorLanding("land_extreme", nworlds, task_kwargs={"w_max_range_per_s": (0.0, 2.0)})
    dist = base.norm.disturbance
    steps = np.zeros(nworlds, dtype=np.int64)
    state = np.zeros((nworlds, 6), dtype=np.float32)
    cur = np.zeros((nworlds, base.norm.n_features), dtype=np.float32)
    next_seed = seed0

    def begin(rows):
        nonlocal next_seed
        for i in rows:
            env.start(int(i), next_seed)
            next_seed += 1
        obs = base.float_observation(env.observation(rows))
        steps[rows] = 0
        state[rows] = disturbance_start(obs, dist)
        cur[rows] = state_features(obs, steps[rows], state[rows], base.norm)

    rows = np.arange(nworlds)
    begin(rows)
    n = 0
    episodes = 0
    while n < frames:
        obs = base.float_observation(env.observation(rows))
        f = cur[rows].copy()
        u = choose_u(f, n)
        env.step(rows, action_of(u, obs, f, base).astype(np.float64))
        r = env.last_reward[rows] * REWARD_SCALE
        oc = env.outcome[rows]
        obs2 = base.float_observation(env.observation(rows))
        steps[rows] += 1
        state[rows] = disturbance_step(state[rows], obs2, dist)
        f2 = state_features(obs2, steps[rows], state[rows], base.norm)
        cur[rows] = f2
        take = min(len(rows), frames - n)
        batch = {"f": f, "u": u, "r": r, "f_next": f2, "boot": ~terminates(oc)}
        n += len(rows)
        observe({k: v[:take] for k, v in batch.items()}, min(n, frames))
        ended = rows[oc != RUNNING]
        episodes += len(ended)
        if len(ended):
            begin(ended)
    return episodes


def collect(base, frames: int, sigma: float, seed0: int, nworlds: int, rng) -> dict:
    """``frames`` transitions of :func:`rollout` from the prior plus u ~ N(0, sigma) clipped
    to [-1, 1]: arrays f, u, r, f_next, boot and the count of episodes ended.
    """
    out: dict = {k: [] for k in ("f", "u", "r", "f_next", "boot")}

    def noise(f, n):
        return np.clip(rng.normal(0.0, sigma, (len(f), ACTION_DIM)), -1, 1).astype(np.float32)

    def keep(batch, n):
        for k, v in batch.items():
            out[k].append(v)

    episodes = rollout(base, frames, seed0, nworlds, noise, keep)
    data = {k: np.concatenate(v) for k, v in out.items()}
    data["episodes"] = episodes
    return data


# ---- online LSPI (Busoniu, Ernst, De Schutter and Babuska, ACC 2010) ----
def exploration_scale(start: float, decay: float, n: int) -> float:
    """The exploration after n transitions: start * decay ** (n / 1000), decay per 1,000."""
    return float(start) * float(decay) ** (n / 1000.0)


def explore_u(greedy: np.ndarray, mode: str, scale: float, rng) -> np.ndarray:
    """The behaviour u (float32) around the (m, 3) greedy u: "epsilon" takes, with probability
    ``scale``, u uniform in [-1, 1]^3 instead (the paper's epsilon-greedy); "gauss" adds
    N(0, scale) and clips to the box. Both draw the same count of numbers at every call.
    """
    greedy = np.asarray(greedy, dtype=np.float64)
    if mode == "epsilon":
        pick = rng.uniform(size=len(greedy)) < scale
        uniform = rng.uniform(-1.0, 1.0, greedy.shape)
        return np.where(pick[:, None], uniform, greedy).astype(np.float32)
    if mode == "gauss":
        return np.clip(greedy + rng.normal(0.0, scale, greedy.shape), -1, 1).astype(np.float32)
    raise ValueError(f"exploration mode must be 'epsilon' or 'gauss', got {mode!r}")


def olspi(
    base,
    frames: int,
    update_every: int,
    ridge: float,
    explore: str,
    start: float,
    decay: float,
    seed0: int,
    nworlds: int,
    rng,
    snapshots: int = 4,
) -> dict:
    """Online LSPI with LSTDQ over ``frames`` transitions of :func:`rollout`.

    The behaviour is the greedy u of the current weights (u = 0, the prior, before the first
    update) with :func:`explore_u` at :func:`exploration_scale`. Every transition adds to the
    LSTDQ sums (:func:`lstdq_statistics`), with the greedy u of the weights in force at s';
    the sums are never reset. After each batch step that reaches a multiple of
    ``update_every`` transitions, and at the end, the weights are re-solved
    (:func:`solve_lstdq`, ridge ``ridge`` per transition so far) and the greedy policy of the
    new weights acts from the next step on. Returns a dict: ``snapshots``, the (transitions,
    weights in force) when the count first reaches each of ``snapshots`` even fractions of
    ``frames`` (weights None before the first update; the last is the final solve);
    ``updates``, the number of solves; ``data``, the transitions flown (as :func:`collect`).
    """
    d = n_phi(base.norm.n_features)
    a_sum = np.zeros((d, d))
    b_sum = np.zeros(d)
    state: dict = {"w": None, "updates": 0, "next_update": update_every}
    marks = [int(np.ceil(frames * (i + 1) / snapshots)) for i in range(snapshots)]
    taken: list[tuple[int, np.ndarray | None]] = []
    out: dict = {k: [] for k in ("f", "u", "r", "f_next", "boot")}

    def behaviour(f, n):
        scale = exploration_scale(start, decay, n)
        return explore_u(greedy_policy_u(state["w"], f), explore, scale, rng)

    def learn(batch, n):
        nonlocal a_sum, b_sum
        x = phi(batch["f"], batch["u"])
        nxt = phi(batch["f_next"], greedy_policy_u(state["w"], batch["f_next"]))
        a, b = lstdq_statistics(x, nxt, batch["r"], batch["boot"], GAMMA)
        a_sum, b_sum = a_sum + a, b_sum + b
        for k, v in batch.items():
            out[k].append(v)
        if n >= state["next_update"] or n >= frames:
            state["w"] = solve_lstdq(a_sum, b_sum, ridge * n)
            state["updates"] += 1
            state["next_update"] = (n // update_every + 1) * update_every
        while len(taken) < len(marks) and n >= marks[len(taken)]:
            taken.append((n, state["w"]))

    episodes = rollout(base, frames, seed0, nworlds, behaviour, learn)
    data = {k: np.concatenate(v) for k, v in out.items()}
    data["episodes"] = episodes
    return {"snapshots": taken, "updates": state["updates"], "data": data}


def fly(agent, task: str, seeds, nworlds: int) -> list[dict]:
    """Records of ``agent`` on ``task``, one episode per seed (batched worlds)."""
    from suite.batched.vector import VectorLanding

    return VectorLanding(task, min(nworlds, len(seeds))).run(agent, list(seeds))


def summary(records: list[dict], reference: list[dict] | None = None, seed: int = 0) -> dict:
    """Mean radial error (mm) with its bootstrap 95 % interval (2,000 resamples), the landed
    fraction and, with ``reference`` (records of the same seeds), the mean paired difference
    records minus reference (mm) with its bootstrap 95 % interval.
    """
    from suite.stats import bootstrap

    def mean_ci(x):
        lo, hi = bootstrap(lambda i: x[i].mean(axis=1), [(len(x), (len(x),))], 2000, seed)
        return float(x.mean()), lo, hi

    e = np.array([r["radial_error_m"] for r in records]) * 1e3
    out = dict(zip(("mean_mm", "lo_mm", "hi_mm"), mean_ci(e), strict=True))
    out["landed"] = float(np.mean([r["outcome"] == "landed" for r in records]))
    if reference is not None:
        if [r["seed"] for r in reference] != [r["seed"] for r in records]:
            raise ValueError("paired records must have the same seeds in the same order")
        d = e - np.array([r["radial_error_m"] for r in reference]) * 1e3
        out.update(zip(("diff_mm", "diff_lo_mm", "diff_hi_mm"), mean_ci(d), strict=True))
    return out


def lspi_agent(base, w):
    """The batched crazyland agent flying the greedy policy of ``w``."""
    from baselines.sac.policy import SACAgent

    agent = SACAgent(LSPIPolicy(base, w))
    agent.name = "lspi"
    return agent


def offline_candidates(args, base) -> list[tuple[str, np.ndarray | None]]:
    """The prior and every LSPI iteration of every ridge on one collected batch (printed
    costs); (label, weights) pairs, weights None for the prior.
    """
    rng = np.random.default_rng(args.seed)
    t0, c0 = time.perf_counter(), time.process_time()
    data = collect(base, args.frames, args.sigma, args.collect_seed, args.worlds, rng)
    t1, c1 = time.perf_counter(), time.process_time()
    print(
        f"collection: {args.frames} frames, {data['episodes']} episodes ended, "
        f"{t1 - t0:.1f} s wall, {c1 - c0:.1f} s CPU"
    )
    candidates: list[tuple[str, np.ndarray | None]] = [("prior (u = 0)", None)]
    for ridge in args.ridges:
        t2, c2 = time.perf_counter(), time.process_time()
        ws = lspi(data["f"], data["u"], data["r"], data["f_next"], data["boot"],
                  args.iterations, GAMMA, ridge)  # fmt: skip
        t3, c3 = time.perf_counter(), time.process_time()
        print(
            f"fitting ridge {ridge:g}, {args.iterations} iterations: {t3 - t2:.2f} s wall, "
            f"{c3 - c2:.2f} s CPU"
        )
        candidates += [(f"ridge {ridge:g} it {i + 1}", w) for i, w in enumerate(ws)]
    return candidates


def online_candidates(args, base) -> list[tuple[str, np.ndarray | None]]:
    """The prior and, for every ridge, the snapshots of one online LSPI run (:func:`olspi`,
    the same exploration seed for every ridge; printed costs).
    """
    candidates: list[tuple[str, np.ndarray | None]] = [("prior (u = 0)", None)]
    start = args.sigma if args.explore == "gauss" else args.epsilon
    for ridge in args.ridges:
        rng = np.random.default_rng(args.seed)
        t0, c0 = time.perf_counter(), time.process_time()
        run = olspi(base, args.frames, args.update_every, ridge, args.explore, start,
                    args.decay, args.collect_seed, args.worlds, rng)  # fmt: skip
        t1, c1 = time.perf_counter(), time.process_time()
        print(
            f"online ridge {ridge:g}: {args.frames} transitions, {run['data']['episodes']} "
            f"episodes ended, {run['updates']} updates, {t1 - t0:.1f} s wall, "
            f"{c1 - c0:.1f} s CPU"
        )
        candidates += [
            (f"online ridge {ridge:g} at {n}", w) for n, w in run["snapshots"] if w is not None
        ]
    return candidates


def run_study(args) -> dict:
    """Learn (offline or online), validate and evaluate (see the module docstring); the
    printed figures.
    """
    from baselines import AgentContext, make_agent
    from baselines.sac import PRETRAINED
    from baselines.sac.policy import NumpyPolicy

    base = NumpyPolicy.load(PRETRAINED)
    candidates = online_candidates(args, base) if args.online else offline_candidates(args, base)
    val_seeds = range(7_000_000, 7_000_000 + args.val_episodes)
    scores = []
    for label, w in candidates:
        per = [summary(fly(lspi_agent(base, w), t, val_seeds, args.worlds)) for t in TASKS]
        scores.append(float(np.mean([p["mean_mm"] for p in per])))
        print(
            f"validation {label}: "
            + ", ".join(
                f"{t} {p['mean_mm']:.2f} mm landed {p['landed']:.2f}"
                for t, p in zip(TASKS, per, strict=True)
            )
        )
    best = int(np.argmin(np.where(np.isnan(scores), np.inf, scores)))  # a NaN score never wins
    label, w_best = candidates[best]
    print(f"chosen: {label}")
    seeds = range(args.eval_seed, args.eval_seed + args.episodes)
    agents: dict = {"prior (u = 0)": None}  # flown once, as the paired reference
    if best != 0:
        agents[f"lspi ({label})"] = lambda: lspi_agent(base, w_best)
    for name in args.compare:
        agents[name] = lambda name=name: make_agent(name, AgentContext(task=None))
    table = {}
    prior = {t: fly(lspi_agent(base, None), t, seeds, args.worlds) for t in TASKS}
    print(
        f"{'agent':<34} {'task':<13} {'mean mm':>8} {'95 % CI':>17} {'landed':>7} "
        f"{'minus prior mm':>15} {'95 % CI':>17}"
    )
    for name, make in agents.items():
        for t in TASKS:
            recs = prior[t] if make is None else fly(make(), t, seeds, args.worlds)
            s = summary(recs, prior[t])
            table[(name, t)] = s
            print(
                f"{name:<34} {t:<13} {s['mean_mm']:8.2f} "
                f"[{s['lo_mm']:7.2f}, {s['hi_mm']:7.2f}] {s['landed']:7.2f} "
                f"{s['diff_mm']:+15.2f} [{s['diff_lo_mm']:+7.2f}, {s['diff_hi_mm']:+7.2f}]"
            )
    return {"candidates": candidates, "chosen": best, "table": table, "validation_mm": scores}


TASKS = ("land_calm", "land_extreme")


#: options that only one of the two learners reads, and their defaults
_ONLINE_ONLY = {"update_every": 50, "explore": "epsilon", "epsilon": 1.0, "decay": 0.9}
_OFFLINE_ONLY = {"iterations": 8}


#: the options whose default depends on the learner: flag, type, help
_LEARNER_OPTIONS = (
    ("--sigma", float, "exploration u ~ N(0, sigma) (offline, and online --explore gauss; 0.5)"),
    ("--iterations", int, "LSPI iterations (offline; 8)"),
    ("--update-every", int, "online: transitions between policy updates (50)"),
    ("--epsilon", float, "online, --explore epsilon: the starting exploration probability (1.0)"),
    ("--decay", float, "online: the exploration's factor per 1,000 transitions, in (0, 1] (0.9)"),
)


def _flag(key: str) -> str:
    return "--frames (--transitions)" if key == "frames" else "--" + key.replace("_", "-")


def flyable_agents() -> list[str]:
    """The agents ``--compare`` takes: those built with no task, airframe or error model and
    flown on the task's own observations (not the ``+corr`` agents, not the oracle).
    """
    from baselines import AGENTS
    from baselines.correction import SUFFIX

    return [a for a, spec in AGENTS.items() if not spec.task_kwargs and not a.endswith(SUFFIX)]


def _check_numbers(ap, args) -> None:
    """Refuses, via ``ap.error``, a --sigma or --ridges value that is not finite or not
    positive (a ridge of 0 is allowed: plain LSTDQ), and seeds outside 0 .. 2^32 - 1 (numpy's
    generators take no negative seed; every episode's seed must fit in 32 bits).
    """
    try:
        args.ridges = [float(x) for x in args.ridges.split(",") if x]
    except ValueError:
        ap.error(f"--ridges must be comma-separated numbers, got {args.ridges!r}")
    if not args.ridges or not all(math.isfinite(r) and r >= 0 for r in args.ridges):
        ap.error(f"--ridges: each must be a finite number >= 0 (at least one), got {args.ridges}")
    if not (math.isfinite(args.sigma) and args.sigma > 0):
        ap.error(
            f"--sigma must be a finite number > 0 (the exploration's spread), got {args.sigma:g}"
        )
    # every world starts an episode, and each frame ends at most one
    episodes = {"seed": 1, "collect_seed": args.frames + args.worlds, "eval_seed": args.episodes}
    for key, count in episodes.items():
        v = getattr(args, key)
        if not 0 <= v <= SEED_MAX - count + 1:
            ap.error(
                f"{_flag(key)} must be in 0 .. {SEED_MAX - count + 1} (its {count} seed(s) "
                f"end at most at 2^32 - 1, the largest seed), got {v}"
            )


def parse_args(argv=None):
    """The study's command line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a few-second smoke run")
    ap.add_argument("--online", action="store_true", help="online LSPI instead of offline")
    ap.add_argument(
        "--frames", "--transitions", dest="frames", type=int, default=40_000,
        help="transitions collected (offline) or flown while learning (online)",
    )  # fmt: skip
    for flag, kind, text in _LEARNER_OPTIONS:
        ap.add_argument(flag, type=kind, default=None, help=text)
    ap.add_argument(
        "--explore", choices=("epsilon", "gauss"), default=None,
        help="online: epsilon-greedy with uniform u, or gauss: greedy u + N(0, sigma) (epsilon)",
    )  # fmt: skip
    ap.add_argument(
        "--ridges", default="1e-3,1e-1,10", help="ridges per transition (comma-separated)"
    )
    ap.add_argument("--seed", type=int, default=0, help="the exploration noise's seed")
    ap.add_argument("--collect-seed", type=int, default=9_000_000, help="first task seed")
    ap.add_argument("--val-episodes", type=int, default=25, help="per task, seeds 7000000..")
    ap.add_argument("--episodes", type=int, default=100, help="evaluation episodes per task")
    ap.add_argument("--eval-seed", type=int, default=0, help="first evaluation seed")
    ap.add_argument("--worlds", type=int, default=50, help="batched worlds")
    ap.add_argument("--compare", default="sac,pd_dob,dslpid", help="agents flown alongside")
    args = ap.parse_args(argv)
    unused = _OFFLINE_ONLY if args.online else _ONLINE_ONLY
    for key in unused:
        if getattr(args, key) is not None:
            hint = "the offline study only (drop --online)" if args.online else "--online only"
            ap.error(f"{_flag(key)} applies to {hint}")
    if args.online and args.explore in (None, "epsilon") and args.sigma is not None:
        ap.error("--sigma applies to --explore gauss or the offline study, not --explore epsilon")
    for key, default in {**_ONLINE_ONLY, **_OFFLINE_ONLY, "sigma": 0.5}.items():
        if getattr(args, key) is None:
            setattr(args, key, default)
    args.compare = [a for a in args.compare.split(",") if a]
    flyable = flyable_agents()
    unknown = [a for a in args.compare if a not in flyable]
    if unknown:
        ap.error(f"--compare: cannot fly {', '.join(unknown)}; it takes {', '.join(flyable)}")
    for key in ("frames", "iterations", "update_every", "val_episodes", "episodes", "worlds"):
        if getattr(args, key) < 1:
            ap.error(f"{_flag(key)} must be at least 1")
    _check_numbers(ap, args)
    if not 0.0 <= args.epsilon <= 1.0:
        ap.error(f"--epsilon must be a probability in [0, 1], got {args.epsilon:g}")
    if not 0.0 < args.decay <= 1.0:
        ap.error(f"--decay must be in (0, 1] (a factor per 1,000 transitions), got {args.decay:g}")
    if args.quick:  # smaller than any checked value: the checks above still hold
        args.frames, args.iterations, args.val_episodes = 2_000, 2, 2
        args.episodes, args.worlds, args.compare = 2, 20, []
        args.ridges = args.ridges[:1]
    return args


def main(argv=None) -> dict:
    """``python -m leaderboard.studies.lspi``: the study; returns its figures."""
    return run_study(parse_args(argv))


if __name__ == "__main__":
    main()
