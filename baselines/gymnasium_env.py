"""The landing tasks as Gymnasium environments, one world or many.

    import gymnasium as gym
    import baselines.gymnasium_env  # registers crazyland/<Task>-v<version>
    env = gym.make("crazyland/LandExtreme-v1", render_mode="rgb_array")
    obs, info = env.reset(seed=0)   # the episode `crazyland eval --seed 0` flies first

Gymnasium 1.x has no plugin entry points, so the ids are registered when this module is
imported; ``gym.make("baselines.gymnasium_env:crazyland/LandExtreme-v1")`` imports it itself.
Every task of :data:`suite.ALL_TASKS` is registered: ``land_extreme`` as
``crazyland/LandExtreme-v1``, ``land_extreme_drift`` as ``crazyland/LandExtremeDrift-v1``.

:class:`LandingEnv` wraps the dm_control task (``suite.load``). Observations are a
``Dict`` of ``Box`` es in SI units, the task's (what the drone believes: position m, velocity
m/s, euler rad, angular_velocity rad/s body, rotor_speeds rad/s, target m); the action is the
task's position difference (m, world frame) in a ``Box`` of +-``action_bound_m``. Seeds:
``reset(seed=s)`` starts the episode of task seed ``s`` (:func:`suite.episode.run_episode`'s), and
each later ``reset()`` without a seed the next one (s + 1, s + 2, ...), as ``crazyland eval
--seed s`` does; before any seed is given, the first seed is drawn from ``np_random``.
``terminated`` is true when the episode ends as landed, crashed or diverged (dm_control's
discount 0), ``truncated`` when the time limit is reached. The last step's ``info`` holds the
task's per-episode metrics (:class:`suite.metrics.EpisodeMetrics`).

:class:`VectorLandingEnv` is a Gymnasium ``VectorEnv`` over the batched worlds
(:class:`suite.batched.vector.VectorLanding`), with Gymnasium's next-step autoreset: world i of
``reset(seed=s)`` flies task seed ``s + i`` and its k-th episode seed ``s + i + k n``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import suite
from suite import crazyflie, termination
from suite.batched import vector as vec_lib
from suite.episode import seed_environment

#: seeds drawn when none is given lie in [0, SEED_HIGH)
SEED_HIGH = 2**31
NAMESPACE = "crazyland"
CAMERAS = ("overview", "side", "top", "cf2_chase", "cf2_onboard_down")


def env_id(task: str) -> str:
    """The Gymnasium id of a task: ``land_extreme_drift`` -> ``crazyland/LandExtremeDrift-v1``."""
    name = "".join(part.capitalize() for part in task.split("_"))
    return f"{NAMESPACE}/{name}-v{crazyflie.TASKS[task][1]}"


def task_of(id_or_task: str) -> str:
    """The task name of a Gymnasium id (or a task name, returned as it is)."""
    for _, task in suite.ALL_TASKS:
        if id_or_task in (task, env_id(task)):
            return task
    raise suite.UnknownTaskError(
        f"unknown task or id {id_or_task!r}; valid: "
        + ", ".join(env_id(t) for _, t in suite.ALL_TASKS)
    )


def _observation_space(spec: dict) -> spaces.Dict:
    return spaces.Dict(
        {k: spaces.Box(-np.inf, np.inf, s.shape, np.float64) for k, s in spec.items()}
    )


def _action_space(spec) -> spaces.Box:
    low = np.broadcast_to(np.asarray(spec.minimum, dtype=np.float64), spec.shape)
    high = np.broadcast_to(np.asarray(spec.maximum, dtype=np.float64), spec.shape)
    return spaces.Box(low.copy(), high.copy(), spec.shape, np.float64)


class LandingEnv(gym.Env):
    """One landing task as a Gymnasium environment (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        task: str = "land_calm",
        task_kwargs: dict[str, Any] | None = None,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "overview",
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {', '.join(CAMERAS)}")
        self.task_name = task_of(task)
        self.env = suite.load("crazyflie", self.task_name, task_kwargs=dict(task_kwargs or {}))
        self.observation_space = _observation_space(self.env.observation_spec())
        self.action_space = _action_space(self.env.action_spec())
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), camera
        self.metadata = {**self.metadata, "render_fps": int(self.env.task.config.control_rate_hz)}
        self.next_seed: int | None = None
        self.episode_seed: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Starts the episode of task seed ``seed`` (else the next seed); returns (obs, info)."""
        super().reset(seed=seed)
        if seed is None and self.next_seed is None:
            seed = int(self.np_random.integers(SEED_HIGH))
        episode = int(seed) if seed is not None else int(self.next_seed)
        self.episode_seed, self.next_seed = episode, episode + 1
        seed_environment(self.env, episode)
        ts = self.env.reset()
        return _copy(ts.observation), {"episode_seed": episode}

    def step(self, action):
        """Flies one control step; returns (obs, reward, terminated, truncated, info)."""
        ts = self.env.step(np.asarray(action, dtype=np.float64))
        terminated = bool(ts.last() and ts.discount == 0.0)
        truncated = bool(ts.last() and not terminated)
        info: dict[str, Any] = {"episode_seed": self.episode_seed}
        if ts.last():
            info.update(self.env.task.metrics.as_dict())
        return _copy(ts.observation), float(ts.reward), terminated, truncated, info

    def render(self):
        """An RGB image (height, width, 3) of the scene from ``camera``, when rendering."""
        if self.render_mode != "rgb_array":
            return None
        return self.env.physics.render(self.height, self.width, camera_id=self.camera)

    def close(self) -> None:
        """Frees the environment's renderer."""
        self.env.close()


def _copy(observation) -> dict[str, np.ndarray]:
    return {k: np.array(v, dtype=np.float64) for k, v in observation.items()}


class VectorLandingEnv(VectorEnv):
    """``num_envs`` worlds of one landing task on batched physics (see the module docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        task: str = "land_calm",
        num_envs: int = 8,
        task_kwargs: dict[str, Any] | None = None,
        nthread: int = 1,
    ):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.task_name = task_of(task)
        self.num_envs = int(num_envs)
        self.vec = vec_lib.VectorLanding(
            self.task_name, nworlds=self.num_envs, nthread=nthread, task_kwargs=task_kwargs
        )
        template = self.vec.template
        self.single_observation_space = _observation_space(template.observation_spec())
        self.single_action_space = _action_space(template.action_spec())
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.episode_seed = np.full(self.num_envs, -1, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._rows = np.arange(self.num_envs)
        self._np_random: np.random.Generator | None = None

    def _start(self, i: int, seed: int) -> None:
        self.vec.start(i, seed)
        self.episode_seed[i] = seed

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Starts every world: world i with seed ``seed + i`` (or ``seed[i]``); (obs, info)."""
        if seed is None:
            if self._np_random is None:
                self._np_random = np.random.default_rng()
            seed = int(self._np_random.integers(SEED_HIGH - self.num_envs))
        seeds = (
            list(seed) if isinstance(seed, list | tuple) else [int(seed) + i for i in self._rows]
        )
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset needs {self.num_envs} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            self._start(i, int(s))
        self._autoreset[:] = False
        return self._observation(), {"episode_seed": self.episode_seed.copy()}

    def step(self, actions):
        """One control step of every world, with next-step autoreset of finished worlds."""
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        restart = np.nonzero(self._autoreset)[0]
        for i in restart:  # the episode after world i's last: the world's next seed
            self._start(int(i), int(self.episode_seed[i]) + self.num_envs)
        running = np.nonzero(~self._autoreset)[0]
        reward = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        if len(running):
            self.vec.step(running, actions[running])
            reward[running] = self.vec.last_reward[running]
            outcome = self.vec.outcome[running]
            done = outcome != termination.RUNNING
            trunc = outcome == termination.TIMEOUT
            terminated[running] = done & ~trunc
            truncated[running] = trunc
        self._autoreset[:] = False
        self._autoreset[running] = terminated[running] | truncated[running]
        info = self._final_info(np.nonzero(self._autoreset)[0])
        return self._observation(), reward, terminated, truncated, info

    def _observation(self) -> dict[str, np.ndarray]:
        obs = self.vec.observation(self._rows)
        return {k: np.array(v, dtype=np.float64) for k, v in obs.items()}

    def _final_info(self, ended: np.ndarray) -> dict[str, Any]:
        info: dict[str, Any] = {"episode_seed": self.episode_seed.copy()}
        if len(ended):
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[ended] = True
            errors = np.full(self.num_envs, np.nan)
            outcome = np.full(self.num_envs, "", dtype=object)
            for i in ended:
                rec = self.vec.metrics[i].as_dict()  # rounded as the record, as the one-world env
                errors[i] = np.nan if rec["radial_error_m"] is None else rec["radial_error_m"]
                outcome[i] = rec["outcome"]
            info.update(
                {
                    "radial_error_m": errors,
                    "_radial_error_m": mask,
                    "outcome": outcome,
                    "_outcome": mask,
                }
            )
        return info


def _register() -> None:
    for _, task in suite.ALL_TASKS:
        gid = env_id(task)
        if gid not in gym.registry:
            gym.register(
                gid,
                entry_point=f"{__name__}:LandingEnv",
                kwargs={"task": task},
                vector_entry_point=f"{__name__}:VectorLandingEnv",
                disable_env_checker=False,
            )


_register()
