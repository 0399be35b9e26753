"""Every baseline as a torchrl policy on the torchrl-wrapped tasks (:mod:`baselines.torchrl_env`).

    env = make_torchrl_env("land_strong", seed=3)
    td = env.rollout(500, make_torchrl_policy("dslpid"), break_when_any_done=True)

- :func:`dslpid_policy`: the straight-to-target baseline as a ``TensorDictModule`` in torch
  (``action = fraction * (target - position)``, batched like any torch module);
- :func:`pd_policy`: the classical reference ``pd`` (:mod:`baselines.pd`) in torch, computed in
  float64 like the numpy agent (``action = g (target - position) - h velocity``);
- :class:`DisturbanceObserverPolicy`: ``pd_dob`` (:mod:`baselines.pd_dob`) through
  :class:`AgentPolicy` on its observation keys (one disturbance estimate per row, restarted
  where ``is_init``), in float64 like the numpy agent, the action in the observation's dtype;
- :func:`sac_policy`: a SAC checkpoint on the torch path: the same actor module that training
  uses, in deterministic mode (an ensemble's: the mean u of its members' actors), followed by
  the checkpoint's action map;
- :class:`AgentPolicy`: any registered crazyland agent (``reset``/``act`` on observation dicts),
  e.g. the ``+corr`` agents, called with numpy arrays; it resets the agent (each row's world of
  a batched tensordict) on ``is_init``.

:func:`make_torchrl_policy` picks the torch module where there is one (dslpid, pd, sac),
:class:`DisturbanceObserverPolicy` for pd_dob, else ``AgentPolicy``.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential

from baselines.features import OBSERVATION_SHAPES

OBS_KEYS = tuple(OBSERVATION_SHAPES)


class AgentPolicy(TensorDictModuleBase):
    """A crazyland agent (numpy ``reset``/``act`` on observation dicts) as a torchrl policy
    writing ``action``.

    An unbatched tensordict is the agent's single path: ``reset(obs)`` where ``is_init`` is
    set, then ``act(obs)``. A tensordict with batch dimensions (the batched torchrl env) is the
    agent's batched path, one world per row: ``reset(obs_i, world=i)`` for each row i where
    ``is_init`` is set, then ``act(obs, worlds=rows)``, so every world keeps its own state
    (:mod:`suite.batched.vector` drives agents the same way). The observations go to the agent
    in float64; the action comes back in the observation's dtype.
    """

    def __init__(self, agent, keys=OBS_KEYS):
        super().__init__()
        self.agent = agent
        self.obs_keys = list(keys)
        self.in_keys = [*self.obs_keys, "is_init"]
        self.out_keys = ["action"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        init = tensordict.get("is_init", None)
        if init is None:
            raise ValueError(
                f"the {getattr(self.agent, 'name', 'agent')} policy needs is_init (episode "
                "starts) in the tensordict: wrap the env with torchrl's InitTracker, as "
                "make_torchrl_env and make_vector_torchrl_env do"
            )
        ref = tensordict.get(self.obs_keys[0])
        lead = tuple(tensordict.batch_size)
        obs = {
            k: tensordict.get(k).detach().cpu().numpy().astype(np.float64) for k in self.obs_keys
        }
        starts = init.detach().cpu().numpy().reshape(-1)
        if not lead:
            if bool(starts.any()):
                self.agent.reset(obs)
            a = np.asarray(self.agent.act(obs))
        else:
            if not getattr(self.agent, "batched", False):
                raise ValueError(
                    f"the {getattr(self.agent, 'name', 'agent')} agent has no batched path "
                    "(reset(obs, world=i), act(obs, worlds=rows)): run it on the one-world "
                    "torchrl env"
                )
            rows = {k: v.reshape(-1, *v.shape[len(lead) :]) for k, v in obs.items()}
            for i in np.flatnonzero(starts):
                self.agent.reset({k: v[i] for k, v in rows.items()}, world=int(i))
            n = len(starts)
            a = np.asarray(self.agent.act(rows, worlds=np.arange(n))).reshape(*lead, -1)
        tensordict.set("action", torch.as_tensor(a, device=ref.device).to(ref.dtype))
        return tensordict


def dslpid_policy(fraction: float = 0.5) -> TensorDictModule:
    """The ``dslpid`` baseline in torch: half of the remaining believed distance per step."""
    from baselines.dslpid import StraightToTarget

    StraightToTarget(fraction)  # validates the fraction as the numpy agent does

    def forward(position, target):
        return fraction * (target - position)

    return TensorDictModule(forward, in_keys=["position", "target"], out_keys=["action"])


def pd_policy(kp=None, kv=None, kz=None, kvz=None) -> TensorDictModule:
    """The classical reference ``pd`` in torch (default: its tuned gains), in float64 as the
    numpy agent computes, the action in the observation's dtype.
    """
    agent = _pd_agent(kp, kv, kz, kvz)  # validates the gains as the numpy agent does
    gains = torch.as_tensor(agent.gains, dtype=torch.float64)
    damping = torch.as_tensor(agent.damping, dtype=torch.float64)

    def forward(position, velocity, target):
        g, h = gains.to(position.device), damping.to(position.device)
        a = g * (target.double() - position.double()) - h * velocity.double()
        return a.to(position.dtype)

    return TensorDictModule(
        forward, in_keys=["position", "velocity", "target"], out_keys=["action"]
    )


def _pd_agent(kp, kv, kz, kvz):
    from baselines import pd

    return pd.LinearLanding(
        pd.KP_PER_S if kp is None else kp,
        pd.KV_S if kv is None else kv,
        pd.KZ if kz is None else kz,
        pd.KVZ_S if kvz is None else kvz,
    )


class DisturbanceObserverPolicy(AgentPolicy):
    """``pd_dob`` as a torchrl policy writing ``action``: :class:`AgentPolicy` on the agent's
    observation keys, its disturbance estimate restarted where ``is_init`` is set (the
    :class:`~torchrl.envs.transforms.InitTracker` of the torchrl-wrapped tasks), one estimate
    per row of a batched tensordict.
    """

    OBS = ("position", "velocity", "target", "euler", "rotor_speeds")

    def __init__(self, agent=None):
        from baselines import pd_dob

        super().__init__(agent if agent is not None else pd_dob.make(None), keys=self.OBS)


class MeanU(torch.nn.Module):
    """An ensemble's deterministic u from the features: (tanh(loc_0) + ... + tanh(loc_{K-1}))
    / K, summed in member order (each member an actor's MLP and parameter extractor).
    """

    def __init__(self, nets):
        super().__init__()
        self.nets = torch.nn.ModuleList(nets)

    def forward(self, observation):
        u = None
        for net in self.nets:
            uk = torch.tanh(net(observation)[0])
            u = uk if u is None else u + uk
        return u / len(self.nets)


def sac_policy(checkpoint=None) -> TensorDictSequential:
    """A SAC checkpoint (default: the shipped one) as a deterministic torch policy; an
    ensemble's (:mod:`baselines.sac.ensemble`) acts on the mean of its members' u.
    """
    from torchrl.envs.utils import ExplorationType

    from baselines.sac import PRETRAINED, utils
    from baselines.sac import checkpoint as ckpt
    from baselines.sac.policy import NumpyPolicy, member_prefix

    manifest = ckpt.read_manifest(checkpoint or PRETRAINED)
    tensors = ckpt.read_tensors(manifest, ckpt.POLICY_FILE)
    checked = NumpyPolicy(manifest, tensors)  # every consistency check of the numpy path
    net = manifest["network"]
    dist = checked.norm.disturbance
    cfg = {
        "network": {"hidden": list(net["hidden"]), "activation": net["activation"]},
        "features": {"disturbance_tau_s": 0.0 if dist is None else dist.tau_s},
    }
    actors = []
    for k in range(checked.members):
        prefix = member_prefix(k, checked.members)
        actor = utils.make_actor(cfg, interaction=ExplorationType.DETERMINISTIC)
        utils.load_actor_tensors(
            actor, {n[len(prefix) :]: t for n, t in tensors.items() if n.startswith(prefix)}
        )
        actor.eval()
        actors.append(actor)
    if len(actors) == 1:
        return utils.make_policy(actors[0], checked.action_map, checked.norm)
    mean_u = TensorDictModule(
        MeanU([a.module[0].module for a in actors]), in_keys=["observation"], out_keys=["u"]
    )
    return TensorDictSequential(mean_u, utils.make_action_map(checked.action_map, checked.norm))


def make_torchrl_policy(name: str, context=None):
    """The torchrl policy of a registered agent (torch modules for dslpid, pd and sac)."""
    import baselines

    context = context or baselines.AgentContext()
    if name == "dslpid":
        return dslpid_policy()
    if name == "pd":
        return pd_policy()
    if name == "pd_dob":
        return DisturbanceObserverPolicy(baselines.make_agent(name, context))
    if name == "sac":
        return sac_policy(context.checkpoint)
    return AgentPolicy(baselines.make_agent(name, context))
