"""The SAC recipe's parts as small ``make_*`` functions (torchrl's sota-implementations style).

``make_environment`` the torchrl-wrapped task (:mod:`baselines.torchrl_env`) with the config's
one training override (per-episode w_max), ``make_parallel_environment`` ``collector.envs`` of
them; ``make_norm_and_action_map`` the feature normalisation and action map of the task;
``make_sac_agent`` the actor and one critic: ``make_actor`` the TanhNormal
``ProbabilisticActor`` writing u in [-1, 1]^3, ``make_critic`` one Q network (``SACLoss`` makes
the twin); ``make_action_map`` the module u -> position difference (with the near-target
rescaling), ``make_policy`` actor then action map; ``make_loss_module`` ``SACLoss`` with its
value estimator and the ``SoftUpdate`` of the target critics; ``make_replay_buffer`` uniform
replay on tensordict storage (prioritized replay needs torchrl's compiled extension, which does
not load with torch 2.13); ``make_collector`` torchrl's ``Collector``; ``make_sac_optimizer``
Adam for actor, critics and temperature; ``make_logger`` the TensorBoard writer.

Configuration: :mod:`baselines.sac.config` (torch-free) reads, merges and checks it;
:func:`load_config`, :func:`check_config`, :class:`ConfigError` and the rest are re-exported here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import Bounded, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler
from torchrl.envs.utils import ExplorationType
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from baselines.features import (
    ACTION_DIM,
    DISTURBANCE_NAMES,
    N_FEATURES,
    ActionMap,
    FeatureNorm,
    disturbance_of,
    to_action,
)
from baselines.sac.config import (
    CONFIG_PATH,
    ConfigError,
    action_map,
    actor_hidden,
    check_config,
    config_differences,
    load_config,
    with_defaults,
)
from baselines.torchrl_env import N_PRIVILEGED, PRIVILEGED_KEY, default_norm, make_torchrl_env

__all__ = [
    "CONFIG_PATH",
    "ConfigError",
    "action_map",
    "actor_hidden",
    "check_config",
    "config_differences",
    "load_config",
    "with_defaults",
]

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}
#: what the replay buffer keeps of each transition
BUFFER_KEYS = (
    "observation",
    "u",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
)


def privileged(cfg: dict) -> bool:
    """Whether the critics read the privileged input (``[critic] privileged``)."""
    return bool(cfg.get("critic", {}).get("privileged", False))


def buffer_keys(cfg: dict) -> tuple:
    """What the replay buffer keeps: :data:`BUFFER_KEYS`, and with a privileged critic its
    input at both ends of the transition.
    """
    if not privileged(cfg):
        return BUFFER_KEYS
    return (*BUFFER_KEYS, PRIVILEGED_KEY, ("next", PRIVILEGED_KEY))


#: the root key of an n-step transition's step count (torchrl's value estimators read it and
#: discount the bootstrap by gamma ** steps)
STEPS_KEY = "steps_to_next_obs"


def n_step_transitions(batch, n: int, gamma: float):
    """The buffer entries of a collector batch with n-step returns (a pure function).

    For each step t of each environment (``batch`` is (T,) or (envs, T), time last) the
    transition keeps its ``observation`` and ``u`` and gets, over the m = min(n, steps to the
    episode's end, steps left in the batch) steps from t on,

        reward = sum_{k < m} gamma^k r_{t+k},   next observation, done, terminated of step
        t + m - 1,   steps_to_next_obs = m

    so the target r + gamma^m Q(next) is the m-step return (the window stops at a done step and
    never crosses into the next episode). Returns a (envs * T,) tensordict of
    :data:`BUFFER_KEYS` and :data:`STEPS_KEY` (and the privileged critic input at t and at
    t + m - 1 when the batch has it).
    """
    from tensordict import TensorDict

    priv = (PRIVILEGED_KEY, ("next", PRIVILEGED_KEY)) if PRIVILEGED_KEY in batch.keys() else ()
    td = batch.select(*BUFFER_KEYS, *priv)
    if td.ndim == 1:
        td = td.unsqueeze(0)
    envs, steps = td.shape
    reward = td.get(("next", "reward"))
    done = td.get(("next", "done")).reshape(envs, steps)
    t = torch.arange(steps).expand(envs, steps)
    rows = torch.arange(envs).reshape(-1, 1).expand(envs, steps)
    total = torch.zeros_like(reward)
    last = t.clone()
    alive = torch.ones((envs, steps), dtype=torch.bool)
    for k in range(int(n)):
        idx = t + k
        valid = alive & (idx < steps)
        at = idx.clamp(max=steps - 1)
        total = total + torch.where(valid[..., None], reward[rows, at] * gamma**k, 0.0)
        last = torch.where(valid, idx, last)
        alive = valid & ~done[rows, at]
    nxt = td.get("next")
    out = TensorDict(
        {
            "observation": td.get("observation"),
            "u": td.get("u"),
            "next": {
                "observation": nxt.get("observation")[rows, last],
                "reward": total,
                "done": nxt.get("done")[rows, last],
                "terminated": nxt.get("terminated")[rows, last],
            },
            STEPS_KEY: (last - t + 1).reshape(envs, steps, 1).to(reward.dtype),
        },
        batch_size=[envs, steps],
    )
    if PRIVILEGED_KEY in td.keys():
        out.set(PRIVILEGED_KEY, td.get(PRIVILEGED_KEY))
        out.set(("next", PRIVILEGED_KEY), nxt.get(PRIVILEGED_KEY)[rows, last])
    return out.reshape(-1)


def task_kwargs(cfg: dict) -> dict:
    """The task's settings that training overrides: only the per-episode w_max draw."""
    rng = cfg["env"]["w_max_range_per_s"]
    return {"w_max_range_per_s": (float(rng[0]), float(rng[1]))} if rng else {}


def drift_scale_range(cfg: dict) -> tuple[float, float] | None:
    """The per-episode drift draw's size-scale range (``env.drift_scale_range``), or None when
    it is off ([0, 0]: the task's own estimator).
    """
    lo, hi = (float(x) for x in cfg["env"]["drift_scale_range"])
    return None if hi == 0.0 else (lo, hi)


def train_task_kwargs(cfg: dict) -> dict:
    """The task keyword arguments of the training environments: :func:`task_kwargs` and, with
    ``env.drift_scale_range`` on, the per-episode drifting belief
    (:class:`suite.drift.EpisodeAirframeEstimator`). Evaluation never builds them.
    """
    out = task_kwargs(cfg)
    scales = drift_scale_range(cfg)
    if scales is not None:
        from suite.drift import EpisodeAirframeEstimator

        out["estimator"] = EpisodeAirframeEstimator(scales)
    return out


def n_features(cfg: dict) -> int:
    """The networks' feature count: 18, plus the disturbance estimate's 2 when configured."""
    on = float(cfg.get("features", {}).get("disturbance_tau_s", 0.0)) > 0
    return N_FEATURES + (len(DISTURBANCE_NAMES) if on else 0)


# ---- the make_* functions ----
def make_feature_norm(cfg: dict, task: str | None = None) -> FeatureNorm:
    """The feature normalisation of the config's task (``[features]``: the disturbance
    estimate's time constant, 0 for none, and scale).
    """
    import suite

    f = cfg["features"]
    return default_norm(
        suite.load("crazyflie", task or cfg["env"]["task"]),
        disturbance_tau_s=float(f["disturbance_tau_s"]),
        disturbance_scale_m_s2=float(f["disturbance_scale_m_s2"]),
    )


def make_environment(
    cfg: dict, seed: int | None = None, task: str | None = None, train: bool = True
):
    """The torchrl env of the config's task (training: with the per-episode w_max draw and
    the training reward's transform, :mod:`baselines.sac.train_reward`).
    """
    env = make_torchrl_env(
        task or cfg["env"]["task"],
        task_kwargs=train_task_kwargs(cfg) if train else None,
        seed=seed,
        norm=make_feature_norm(cfg, task),
        reward_scale=cfg["env"]["reward_scale"],
        privileged=train and privileged(cfg),
    )
    return with_train_reward(cfg, env) if train else env


def with_train_reward(cfg: dict, env):
    """The env with the config's training-reward transform appended (unchanged for "task")."""
    from baselines.sac.train_reward import make_train_reward

    t = make_train_reward(cfg)
    if t is not None:
        env.append_transform(t)
    return env


def _env_factory(cfg: dict, seed: int | None):
    """What each ParallelEnv worker calls (picklable: a module function and plain data)."""
    return make_environment(cfg, seed=seed)


def make_parallel_environment(cfg: dict, seed: int | None = None):
    """``collector.envs`` training environments: with 1, :func:`make_environment`; with more
    and ``collector.env_kind = "batched"``, one torchrl env of that many worlds stepped together
    in this process on ``collector.threads`` MuJoCo threads
    (:mod:`baselines.torchrl_vector_env`); with ``"parallel"``, torchrl's
    :class:`~torchrl.envs.ParallelEnv` with one worker process per environment, each the same
    transformed env (``set_seed(seed)`` seeds worker k with torchrl's k-th seed after
    ``seed``). Either way the per-episode w_max draw of the config applies and the episodes
    are reproducible from the seed.
    """
    n = int(cfg["collector"]["envs"])
    if n == 1:
        return make_environment(cfg, seed=seed)
    if cfg["collector"]["env_kind"] == "batched":
        from baselines.torchrl_vector_env import make_vector_torchrl_env

        env = make_vector_torchrl_env(
            cfg["env"]["task"],
            n,
            nthread=cfg["collector"]["threads"],
            task_kwargs=train_task_kwargs(cfg),
            seed=seed,
            norm=make_feature_norm(cfg),
            reward_scale=cfg["env"]["reward_scale"],
            privileged=privileged(cfg),
        )
        return with_train_reward(cfg, env)
    import functools

    from torchrl.envs import EnvCreator, ParallelEnv

    env = ParallelEnv(
        n, EnvCreator(functools.partial(_env_factory, cfg, None)), mp_start_method="fork"
    )
    if seed is not None:
        env.set_seed(int(seed))
    return env


def _mlp(cfg: dict, inputs: int, outputs: int, hidden: list[int] | None = None) -> MLP:
    cells = list(cfg["network"]["hidden"] if hidden is None else hidden)
    return MLP(
        in_features=inputs,
        out_features=outputs,
        num_cells=cells,
        activation_class=ACTIVATIONS[cfg["network"]["activation"]],
    )


def make_actor(
    cfg: dict, interaction: ExplorationType = ExplorationType.RANDOM
) -> ProbabilisticActor:
    """The actor: features -> (loc, scale) -> TanhNormal on [-1, 1]^3, sampled into ``u``.

    ``interaction`` is the default when no exploration type is set; DETERMINISTIC gives
    u = tanh(loc).
    """
    init_scale = float(cfg["network"].get("init_scale", 1.0))
    net = nn.Sequential(
        _mlp(cfg, n_features(cfg), 2 * ACTION_DIM, actor_hidden(cfg)),
        NormalParamExtractor(scale_mapping=f"biased_softplus_{init_scale}", scale_lb=1e-4),
    )
    if cfg["network"].get("zero_last", False):
        # the last layer starts at zero: loc = 0 (u = 0, the prior alone), scale = init_scale
        last = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        out_keys=["u"],
        spec=Bounded(-1.0, 1.0, (ACTION_DIM,)),
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0, "tanh_loc": False},
        default_interaction_type=interaction,
        return_log_prob=False,
    )


def make_action_map(amap: ActionMap, norm: FeatureNorm | None = None) -> TensorDictModule:
    """The action map: u -> ``action`` (position difference, m) from the believed position
    and velocity, and (``kd_s2`` > 0) the disturbance estimate read back from the features.
    """

    def forward(u, position, target, velocity, observation):
        dist = None if norm is None else disturbance_of(observation, norm, xp=torch)
        return to_action(
            u, position, target, amap, xp=torch, velocity_m_s=velocity, disturbance_m_s2=dist
        )

    return TensorDictModule(
        forward,
        in_keys=["u", "position", "target", "velocity", "observation"],
        out_keys=["action"],
    )


def make_policy(
    actor: ProbabilisticActor, amap: ActionMap, norm: FeatureNorm | None = None
) -> TensorDictSequential:
    """The acting policy on the torchrl env: actor, then the action map (``norm``: the
    features' normalisation, needed when the map reads the disturbance estimate).
    """
    return TensorDictSequential(actor, make_action_map(amap, norm))


def critic_in_keys(cfg: dict) -> list[str]:
    """The critic's inputs: the actor's features and u, and with ``[critic] privileged`` the
    privileged input between them (the actor never reads it).
    """
    return ["observation", PRIVILEGED_KEY, "u"] if privileged(cfg) else ["observation", "u"]


def make_critic(cfg: dict) -> ValueOperator:
    """Q(features[, privileged], u): one critic; SACLoss keeps two independent copies (twin Q)."""
    extra = N_PRIVILEGED if privileged(cfg) else 0
    return ValueOperator(
        _mlp(cfg, n_features(cfg) + extra + ACTION_DIM, 1),
        in_keys=critic_in_keys(cfg),
        out_keys=["state_action_value"],
    )


def make_sac_agent(cfg: dict) -> tuple[ProbabilisticActor, ValueOperator]:
    """The actor and one critic, initialised from torch's generator (actor first).

    Args:
        cfg: the training config (``network`` table).

    Returns:
        (actor, critic): the stochastic actor writing ``u`` and the Q network.
    """
    actor = make_actor(cfg)
    critic = make_critic(cfg)
    return actor, critic


def make_norm_and_action_map(cfg: dict, env) -> tuple[FeatureNorm, ActionMap]:
    """The feature normalisation and action map of the training task.

    Args:
        cfg: the training config.
        env: the training env; with ``collector.envs`` > 1 a single env of the task is made
            to read them from.

    Returns:
        (norm, amap): the observation features' normalisation and the u -> action map.
    """
    probe = env if int(cfg["collector"]["envs"]) == 1 else make_environment(cfg)
    norm = feature_norm_of(probe)
    amap = action_map(cfg, float(probe.action_spec.space.high.max()))
    return norm, amap


def make_loss_module(cfg: dict, actor, critic) -> tuple[SACLoss, SoftUpdate]:
    """``SACLoss`` (twin Q, learned temperature) on the actor and critic, and its target update.

    Args:
        cfg: the training config (``optim`` table).
        actor: the actor of :func:`make_actor`.
        critic: the critic of :func:`make_critic` (copied twice by the loss).

    Returns:
        (loss, target_updater): the loss module and the ``SoftUpdate`` of its target critics.
    """
    o = cfg["optim"]
    target_entropy = o["target_entropy"]
    if target_entropy != "auto":
        target_entropy = float(target_entropy)
    loss = SACLoss(
        actor_network=actor,
        qvalue_network=critic,
        num_qvalue_nets=2,
        loss_function=o["loss_function"],
        delay_actor=False,
        delay_qvalue=True,
        alpha_init=float(o["alpha_init"]),
        target_entropy=target_entropy,
        action_spec=Bounded(-1.0, 1.0, (ACTION_DIM,)),
    )
    loss.set_keys(action="u")
    loss.make_value_estimator(gamma=float(o["gamma"]))
    return loss, SoftUpdate(loss, tau=float(o["tau"]))


def make_replay_buffer(cfg: dict) -> TensorDictReplayBuffer:
    """Uniform replay of ``replay.size`` transitions, sampled ``optim.batch_size`` at a time."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg["replay"]["size"])),
        sampler=RandomSampler(),
        batch_size=int(cfg["optim"]["batch_size"]),
    )


def make_collector(cfg: dict, env, policy) -> Collector:
    """The torchrl Collector; the training loop stops it at its episode or frame budget."""
    return Collector(
        env,
        policy,
        frames_per_batch=int(cfg["collector"]["frames_per_batch"]),
        total_frames=-1,
        exploration_type=ExplorationType.RANDOM,
    )


def make_sac_optimizer(cfg: dict, loss: SACLoss) -> dict[str, torch.optim.Optimizer]:
    """Adam for the actor (``optim.actor_lr``), the critics and the temperature (``optim.lr``).

    Returns:
        Name (``actor``, ``critic``, ``alpha``) -> optimiser, in that order.
    """
    lr = float(cfg["optim"]["lr"])
    actor_lr = float(cfg["optim"]["actor_lr"]) or lr
    return {
        "actor": torch.optim.Adam(
            list(loss.actor_network_params.flatten_keys().values()), lr=actor_lr
        ),
        "critic": torch.optim.Adam(list(loss.qvalue_network_params.flatten_keys().values()), lr=lr),
        "alpha": torch.optim.Adam([loss.log_alpha], lr=lr),
    }


def make_logger(run_dir: Path):
    """A TensorBoard ``SummaryWriter`` on ``RUN_DIR/tb``, or None without tensorboard."""
    import importlib.util

    if importlib.util.find_spec("tensorboard") is None:
        return None
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(Path(run_dir) / "tb"))


# ---- weights <-> numpy ----
def actor_linears(actor: ProbabilisticActor) -> list[nn.Linear]:
    """The actor network's linear layers, input first."""
    mlp = actor.module[0].module[0]
    return [m for m in mlp.modules() if isinstance(m, nn.Linear)]


def actor_tensors(actor: ProbabilisticActor) -> dict[str, np.ndarray]:
    """The actor's weights under the policy file's names (layer{i}.weight / .bias, float32)."""
    out = {}
    for i, lin in enumerate(actor_linears(actor)):
        out[f"layer{i}.weight"] = lin.weight.detach().cpu().numpy().astype(np.float32).copy()
        out[f"layer{i}.bias"] = lin.bias.detach().cpu().numpy().astype(np.float32).copy()
    return out


def load_actor_tensors(actor: ProbabilisticActor, tensors: dict[str, np.ndarray]) -> None:
    """Copies policy-file tensors (:func:`actor_tensors` names) into the actor's layers."""
    with torch.no_grad():
        for i, lin in enumerate(actor_linears(actor)):
            lin.weight.copy_(torch.from_numpy(tensors[f"layer{i}.weight"]))
            lin.bias.copy_(torch.from_numpy(tensors[f"layer{i}.bias"]))


def feature_norm_of(env) -> FeatureNorm:
    """The feature normalisation of a torchrl-wrapped task."""
    from baselines.torchrl_env import feature_norm

    return feature_norm(env)
