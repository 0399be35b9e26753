"""The landing task as one batched torchrl environment: n worlds stepped together.

    env = make_vector_torchrl_env("land_extreme", num_worlds=8, seed=0)
    td = env.rollout(500, policy)          # td.batch_size == (8, T)

:class:`VectorLandingEnv` is a torchrl :class:`~torchrl.envs.EnvBase` with ``batch_size``
``(n,)`` over :class:`suite.batched.vector.VectorLanding`: one ``step`` flies one control
step of all n worlds (``mujoco.batch`` with the C plugin, the vectorized firmware), one
``reset`` with a
``"_reset"`` mask restarts only the finished worlds. It has the keys, shapes (with the leading
world axis), dtypes and per-episode info entries of the one-world wrapper
(:mod:`baselines.torchrl_env`), and takes the same transform (:func:`make_transform`), so the
SAC recipe trains on either without change (``collector.envs`` > 1 with
``collector.env_kind = "batched"``).

:func:`make_vector_torchrl_env` gives :class:`FusedVectorLandingEnv`, which computes that
transform itself (float32 observations and reward, ``step_count``, the features, ``is_init``,
the reward scale) from the worlds' numpy arrays, inside a :class:`~torchrl.envs.TransformedEnv`
with no transform; its ``step_and_maybe_reset`` steps, resets the finished worlds and merges
their first observations into the next root directly, without torchrl's generic machinery.
Its specs and every key, dtype and value of its transitions are those of
``TransformedEnv(VectorLandingEnv(...), make_transform(...))`` (tested); a transform appended
later (``append_transform``) runs as usual, through torchrl's generic path.

Episodes: each world's next episode is the task episode of a seed drawn from this env's own
generator (``numpy.random.default_rng(seed)``, ``set_seed``), so world i's episode with drawn
seed s is exactly ``crazyland eval``'s episode s of the task (tested); the one-world wrapper
instead draws consecutive episodes from one task generator, so the two envs give different (and
equally distributed) episode sequences. Every step carries ``episode_seed``, the seed of the
episode each world is in, so any transition can be traced back to a reproducible episode.

With ``privileged=True`` every step and reset also carries the privileged critic input
(:data:`baselines.torchrl_env.PRIVILEGED_KEY`, :func:`privileged_state`): read from the worlds'
physics, firmware and wind, never from the task's observation, for a critic only.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase, TransformedEnv

from baselines.features import (
    DISTURBANCE_STATE_SIZE,
    OBSERVATION_SHAPES,
    STEP_KEY,
    FeatureNorm,
    disturbance_rows,
    disturbance_start,
    disturbance_step,
)
from baselines.torchrl_env import (
    INFO_KEYS,
    N_PRIVILEGED,
    PRIVILEGED_KEY,
    default_norm,
    make_transform,
    privileged_vector,
)
from suite import termination
from suite.batched import vector as vec_lib

_SEED_HIGH = 2**31 - 1


def privileged_state(vec: vec_lib.VectorLanding, rows: np.ndarray) -> np.ndarray:
    """The privileged critic input of worlds ``rows`` ((n, N_PRIVILEGED) float32): the wind at
    the true centre of mass, truth minus belief, the DSLPID integrators, the motor cut-off and
    the episode's w_max (:func:`baselines.torchrl_env.privileged_vector`).
    """
    truth, wind = vec.truth_and_wind(rows)
    pos, vel = vec.estimators.belief(rows)[0:2]
    ctl = vec.controller
    return privileged_vector(
        wind,
        truth.position_m,
        truth.velocity_m_s,
        pos,
        vel,
        ctl.integral_pos[rows],
        ctl.integral_att[rows],
        vec.cut[rows],
        vec.w_max_per_s[rows],
    )


class VectorLandingEnv(EnvBase):
    """n landing worlds as one torchrl env (module docstring)."""

    def __init__(
        self,
        task: str,
        num_worlds: int,
        task_kwargs: dict | None = None,
        nthread: int = 1,
        seed: int | None = None,
        privileged: bool = False,
    ):
        n = int(num_worlds)
        if n < 1:
            raise ValueError(f"num_worlds must be at least 1, got {num_worlds}")
        super().__init__(batch_size=torch.Size([n]), device="cpu")
        self.vec = vec_lib.VectorLanding(
            task, nworlds=n, nthread=nthread, task_kwargs=dict(task_kwargs or {})
        )
        self.task_name = task
        self.rows = np.arange(n)
        self._rng = np.random.default_rng(seed)
        self.episode_seeds = np.full(n, -1, dtype=np.int64)  # the seed of each world's episode
        bound = float(self.vec.cfg.action_bound_m)
        obs = {k: Unbounded((n, *s), dtype=torch.float64) for k, s in OBSERVATION_SHAPES.items()}
        obs.update({k: Unbounded((n,), dtype=torch.float32) for k in INFO_KEYS})
        obs["episode_seed"] = Unbounded((n,), dtype=torch.int64)
        #: whether steps carry the privileged critic input (training only)
        self.privileged = bool(privileged)
        if self.privileged:
            obs[PRIVILEGED_KEY] = Unbounded((n, N_PRIVILEGED), dtype=torch.float32)
        self.observation_spec = Composite(obs, shape=(n,))
        self.action_spec = Bounded(-bound, bound, shape=(n, 3), dtype=torch.float64)
        self.reward_spec = Unbounded((n, 1), dtype=torch.float64)
        self.full_done_spec = Composite(
            {
                k: Bounded(0, 1, shape=(n, 1), dtype=torch.bool)
                for k in ("done", "terminated", "truncated")
            },
            shape=(n,),
        )

    @property
    def norm(self) -> FeatureNorm:
        """The feature normalisation of the task's airframe (the one-world env's)."""
        return default_norm(self.vec.template)

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def _observation(self) -> dict[str, torch.Tensor]:
        obs = self.vec.observation(self.rows)
        out = {
            k: torch.from_numpy(np.ascontiguousarray(v, dtype=np.float64)) for k, v in obs.items()
        }
        return self._with_privileged(out)

    def _with_privileged(self, out: dict) -> dict:
        """``out`` with the privileged critic input added when the env gives it."""
        if self.privileged:
            out[PRIVILEGED_KEY] = torch.from_numpy(privileged_state(self.vec, self.rows))
        return out

    def _info(self) -> dict[str, torch.Tensor]:
        v = self.vec
        n = len(self.rows)
        err, landed = np.full(n, np.nan, dtype=np.float32), np.zeros(n, dtype=np.float32)
        for i in np.flatnonzero(v.outcome != termination.RUNNING):  # finished worlds
            m = v.metrics[i]
            err[i] = m.radial_error_m
            landed[i] = float(m.outcome == "landed")
        return {
            "episode_seed": torch.from_numpy(self.episode_seeds.copy()),
            "radial_error_m": torch.from_numpy(err),
            "landed": torch.from_numpy(landed),
            "episode_w_max_per_s": torch.from_numpy(v.w_max_per_s.astype(np.float32)),
        }

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        worlds = self.rows if mask is None else np.nonzero(mask.reshape(-1).numpy())[0]
        for i in worlds:
            seed = int(self._rng.integers(_SEED_HIGH))
            self.episode_seeds[i] = seed
            self.vec.start(int(i), seed)
            self.vec.metrics[i] = None
        n = len(self.rows)
        out = {**self._observation(), **self._info()}
        out["radial_error_m"] = torch.full((n,), float("nan"))
        out["landed"] = torch.zeros(n)
        for k in ("done", "terminated", "truncated"):
            out[k] = torch.zeros((n, 1), dtype=torch.bool)
        return TensorDict._new_unsafe(out, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        v = self.vec
        action = tensordict.get("action").detach().to(torch.float64).numpy()
        v.step(self.rows, action)
        oc = v.outcome
        done = oc != termination.RUNNING
        truncated = oc == termination.TIMEOUT
        out = {**self._observation(), **self._info()}
        out["reward"] = torch.from_numpy(v.last_reward.copy()).reshape(-1, 1)
        out["done"] = torch.from_numpy(done).reshape(-1, 1)
        out["terminated"] = torch.from_numpy(done & ~truncated).reshape(-1, 1)
        out["truncated"] = torch.from_numpy(truncated).reshape(-1, 1)
        # every entry is a fresh tensor of the spec's shape and dtype: no per-key checks
        return TensorDict._new_unsafe(out, batch_size=self.batch_size)


class FusedVectorLandingEnv(VectorLandingEnv):
    """:class:`VectorLandingEnv` with the transform of :func:`make_transform` computed inside.

    Its keys, specs, dtypes and values are those of ``TransformedEnv(VectorLandingEnv(...),
    make_transform(norm, reward_scale))``: float32 observations and reward, ``step_count``,
    the feature vector under ``"observation"``, ``is_init`` and the scaled reward, made in one
    place per step from the worlds' numpy arrays (the step counts, and with a norm that has one
    the disturbance estimate's state, are kept by the env).
    """

    def __init__(
        self,
        task: str,
        num_worlds: int,
        task_kwargs: dict | None = None,
        nthread: int = 1,
        seed: int | None = None,
        norm: FeatureNorm | None = None,
        reward_scale: float = 1.0,
        privileged: bool = False,
    ):
        super().__init__(
            task,
            num_worlds,
            task_kwargs=task_kwargs,
            nthread=nthread,
            seed=seed,
            privileged=privileged,
        )
        self.feature_norm = norm or self.norm
        self.reward_scale = float(reward_scale)
        transform = make_transform(self.feature_norm, self.reward_scale)
        scaling = transform[-1]
        self._reward_scale_t, self._reward_loc_t = scaling.scale.clone(), scaling.loc.clone()
        ref = TransformedEnv(self, transform)  # the specs of the transformed env
        output_spec, input_spec = ref.output_spec.clone(), ref.input_spec.clone()
        self.observation_spec = output_spec["full_observation_spec"]
        self.full_reward_spec = output_spec["full_reward_spec"]
        self.full_done_spec = output_spec["full_done_spec"]
        self.full_action_spec = input_spec["full_action_spec"]
        self.full_state_spec = input_spec["full_state_spec"]
        self.step_counts = np.zeros(len(self.rows), dtype=np.int64)
        #: the disturbance estimate's state per world (when the norm has one); what the next
        #: observation does to it: ("step", None) or ("start", worlds)
        self.disturbance = np.zeros((len(self.rows), DISTURBANCE_STATE_SIZE), dtype=np.float32)
        self._disturbance_update: tuple[str, np.ndarray | None] = ("start", self.rows)
        self._feature_loc = np.asarray(self.feature_norm.loc, dtype=np.float32)
        self._feature_scale = np.asarray(self.feature_norm.scale, dtype=np.float32)

    def _observation(self) -> dict[str, torch.Tensor]:
        obs = self.vec.observation(self.rows)
        arr = {k: np.asarray(v, dtype=np.float32) for k, v in obs.items()}
        out = {k: torch.from_numpy(v) for k, v in arr.items()}
        steps = torch.from_numpy(self.step_counts.reshape(-1, 1).copy())
        out[STEP_KEY] = steps
        dist = self.feature_norm.disturbance
        if dist is not None:
            kind, worlds = self._disturbance_update
            if kind == "step":
                self.disturbance = disturbance_step(self.disturbance, arr, dist)
            else:
                self.disturbance[worlds] = disturbance_start(disturbance_rows(arr, worlds), dist)
        out["observation"] = self._features(arr, out["euler"], steps)
        return self._with_privileged(out)

    def _features(self, arr: dict, euler: torch.Tensor, steps: torch.Tensor) -> torch.Tensor:
        """:func:`baselines.features.features` of the float32 observations, bit for bit: the
        sines, cosines and time by torch as there, the rest in numpy (exact float32 ops).
        """
        raw = np.empty((len(self.rows), self.feature_norm.n_features), dtype=np.float32)
        np.subtract(arr["position"], arr["target"], out=raw[:, 0:3])
        raw[:, 3:6] = arr["velocity"]
        raw[:, 6:8] = arr["euler"][:, 0:2]
        yaw = euler[..., 2:3]
        raw[:, 8:9] = torch.sin(yaw).numpy()
        raw[:, 9:10] = torch.cos(yaw).numpy()
        raw[:, 10:13] = arr["angular_velocity"]
        raw[:, 13:17] = arr["rotor_speeds"]
        raw[:, 17:18] = (steps.to(torch.float32) / self.feature_norm.max_steps).numpy()
        if self.feature_norm.disturbance is not None:
            raw[:, 18:20] = self.disturbance[:, 0:2]
        np.subtract(raw, self._feature_loc, out=raw)
        np.divide(raw, self._feature_scale, out=raw)
        return torch.from_numpy(raw)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        n = len(self.rows)
        if mask is None:
            self.step_counts[:] = 0
            is_init = torch.ones((n, 1), dtype=torch.bool)
            self._disturbance_update = ("start", self.rows)
        else:
            self.step_counts[mask.reshape(-1).numpy()] = 0
            is_init = mask.reshape(n, 1).clone()
            self._disturbance_update = ("start", np.flatnonzero(mask.reshape(-1).numpy()))
        out = super()._reset(tensordict, **kwargs)
        out.set("is_init", is_init)
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self.step_counts += 1
        self._disturbance_update = ("step", None)
        out = super()._step(tensordict)
        out.set("is_init", torch.zeros((len(self.rows), 1), dtype=torch.bool))
        reward = out.get("reward").to(torch.float32)
        out.set("reward", reward * self._reward_scale_t + self._reward_loc_t)
        return out

    def step_and_maybe_reset_direct(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """What torchrl's ``step_and_maybe_reset`` returns, without its generic machinery.

        Returns (transition, next root): the input's entries with ``"next"``, and the next
        step's root, where the finished worlds hold their new episode's first observation
        (entries that the reset does not write are zero in those worlds, as in torchrl).
        """
        nxt = self._step(tensordict)
        root = {k: v for k, v in tensordict.items() if k != "next"}
        tensordict.set("next", nxt)
        full = TensorDict._new_unsafe({**root, "next": nxt}, batch_size=self.batch_size)
        root.update((k, v) for k, v in nxt.items() if k != "reward")
        done = nxt.get("done")
        if bool(done.any()):
            reset = self._reset(TensorDict._new_unsafe({"_reset": done}, self.batch_size))
            rows = done.reshape(-1)
            for k, v in root.items():
                new = v.clone()
                r = reset.get(k, None)
                new[rows] = 0 if r is None else r[rows]
                root[k] = new
        return full, TensorDict._new_unsafe(root, batch_size=self.batch_size)


class _FusedTransformedEnv(TransformedEnv):
    """The fused env as a :class:`TransformedEnv`: ``step_and_maybe_reset`` goes straight to
    :meth:`FusedVectorLandingEnv.step_and_maybe_reset_direct` while no transform is appended
    (torchrl's generic path otherwise).
    """

    def step_and_maybe_reset(self, tensordict):
        if len(self.transform) == 0:
            return self.base_env.step_and_maybe_reset_direct(tensordict)
        return super().step_and_maybe_reset(tensordict)


def make_vector_torchrl_env(
    task: str,
    num_worlds: int,
    task_kwargs: dict | None = None,
    seed: int | None = None,
    norm: FeatureNorm | None = None,
    reward_scale: float = 1.0,
    nthread: int = 1,
    privileged: bool = False,
) -> TransformedEnv:
    """A landing task's n worlds as one torchrl env with the one-world transform, fused
    (``privileged``: steps also carry the privileged critic input, for training).
    """
    base = FusedVectorLandingEnv(
        task,
        num_worlds,
        task_kwargs=task_kwargs,
        nthread=nthread,
        seed=seed,
        norm=norm,
        reward_scale=reward_scale,
        privileged=privileged,
    )
    return _FusedTransformedEnv(base)
