"""Many landing episodes at once: the landing task vectorized over the worlds of a batch.

:class:`VectorLanding` runs the episodes of a seed list ``nworlds`` at a time on
:class:`suite.batched.batch.BatchPhysics` (MuJoCo's thread pool, the C plugin in every
substep), with the firmware (belief update, motor cut-off, the C DSLPID) and the task's
bookkeeping (reward,
termination, metrics) computed for all worlds with one numpy or C call each. When a world's
episode ends, the next seed starts in it, so the batch stays full.

It is the same task as :class:`suite.landing.Landing`, step for step: the same start draws
(:func:`suite.landing.sample_start`), the same C rigid-body snapshot and DSLPID, the same
end rules (:mod:`suite.termination`), the same arithmetic in the same order for rewards and
metrics, and ``mujoco.batch`` steps equal
``mj_step`` bit for bit. ``tests/test_vector.py`` compares every record with the dm_control
path, episode by episode.

Agents: an agent whose ``batched`` attribute is true is reset per world with
``reset(observation, world=i)`` and called once per control step with the stacked observations
of the running worlds ((n, k) arrays) as ``act(observations, worlds=rows)``; it must give row k
the action it would give world ``rows[k]`` alone (bit for bit) and keep any episode state per
world. Any other agent is copied once per world and called world by world.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

import suite
from suite import _quadrotor, rewards, termination
from suite import plugin as qs
from suite.batched.batch import BatchPhysics
from suite.dslpid import DSLPIDControl
from suite.dynamics.rotations import euler_to_quat
from suite.landing import TARGET_M, sample_start, wind_at
from suite.metrics import EpisodeMetrics
from suite.physics import _BAD_WARNINGS
from suite.termination import DIVERGED, RUNNING


class Truth:
    """The true rigid-body state of n worlds (arrays with a leading world axis)."""

    __slots__ = (
        "position_m",
        "velocity_m_s",
        "quaternion",
        "rotation",
        "euler_rad",
        "angular_velocity_rad_s",
        "tilt_rad",
    )

    def __init__(self, qpos: np.ndarray, qvel: np.ndarray, com_body: np.ndarray):
        n = len(qpos)
        q = np.ascontiguousarray(qpos[:, 0:7])
        v = np.ascontiguousarray(qvel[:, 0:6])
        self.position_m, self.velocity_m_s = np.empty((n, 3)), np.empty((n, 3))
        self.rotation, self.euler_rad, tilt = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty(n)
        _quadrotor.kinematics(
            n,
            q,
            v,
            com_body,
            self.position_m,
            self.velocity_m_s,
            self.rotation,
            self.euler_rad,
            tilt,
        )
        self.tilt_rad = tilt
        self.quaternion = q[:, 3:7].copy()
        self.angular_velocity_rad_s = v[:, 3:6].copy()

    def row(self, i: int):
        from suite.physics import Kinematics

        return Kinematics(
            self.position_m[i].copy(),
            self.velocity_m_s[i].copy(),
            self.quaternion[i].copy(),
            self.rotation[i].copy(),
            self.euler_rad[i].copy(),
            self.angular_velocity_rad_s[i].copy(),
            float(self.tilt_rad[i]),
        )


class VectorPerfectEstimator:
    """:class:`suite.estimation.PerfectEstimator` for n worlds: the belief is the truth."""

    def __init__(self, n: int):
        self.pos, self.vel = np.zeros((n, 3)), np.zeros((n, 3))
        self.quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.eul, self.angvel = np.zeros((n, 3)), np.zeros((n, 3))
        from suite.estimation import PerfectEstimator

        self.describe = PerfectEstimator().describe

    def reset(self, i: int, truth_i, random) -> None:  # noqa: ARG002 - draws nothing
        self.pos[i], self.vel[i], self.quat[i] = (
            truth_i.position_m,
            truth_i.velocity_m_s,
            truth_i.quaternion,
        )
        self.eul[i], self.angvel[i] = truth_i.euler_rad, truth_i.angular_velocity_rad_s

    def update(self, rows: np.ndarray, truth: Truth, dt_s: float) -> None:  # noqa: ARG002
        self.pos[rows], self.vel[rows], self.quat[rows] = (
            truth.position_m,
            truth.velocity_m_s,
            truth.quaternion,
        )
        self.eul[rows], self.angvel[rows] = truth.euler_rad, truth.angular_velocity_rad_s

    def belief(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        return (self.pos[rows], self.vel[rows], self.quat[rows], self.eul[rows], self.angvel[rows])


def vector_estimator(template, n: int):
    """The n-world version of a task's estimator: a vectorized one where there is one (the
    estimator's ``vectorized(n)``, or the perfect estimator), else one copy per world.
    """
    from suite.estimation import PerfectEstimator

    if type(template) is PerfectEstimator:
        return VectorPerfectEstimator(n)
    if hasattr(template, "vectorized"):
        return template.vectorized(n)
    return PerWorldEstimators(lambda: copy.deepcopy(template), n)


class PerWorldEstimators:
    """One estimator object per world, updated world by world (works with any estimator)."""

    def __init__(self, make: Callable[[], object], n: int):
        self.est = [make() for _ in range(n)]
        self.describe = self.est[0].describe

    def reset(self, i: int, truth_i, random) -> None:
        self.est[i].reset(truth_i, random)

    def update(self, rows: np.ndarray, truth: Truth, dt_s: float) -> None:
        for k, i in enumerate(rows):
            self.est[i].update(truth.row(k), dt_s)

    def belief(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        e = [self.est[i] for i in rows]
        return (
            np.array([x.position_m for x in e]),
            np.array([x.velocity_m_s for x in e]),
            np.array([x.quaternion for x in e]),
            np.array([x.euler_rad for x in e]),
            np.array([x.angular_velocity_rad_s for x in e]),
        )


class VectorLanding:
    """Landing episodes of one task, ``nworlds`` at a time (see the module docstring).

    ``model_version`` (or the task argument of the same name in ``task_kwargs``, which is how
    the RL envs over this class pass it) picks the model the batch flies (:mod:`suite.model`);
    the default is the tasks' model 1, which gives the dm_control task's records bit for bit.
    With model 2 the records agree with them to floating-point rounding only, so they are a
    study, not results.
    """

    def __init__(
        self,
        task_name: str,
        nworlds: int = 64,
        nthread: int = 0,
        task_kwargs: dict | None = None,
        model_version: int | None = None,
    ):
        kwargs = dict(task_kwargs or {})
        if model_version is not None:
            if kwargs.setdefault("model_version", model_version) != model_version:
                raise ValueError(
                    f"model_version={model_version} but task_kwargs has "
                    f"model_version={kwargs['model_version']}"
                )
        self.template = suite.load("crazyflie", task_name, task_kwargs=kwargs)
        task = self.template.task
        physics = self.template.physics
        self.cfg = cfg = task.config
        self.task_name = task_name
        self.params = p = physics.params
        self.n = int(nworlds)
        self.model_version = version = physics.model_version
        self.batch = BatchPhysics(
            p, self.n, nthread=nthread, timestep_s=cfg.physics_dt_s, model_version=version
        )
        m = self.batch.model
        self._com = np.ascontiguousarray(m.body_ipos[physics._body], dtype=np.float64)
        self._act = physics._act
        self._ctrl = physics._ctrl
        self._qs = physics._qs
        self._cap = qs.max_vortices(m)
        self.rest_height = physics.rest_height()
        self.contact_check_height = 2.0 * (p.arm_m + self.rest_height)
        self.p_max = p.max_rotor_speed_rad_s
        self.controller = DSLPIDControl(p, cfg.inner_dt_s, batch=self.n)
        self.hover = self.controller.hover_rotor_speed_rad_s()
        self.estimators = vector_estimator(task.estimator, self.n)
        n = self.n
        self.seed = np.full(n, -1, dtype=np.int64)
        self.step_count = np.zeros(n, dtype=np.int64)
        self.cut = np.zeros(n, dtype=bool)
        self.outcome = np.zeros(n, dtype=np.int64)
        self.reason = [""] * n
        self.setpoint = np.zeros((n, 3))
        self.yaw = np.zeros(n)
        self.max_tilt = np.zeros(n)
        self.ret = np.zeros(n)
        self.last_reward = np.zeros(n)  # the reward of each world's last control step
        self.w_max_per_s = np.zeros(n)  # each world's episode w_max (1/s)
        self.touch_speed = np.full(n, np.nan)
        self.saved = np.array(self.batch.state, copy=True)
        self.metrics: list[EpisodeMetrics | None] = [None] * n
        self.vortices: list = [None] * n  # each world's episode vortices

    # ---- episodes ----
    def start(self, i: int, seed: int) -> None:
        """Start world i's episode with task seed ``seed`` (the task's draws, in its order)."""
        cfg = self.cfg
        rng = np.random.RandomState(int(seed))
        start = sample_start(rng, cfg)
        b = self.batch
        b.batch.reset(ids=[i], stage=mujoco.mjtStage.mjSTAGE_NONE)
        b.qpos[i, 0:3] = start.position_m
        b.qpos[i, 3:7] = euler_to_quat(np.array([0.0, 0.0, start.yaw_rad]))
        b.qvel[i, :] = 0.0
        b.act[i, :] = self.hover
        b.ctrl[i, :] = self.hover
        state = b.plugin_state[i, self._qs :]
        qs.write_wind(state, start.vortices, self._cap)
        self.controller.reset([i])
        self.yaw[i] = start.yaw_rad
        self.cut[i] = False
        self.step_count[i] = 0
        self.outcome[i] = RUNNING
        self.reason[i] = ""
        self.max_tilt[i] = 0.0
        self.ret[i] = 0.0
        self.last_reward[i] = 0.0
        self.w_max_per_s[i] = start.w_max_per_s
        self.vortices[i] = start.vortices
        self.touch_speed[i] = np.nan
        self.seed[i] = seed
        truth = Truth(b.qpos[i : i + 1], b.qvel[i : i + 1], self._com)
        self.estimators.reset(i, truth.row(0), rng)
        self.saved[i] = b.state[i]

    def observation(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The observations of worlds ``rows`` ((n, k) arrays; with the task's ``privileged``
        option also the true state and the wind at the drone, as :class:`suite.landing.Landing`
        gives them).
        """
        pos, vel, quat, eul, angvel = self.estimators.belief(rows)
        obs = {
            "position": pos,
            "velocity": vel,
            "euler": eul,
            "angular_velocity": angvel,
            "rotor_speeds": self.batch.act[rows][:, self._act],
            "target": np.tile(TARGET_M, (len(rows), 1)),
        }
        if self.cfg.privileged:
            truth, wind = self.truth_and_wind(rows)
            obs["true_position"] = truth.position_m
            obs["true_velocity"] = truth.velocity_m_s
            obs["wind_velocity"] = wind
        return obs

    def truth_and_wind(self, rows: np.ndarray) -> tuple[Truth, np.ndarray]:
        """The true state of worlds ``rows`` and the vortex wind at their true centres of mass
        ((n, 3), m/s, world): what the simulator knows and the drone does not.
        """
        b = self.batch
        truth = Truth(b.qpos[rows], b.qvel[rows], self._com)
        wind = np.array(
            [wind_at(self.vortices[i], truth.position_m[k], b.time[i]) for k, i in enumerate(rows)]
        ).reshape(len(rows), 3)
        return truth, wind

    # ---- one control step of the running worlds ----
    def step(self, rows: np.ndarray, actions: np.ndarray) -> None:
        cfg = self.cfg
        b = self.batch
        a = np.asarray(actions, dtype=float).reshape(len(rows), -1)
        bad = np.zeros(len(rows), dtype=bool)
        if a.shape[1] != 3:
            bad[:] = True
            a = np.zeros((len(rows), 3))
        else:
            bad = ~termination.finite_actions(a)
        bound = cfg.action_bound_m
        belief_pos = self.estimators.belief(rows)[0]
        self.setpoint[rows] = belief_pos + np.minimum(np.maximum(a, -bound), bound)
        for k in np.nonzero(bad)[0]:
            i = rows[k]
            self.outcome[i] = DIVERGED
            self.reason[i] = termination.reason(termination.BAD_ACTION)
            b.ctrl[i, self._ctrl] = 0.0
        live = rows[~bad]
        before = b.warning_counts(_BAD_WARNINGS)[live]
        period = cfg.inner_period
        for sub in range(0, cfg.n_sub_steps, period):
            if len(live):
                self._firmware(live, first=sub == 0)
                b.step(min(period, cfg.n_sub_steps - sub), ids=live)
        # divergence, as Physics.step: a MuJoCo instability or a non-finite state
        if len(live):
            after = b.warning_counts(_BAD_WARNINGS)[live]
            q, v = b.qpos[live], b.qvel[live]
            act = b.act[live]
            energy = (q * q).sum(1) + (v * v).sum(1) + (act * act).sum(1)
            for k, i in enumerate(live):
                if after[k] != before[k] or not math.isfinite(energy[k]):
                    b.state[i] = self.saved[i]
                    self.outcome[i] = DIVERGED
                    self.reason[i] = termination.reason(
                        termination.UNSTABLE if after[k] != before[k] else termination.NON_FINITE
                    )
                else:
                    self.saved[i] = b.state[i]
        self._after_step(rows)

    def _firmware(self, rows: np.ndarray, first: bool) -> None:
        cfg = self.cfg
        b = self.batch
        if not first:
            truth = Truth(b.qpos[rows], b.qvel[rows], self._com)
            self.estimators.update(rows, truth, cfg.inner_dt_s)
        pos, vel, quat, _, _ = self.estimators.belief(rows)
        low = ~self.cut[rows] & (pos[:, 2] - self.rest_height < cfg.cutoff_height_m)
        slow = (
            vel[:, 0] * vel[:, 0] + vel[:, 1] * vel[:, 1] + vel[:, 2] * vel[:, 2]
            < cfg.cutoff_speed_m_s**2
        )
        self.cut[rows[low & slow]] = True
        fly = ~self.cut[rows]
        cmd = np.zeros((len(rows), 4))
        if fly.any():
            f = rows[fly]
            cmd[fly] = self.controller.compute_rows(
                f, pos[fly], quat[fly], vel[fly], self.setpoint[f], self.yaw[f]
            )
        b.ctrl[rows, self._ctrl] = cmd

    def _after_step(self, rows: np.ndarray) -> None:
        cfg = self.cfg
        b = self.batch
        self.step_count[rows] += 1
        live = rows[self.outcome[rows] != DIVERGED]
        if len(live):
            truth = Truth(b.qpos[live], b.qvel[live], self._com)
            self.estimators.update(live, truth, cfg.inner_dt_s)
            tilt = truth.tilt_rad
            self.max_tilt[live] = np.where(tilt > self.max_tilt[live], tilt, self.max_tilt[live])
            pos = truth.position_m
            touching = (pos[:, 2] < self.contact_check_height) & (b.ncon[live] > 0)
            speed = termination.speed_m_s(truth.velocity_m_s)
            self.touch_speed[live[touching]] = speed[touching]
            steps = self.step_count[live]
            cause = termination.end_causes(touching, speed, tilt, pos, steps, cfg)
            for k in np.flatnonzero(cause):
                i = live[k]
                self.outcome[i] = termination.CAUSE_OUTCOME[cause[k]]
                self.reason[i] = termination.reason(cause[k], speed[k], tilt[k])
        # reward of every world that stepped (Eq. 8 with the terminal completion); the snapshot
        # above is the same when every world is live
        if len(live) != len(rows):
            truth = Truth(b.qpos[rows], b.qvel[rows], self._com)
        omega = b.act[rows][:, self._act]
        r = rewards.landing_reward_batch(
            truth.position_m,
            TARGET_M,
            truth.euler_rad[:, 0],
            truth.euler_rad[:, 1],
            omega,
            cfg.reward_c_m,
            self.p_max,
        )
        oc = self.outcome[rows]
        steps_left = cfg.max_steps - self.step_count[rows]
        r = rewards.terminal_reward_batch(r, steps_left, termination.terminates(oc))
        self.last_reward[rows] = r
        self.ret[rows] += r
        for k, i in enumerate(rows):
            if oc[k] != RUNNING:
                self._finish(i, truth.position_m[k])

    def _finish(self, i: int, pos: np.ndarray) -> None:
        b = self.batch
        running = EpisodeMetrics(
            max_tilt_rad=float(self.max_tilt[i]),
            episode_return=float(self.ret[i]),
            steps=int(self.step_count[i]),
        )
        self.metrics[i] = termination.at_end(
            running,
            self.outcome[i],
            self.reason[i],
            pos,
            TARGET_M,
            b.time[i],
            self.touch_speed[i],
            b.plugin_state[i, self._qs + qs.QS_ENERGY],
        )

    # ---- running a seed list ----
    def run(
        self,
        agent,
        seeds: Sequence[int],
        on_record=None,
        agent_for_seed=None,
        traces: list | None = None,
    ) -> list[dict]:
        """Run one episode per seed; records in seed-list order (as run_episode makes them).

        ``agent_for_seed(seed)``: instead of copies of ``agent``, a fresh (per-world) agent for
        each episode. ``traces``: a list to fill, in seed-list order, with each episode's
        observations (the reset's and one after every step, as dicts of (k,) arrays) and true
        centre-of-mass positions at the same instants: what a flight log records.
        """
        seeds = [int(s) for s in seeds]
        batched = agent_for_seed is None and bool(getattr(agent, "batched", False))
        agents = (
            None
            if batched
            else [None if agent_for_seed else copy.deepcopy(agent) for _ in range(self.n)]
        )
        records: dict[int, dict] = {}
        traced: dict[int, tuple[list, list]] = {}
        live_trace: list = [None] * self.n
        queue = list(enumerate(seeds))
        slot_job = [-1] * self.n
        active = np.zeros(self.n, dtype=bool)

        def true_positions(rows: np.ndarray) -> np.ndarray:
            return Truth(self.batch.qpos[rows], self.batch.qvel[rows], self._com).position_m

        def launch(i: int) -> None:
            if not queue:
                active[i] = False
                return
            job, seed = queue.pop(0)
            slot_job[i] = job
            self.start(i, seed)
            self.metrics[i] = None
            active[i] = True
            obs = self.observation(np.array([i]))
            one = {k: v[0] for k, v in obs.items()}
            if traces is not None:
                live_trace[i] = ([one], [true_positions(np.array([i]))[0]])
            if batched:
                agent.reset(one, world=i)
            else:
                if agent_for_seed is not None:
                    agents[i] = agent_for_seed(seed)
                agents[i].reset(one)

        for i in range(self.n):
            launch(i)
        while active.any():
            rows = np.nonzero(active)[0]
            obs = self.observation(rows)
            if batched:
                actions = np.asarray(agent.act(obs, worlds=rows), dtype=float)
            else:
                actions = np.array(
                    [
                        np.asarray(
                            agents[i].act({k: v[k_] for k, v in obs.items()}), dtype=float
                        ).reshape(-1)
                        for k_, i in enumerate(rows)
                    ],
                    dtype=object,
                )
                try:
                    actions = np.stack([np.asarray(x, dtype=float) for x in actions])
                except ValueError:  # a malformed action: the step reports it as diverged
                    actions = np.full((len(rows), 1), np.nan)
            self.step(rows, actions)
            if traces is not None:
                after, pos = self.observation(rows), true_positions(rows)
                for k, i in enumerate(rows):
                    live_trace[i][0].append({key: v[k] for key, v in after.items()})
                    live_trace[i][1].append(pos[k])
            for i in rows:
                if self.metrics[i] is not None:
                    rec = self.metrics[i].as_dict()
                    rec["seed"] = int(self.seed[i])
                    records[slot_job[i]] = rec
                    if traces is not None:
                        traced[slot_job[i]] = live_trace[i]
                    if on_record is not None:
                        on_record(rec)
                    launch(i)
        if traces is not None:
            traces.extend(traced[j] for j in range(len(seeds)))
        return [records[j] for j in range(len(seeds))]
