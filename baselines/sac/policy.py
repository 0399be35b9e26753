"""The SAC policy in plain numpy: what ``crazyland eval --agent sac`` runs (no torch needed).

The actor is an MLP from the features (:mod:`baselines.features`) to the location and scale
of a tanh-squashed Gaussian; acting deterministically takes u = tanh(location), as torchrl's
``TanhNormal`` does in deterministic mode, and maps u to the position difference with the
checkpoint's :class:`~baselines.features.ActionMap`. A checkpoint may hold an ensemble of K
such actors (``network.members`` = K, tensors ``member{k}.layer{i}.*``, written by
:mod:`baselines.sac.ensemble`): then u is the members' mean, (u_0 + ... + u_{K-1}) / K, summed
in member order. Everything is computed in float32, as in torch, and works on one observation
((k,) arrays) or a batch ((n, k) arrays).
"""

from __future__ import annotations

import os

import numpy as np

from baselines.features import (
    ACTION_DIM,
    DISTURBANCE_KEY,
    DISTURBANCE_STATE_SIZE,
    STEP_KEY,
    ActionMap,
    FeatureNorm,
    disturbance_of,
    disturbance_update,
    features,
    to_action,
)
from baselines.sac import checkpoint as ckpt

ACTIVATIONS = {
    "relu": lambda x: np.maximum(x, 0.0),
    "tanh": np.tanh,
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
}


def members_of(manifest: dict) -> int:
    """How many actors the checkpoint averages (``network.members``; 1 when absent)."""
    net = manifest.get("network")
    k = net.get("members", 1) if isinstance(net, dict) else 1
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ckpt.CheckpointError(
            f"{manifest['_folder']}: network.members is {k!r}, expected a whole number >= 1"
        )
    return k


def member_prefix(k: int, members: int) -> str:
    """The tensor-name prefix of member k: none for a single actor, else ``member{k}.``."""
    return "" if members == 1 else f"member{k}."


def _network_layers(manifest: dict, n_features: int) -> list[tuple[str, int, int]]:
    """(name, inputs, outputs) of each linear layer of one actor the manifest's network implies."""
    net = manifest.get("network")
    if not isinstance(net, dict):
        raise ckpt.CheckpointError(f"{manifest['_folder']}: manifest has no 'network' table")
    try:
        sizes = [int(net["inputs"]), *(int(h) for h in net["hidden"]), int(net["outputs"])]
        act = net["activation"]
    except (KeyError, TypeError, ValueError) as e:
        raise ckpt.CheckpointError(
            f"{manifest['_folder']}: malformed 'network' table ({e})"
        ) from None
    if act not in ACTIVATIONS:
        raise ckpt.CheckpointError(
            f"{manifest['_folder']}: unknown activation {act!r}; valid: {', '.join(ACTIVATIONS)}"
        )
    if sizes[0] != n_features or sizes[-1] != 2 * ACTION_DIM:
        raise ckpt.CheckpointError(
            f"{manifest['_folder']}: network maps {sizes[0]} -> {sizes[-1]}, its features are "
            f"{n_features} and this version writes {2 * ACTION_DIM} (mismatched checkpoint)"
        )
    return [(f"layer{i}", sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1)]


class NumpyPolicy:
    """Deterministic SAC actor from a checkpoint's manifest and tensors."""

    def __init__(self, manifest: dict, tensors: dict[str, np.ndarray]):
        self.manifest = manifest
        folder = manifest["_folder"]
        try:
            obs = manifest["observation"]
            self.norm = FeatureNorm.from_dict(obs["features"])
            if list(obs["features"]["names"]) != list(self.norm.names):
                raise ckpt.CheckpointError(
                    f"{folder}: feature names differ from this version's (mismatched checkpoint)"
                )
            self.observation_shapes = {k: tuple(v) for k, v in obs["keys"].items()}
            self.action_map = ActionMap(**manifest["action"]["map"])
        except ckpt.CheckpointError:
            raise
        except (KeyError, TypeError, ValueError) as e:
            raise ckpt.CheckpointError(
                f"{folder}/{ckpt.MANIFEST}: malformed observation or "
                f"action table ({type(e).__name__}: {e})"
            ) from None
        if self.action_map.kd_s2 > 0 and self.norm.disturbance is None:
            raise ckpt.CheckpointError(
                f"{folder}/{ckpt.MANIFEST}: the action map's kd_s2 needs the disturbance "
                "estimate, which the features do not have (malformed)"
            )
        layers = _network_layers(manifest, self.norm.n_features)
        self.members = members_of(manifest)
        prefixes = [member_prefix(k, self.members) for k in range(self.members)]
        expected = {
            f"{p}{n}.{k}": (o, i) if k == "weight" else (o,)
            for p in prefixes
            for n, i, o in layers
            for k in ("weight", "bias")
        }
        if set(tensors) != set(expected):
            raise ckpt.CheckpointError(
                f"{folder}/{ckpt.POLICY_FILE}: tensors {sorted(tensors)}, the manifest's network "
                f"needs {sorted(expected)} (mismatched checkpoint)"
            )
        for key, t in sorted(tensors.items()):
            if tuple(t.shape) != expected[key] or t.dtype != np.float32:
                raise ckpt.CheckpointError(
                    f"{folder}/{ckpt.POLICY_FILE}: {key} is {t.dtype}{list(t.shape)}, "
                    f"expected float32{list(expected[key])} (mismatched checkpoint)"
                )
            if not np.all(np.isfinite(t)):
                raise ckpt.CheckpointError(
                    f"{folder}/{ckpt.POLICY_FILE}: {key} has non-finite values"
                )
        # per layer, every member's: transposed weights (K, 1, in, out), biases (K, 1, 1, out);
        # each member's matrix C-contiguous, so that numpy hands it to the BLAS as it would a
        # single actor's (the same bits)
        self.weights = [
            np.stack([np.ascontiguousarray(tensors[f"{p}{n}.weight"].T) for p in prefixes])[:, None]
            for n, _, _ in layers
        ]
        self.biases = [
            np.stack([tensors[f"{p}{n}.bias"] for p in prefixes])[:, None, None]
            for n, _, _ in layers
        ]
        self.activation = ACTIVATIONS[manifest["network"]["activation"]]

    @classmethod
    def load(cls, path: str | os.PathLike) -> NumpyPolicy:
        manifest = ckpt.read_manifest(path)
        return cls(manifest, ckpt.read_tensors(manifest, ckpt.POLICY_FILE))

    def check_observation(self, observation) -> None:
        """Raise CheckpointError if the observation's keys or shapes are not the policy's."""
        missing = sorted(set(self.observation_shapes) - set(observation))
        if missing:
            raise ckpt.CheckpointError(
                f"{self.manifest['_folder']}: the policy reads observation keys "
                f"{', '.join(missing)}, which this environment does not give (mismatched)"
            )
        for k, shape in self.observation_shapes.items():
            got = tuple(np.shape(observation[k]))[-len(shape) :]
            if got != shape:
                raise ckpt.CheckpointError(
                    f"{self.manifest['_folder']}: observation {k!r} has shape "
                    f"{np.shape(observation[k])}, the policy was trained on {shape} (mismatched)"
                )

    @property
    def layer_sizes(self) -> list[int]:
        """One actor's layer widths, inputs to outputs (every member has the same)."""
        return [self.weights[0].shape[-2], *(w.shape[-1] for w in self.weights)]

    def network_outputs(self, feats: np.ndarray) -> np.ndarray:
        """Every member's MLP on (k,) or (n, k) features: (K, 6) or (K, n, 6), in one stacked
        matmul per layer. Every row of every member goes through the same (1, k) @ (k, h)
        product, so row i of a batch equals that row alone bit for bit (a (n, k) @ (k, h)
        product would let the BLAS block the rows and round differently), and member k equals
        that actor alone.
        """
        x = np.asarray(feats, dtype=np.float32)
        lead = x.shape[:-1]
        x = x.reshape(1, -1, 1, x.shape[-1])
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = np.matmul(x, w) + b
            if i < last:
                x = self.activation(x)
        return x.reshape(self.members, *lead, x.shape[-1])

    def u_of_features(self, feats: np.ndarray) -> np.ndarray:
        """The deterministic u in [-1, 1]^3: tanh(loc), averaged over the members in order."""
        t = np.tanh(self.network_outputs(feats)[..., :ACTION_DIM])
        u = t[0]
        for k in range(1, self.members):
            u = u + t[k]
        return u if self.members == 1 else u / np.float32(self.members)

    def float_observation(self, observation) -> dict:
        """The observation keys the policy reads, as float32 arrays (what it computes on)."""
        return {k: np.asarray(observation[k], dtype=np.float32) for k in self.observation_shapes}

    def _inputs(self, observation, steps, disturbance=None) -> dict:
        obs = self.float_observation(observation)
        lead = obs["position"].shape[:-1]
        obs[STEP_KEY] = np.broadcast_to(
            np.asarray(steps, dtype=np.float32).reshape((-1, 1) if np.ndim(steps) else (1,)),
            (*lead, 1),
        )
        if self.norm.disturbance is not None:
            if disturbance is None:
                raise ValueError(
                    f"{self.manifest['_folder']}: this policy reads the disturbance estimate; "
                    "pass it (SACAgent keeps it per episode)"
                )
            obs[DISTURBANCE_KEY] = np.asarray(disturbance, dtype=np.float32)[..., 0:2]
        return obs

    def u(self, observation, steps=0, disturbance=None) -> np.ndarray:
        """The deterministic network action u in [-1, 1]^3, ``steps`` control steps into the
        episode (an int, or one per row of a batch); ``disturbance``: the estimate's state
        (:func:`baselines.features.disturbance_step`) when the policy reads it.
        """
        obs = self._inputs(observation, steps, disturbance)
        return self.u_of_features(features(obs, self.norm))

    def act(self, observation, steps=0, disturbance=None) -> np.ndarray:
        """Position difference (m), (3,) or (n, 3), computed in float32, returned as float64."""
        obs = self._inputs(observation, steps, disturbance)
        feats = features(obs, self.norm)
        u = self.u_of_features(feats)
        a = to_action(
            u,
            obs["position"],
            obs["target"],
            self.action_map,
            velocity_m_s=obs["velocity"],
            disturbance_m_s2=disturbance_of(feats, self.norm),
        )
        return a.astype(np.float64)


class SACAgent:
    """The crazyland agent around a :class:`NumpyPolicy` (deterministic). Its state is the
    count of control steps since ``reset`` (the features' time input) and, for a policy that
    reads it, the disturbance estimate (:func:`baselines.features.disturbance_step`), started
    at the episode's first observation and stepped at every later one.

    Batched (:mod:`suite.batched.vector`): ``reset(obs, world=i)`` starts world i's episode and
    ``act(obs, worlds=rows)`` acts for the stacked observations of those worlds in one forward
    pass, each with its own step count; row k equals what world ``rows[k]`` alone would get.
    """

    name = "sac"
    batched = True

    def __init__(self, policy: NumpyPolicy):
        self.policy = policy
        self.dist = policy.norm.disturbance
        self.steps = 0
        self._state = None  # the disturbance estimate's state (None: the episode's first step)
        self._world_steps = np.zeros(0, dtype=np.int64)
        self._world_state = np.zeros((0, DISTURBANCE_STATE_SIZE), dtype=np.float32)

    def reset(self, observation=None, world: int | None = None) -> None:
        if observation is not None:
            self.policy.check_observation(observation)
        if world is None:
            self.steps = 0
            self._state = None
            return
        if world >= len(self._world_steps):
            grown = np.zeros(world + 1, dtype=np.int64)
            grown[: len(self._world_steps)] = self._world_steps
            self._world_steps = grown
            state = np.zeros((world + 1, DISTURBANCE_STATE_SIZE), dtype=np.float32)
            state[: len(self._world_state)] = self._world_state
            self._world_state = state
        self._world_steps[world] = 0

    def act(self, observation, worlds=None) -> np.ndarray:
        # float32 once: the estimate and the policy read the same arrays (converting them
        # again in the policy is a no-op)
        observation = self.policy.float_observation(observation)
        if worlds is None:
            if self.dist is not None:
                self._state = disturbance_update(self._state, observation, self.dist)
            a = self.policy.act(observation, self.steps, self._state)
            self.steps += 1
            return a
        worlds = np.asarray(worlds, dtype=np.int64)
        steps = self._world_steps[worlds]
        state = None
        if self.dist is not None:
            state = disturbance_update(
                self._world_state[worlds], observation, self.dist, steps == 0
            )
            self._world_state[worlds] = state
        a = self.policy.act(observation, steps, state)
        self._world_steps[worlds] += 1
        return a
