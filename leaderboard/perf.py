"""Speed and accuracy measurements behind ``crazyland perf`` (ratios within one run).

* ``bare_steps_per_s``: a Python loop of ``mujoco.mj_step`` on the ``bare`` variant of the
  model (same bodies, geoms and contacts; the rotors are plain MuJoCo actuators holding the
  hover thrust; no plugin), in free flight.
* ``full_steps_per_s``: the same loop on the ``full`` model, every effect of the parameter set
  applied per substep by the C plugin (rotor thrust and torque, motor lag, drag, wind with the
  task's vortices, ground effect). ``full_to_bare`` is their ratio.
* ``reference_steps_per_s``: the Python reference implementation of the same forces.
* ``env_steps_per_s``: control steps per second of the ``dslpid`` agent landing through the
  dm_control environment (DSLPID inner loop, observations, reward, termination included), and
  ``realtime_factor`` = simulated seconds per wall-clock second: the median of ``repeats``
  timed runs after one untimed warm-up episode (the controller's construction and first-call
  costs stay out of the clock); ``env_cpu_us_per_step``: the median CPU time per control step
  of the same runs (less sensitive to other processes on a shared machine).
* ``step_share``, ``step_us``: where a control step of the env goes (physics, firmware, task,
  agent, wrapper), from timers around each part (:func:`step_shares`), on the default path
  (the fused step: the firmware's ticks run in C inside ``physics``); ``step_share_python_loop``
  and ``step_us_python_loop``: the same with the firmware's Python inner loop, which separates
  the firmware.
* ``hover``: DSLPID holding 1 m in calm air: RMS position error after 3 s, and the thrust at
  the hover rotor speed over the weight.
* ``batch_bare_steps_per_s``, ``batch_full_steps_per_s``, ``batch_full_to_bare``: aggregate
  substeps/s of ``batch_worlds`` worlds on ``batch_threads`` threads (``mujoco.batch``), bare
  model against full physics, same initial states.
* ``batch_full_v2_steps_per_s``, ``batch_full_v2_to_bare``: the same full physics on model 2
  (:mod:`suite.model`: the plugin applies the rotor wrench, no site transmissions), against the
  same bare model (plain MuJoCo site actuators holding the hover thrust: the vehicle in plain
  MuJoCo, which is the same for both model versions); ``batch_full_v2_to_full`` is model 2's
  full physics over model 1's.
* ``--scaling`` (:func:`scaling`): throughput against the number of batched worlds and of
  worker processes.

Each timed figure is the median of ``repeats`` runs, interleaved so that machine noise hits
bare and full alike.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

import suite
from suite import params as params_lib
from suite.crazyflie import make_physics
from suite.dslpid import DSLPIDControl
from suite.dynamics import wind as wind_lib
from suite.episode import run_episode
from suite.model import DEFAULT_MODEL_VERSION


def _free_flight_loop(m, d, reset, steps: int) -> float:
    reset()
    t0 = time.perf_counter()
    for i in range(steps):
        mujoco.mj_step(m, d)
        if i % 1000 == 999:
            reset()
    return steps / (time.perf_counter() - t0)


def _free_flight_setup(
    p: params_lib.ParameterSet,
    variant: str,
    seed: int = 0,
    model_version: int = DEFAULT_MODEL_VERSION,
):
    """(model, data, reset) of a drone at hover thrust 1 m up, in extreme-intensity vortices."""
    physics = make_physics(p, variant=variant, model_version=model_version)
    hover_omega = p.hover_rotor_speed_rad_s
    vortices = wind_lib.sample(np.random.RandomState(seed), 2.0) if p.has("wind") else None

    def reset():
        with physics.reset_context():
            physics.data.qpos[2] = 1.0
            if variant == "bare":  # plain actuators: the control is the thrust (N)
                physics.set_rotor_commands(p.weight_n / 4.0)
            else:
                physics.set_rotor_commands(hover_omega)
                physics.data.act[:4] = hover_omega
                if vortices is not None:
                    physics.set_wind(vortices)

    return physics.model.ptr, physics.data.ptr, reset


def physics_rates(
    p: params_lib.ParameterSet, steps: int = 100_000, repeats: int = 5, reference_steps: int = 2000
) -> dict:
    bare = _free_flight_setup(p, "bare")
    full = _free_flight_setup(p, "full")
    rb, rf = [], []
    chunk = max(1000, steps // 10)  # bare and full alternate every tenth of a run (see batch)
    for _ in range(repeats):
        tb = tf = 0.0
        done = 0
        while done < steps:
            k = min(chunk, steps - done)
            tb += k / _free_flight_loop(*bare, k)
            tf += k / _free_flight_loop(*full, k)
            done += k
        rb.append(steps / tb)
        rf.append(steps / tf)
    ref = make_physics(p, variant="reference")
    with ref.reset_context():
        ref.data.qpos[2] = 1.0
        ref.set_rotor_commands(p.hover_rotor_speed_rad_s)
        ref.data.act[:4] = p.hover_rotor_speed_rad_s
        if p.has("wind"):
            ref.set_wind(wind_lib.sample(np.random.RandomState(0), 2.0))
    t0 = time.perf_counter()
    ref.step(reference_steps)
    r_ref = reference_steps / (time.perf_counter() - t0)
    b, f = float(np.median(rb)), float(np.median(rf))
    return {
        "bare_steps_per_s": b,
        "full_steps_per_s": f,
        "full_to_bare": f / b,
        "reference_steps_per_s": r_ref,
        "full_to_reference": f / r_ref,
        "bare_runs": rb,
        "full_runs": rf,
        "steps_per_run": steps,
    }


def env_rate(task: str = "land_calm", episodes: int = 10, repeats: int = 5) -> dict:
    from baselines import make_agent

    env = suite.load("crazyflie", task)
    agent = make_agent("dslpid")
    run_episode(env, agent, episodes)  # warm-up, untimed: builds the controller, first calls
    rates, cpu_us = [], []
    outcomes = []
    for _ in range(repeats):
        steps = 0
        c0, t0 = time.process_time(), time.perf_counter()
        for s in range(episodes):
            rec = run_episode(env, agent, s)
            steps += rec["steps"]
            outcomes.append(rec["outcome"])
        rates.append(steps / (time.perf_counter() - t0))
        cpu_us.append(1e6 * (time.process_time() - c0) / steps)
    rate = float(np.median(rates))
    ctrl_hz = env.task.config.control_rate_hz
    return {
        "env_steps_per_s": rate,
        "realtime_factor": rate / ctrl_hz,
        "env_cpu_us_per_step": float(np.median(cpu_us)),
        "env_task": task,
        "env_episodes_per_run": episodes,
        "env_runs": rates,
        "env_landed_fraction": outcomes.count("landed") / len(outcomes),
    }


def step_shares(task: str = "land_calm", episodes: int = 5, python_loop: bool = False) -> dict:
    """Where a control step of the dm_control env goes: physics, firmware, task, agent, wrapper.

    ``dslpid`` lands ``episodes`` seeded episodes with timers around the parts of a control
    step: ``physics`` (:meth:`suite.physics.Physics.step`: ``mj_step`` with the plugin and the
    step guards, less the firmware it calls from Python), ``firmware`` (the Python inner loop:
    belief update, motor cut-off, DSLPID), ``task`` (``before_step``, ``after_step``,
    observation, reward, termination), ``agent`` (``act``) and ``wrapper`` (the rest:
    dm_control's Environment and the episode loop). Shares of the instrumented wall time; the
    timers' own cost goes to the parts they wrap. By default the env runs as it does
    everywhere, on the fused step, whose firmware ticks run in C inside ``physics`` (so
    ``firmware`` is 0); with ``python_loop`` the firmware is timed as a wrapped Python inner
    loop, which turns the fused step off. The keys then end in ``_python_loop``.
    """
    from baselines import make_agent

    env = suite.load("crazyflie", task)
    agent = make_agent("dslpid")
    spent = dict.fromkeys(("physics_step", "firmware", "task", "agent"), 0.0)
    clock = time.perf_counter

    def timed(fn, key):
        def wrapper(*args, **kwargs):
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[key] += clock() - t0

        return wrapper

    physics, t = env.physics, env.task
    physics.step = timed(physics.step, "physics_step")
    for name in ("before_step", "after_step", "get_observation", "get_reward", "get_termination"):
        setattr(t, name, timed(getattr(t, name), "task"))
    agent.act = timed(agent.act, "agent")

    def observe(env, timestep, action) -> None:  # noqa: ARG001
        if not python_loop:
            return
        if action is None and not getattr(env.physics.inner_loop, "timed", False):
            hook = timed(env.physics.inner_loop, "firmware")
            hook.timed = True
            env.physics.inner_loop = hook

    steps = 0
    t0 = clock()
    for s in range(episodes):
        steps += run_episode(env, agent, s, observer=observe)["steps"]
    total = clock() - t0
    parts = {
        "physics": spent["physics_step"] - spent["firmware"],
        "firmware": spent["firmware"],
        "task": spent["task"],
        "agent": spent["agent"],
    }
    parts["wrapper"] = total - sum(parts.values())
    end = "_python_loop" if python_loop else ""
    return {
        f"step_share{end}": {k: v / total for k, v in parts.items()},
        f"step_us{end}": {k: 1e6 * v / steps for k, v in parts.items()},
        f"step_share_steps{end}": steps,
        f"step_share_instrumented_steps_per_s{end}": steps / total,
    }


def hover_check(
    p: params_lib.ParameterSet,
    height_m: float = 1.0,
    duration_s: float = 8.0,
    settle_s: float = 3.0,
    control_hz: float = 100.0,
    start_offset_m=(0.1, -0.1, -0.1),
    start_yaw_rad: float = 0.3,
) -> dict:
    """DSLPID flying to and holding a set-point 1 m up in calm air, through the full physics.

    Starts at rest ``start_offset_m`` away from the set-point; the RMS and max position errors
    are over the samples after ``settle_s``. ``hover_thrust_to_weight`` is the simulator's
    rotor thrust (the plugin's actuator forces, mean over the last second) over m g.
    """
    physics = make_physics(p, variant="full")
    n_sub = int(round(1.0 / (control_hz * physics.model.opt.timestep)))
    ctrl = DSLPIDControl(p, 1.0 / control_hz)
    hover = ctrl.hover_rotor_speed_rad_s()
    target = np.array([0.0, 0.0, height_m])
    with physics.reset_context():
        physics.data.qpos[0:3] = target + np.asarray(start_offset_m)
        physics.data.qpos[3:7] = [
            math.cos(start_yaw_rad / 2),
            0.0,
            0.0,
            math.sin(start_yaw_rad / 2),
        ]
        physics.data.act[:4] = hover
        physics.set_rotor_commands(hover)
    errs, thrusts = [], []
    steps = int(round(duration_s * control_hz))
    for k in range(steps):
        kin = physics.kinematics()
        cmd = ctrl.compute(kin.position_m, kin.quaternion, kin.velocity_m_s, target, start_yaw_rad)
        physics.set_rotor_commands(cmd[0])
        physics.step(n_sub)
        t = (k + 1) / control_hz
        if t >= settle_s:
            errs.append(np.linalg.norm(physics.position() - target))
        if t >= duration_s - 1.0:
            thrusts.append(float(np.sum(physics.data.actuator_force[:4])))
    return {
        "hover_height_m": height_m,
        "hover_start_offset_m": list(start_offset_m),
        "hover_rms_error_m": float(math.sqrt(np.mean(np.square(errs)))),
        "hover_max_error_m": float(np.max(errs)),
        "hover_thrust_to_weight": float(np.mean(thrusts) / p.weight_n),
        "hover_rotor_speed_rad_s": hover,
        "hover_settle_s": settle_s,
        "hover_duration_s": duration_s,
    }


def run(
    params_name: str = params_lib.NOMINAL,
    steps: int = 100_000,
    repeats: int = 5,
    env_episodes: int = 10,
    batch_worlds: int = 1024,
    batch_threads: int = 2,
) -> dict:
    p = params_lib.load(params_name)
    out = {"params": p.summary(), "physics_rate_hz": 500.0}
    out.update(physics_rates(p, steps=steps, repeats=repeats))
    out.update(env_rate(episodes=env_episodes, repeats=repeats))
    out.update(step_shares(episodes=max(1, env_episodes // 2)))
    out.update(step_shares(episodes=max(1, env_episodes // 2), python_loop=True))
    out.update(hover_check(p))
    # the batched runs come last, after the one-thread figures (docs/design.md: why), and run
    # 5x the single-world substeps
    out.update(
        batch_rates(
            p,
            nworlds=batch_worlds,
            nthread=batch_threads,
            steps=max(10, 5 * steps // batch_worlds),
            repeats=repeats,
        )
    )
    return out


def batch_rates(
    p: params_lib.ParameterSet,
    nworlds: int = 1024,
    nthread: int = 2,
    steps: int = 200,
    repeats: int = 5,
    before: bool = True,
    model2: bool = True,
) -> dict:
    """Aggregate substeps/s of ``nworlds`` worlds in free flight on mujoco.batch, bare model
    against full physics, on the same initial state (hover, 1 m up, extreme vortices).

    ``batch_*_steps_per_s`` are wall-clock rates; ``batch_*_steps_per_cpu_s`` divide by the
    process's CPU time instead (all its threads), which a shared machine disturbs less: the
    rate ``nthread`` idle cores would give is about ``nthread`` times it. With ``before``,
    ``batch_full_before_*`` time the full physics as :class:`~suite.batched.batch.BatchPhysics`
    stepped it before its exact savings (collision detection in every world, the sensors, the
    rendering-only geoms, sites, cameras and lights, the stages that compute only zeros, MuJoCo's
    profiler timers), interleaved with the others. With ``model2``, ``batch_full_v2_*`` time
    the full physics on model 2 (:mod:`suite.model`), interleaved too, against the same bare
    model.
    """
    from suite.batched.batch import STATE_SPEC, BatchPhysics

    out = {}
    kinds = {"bare": ("bare", {}), "full": ("full", {})}
    if model2:
        kinds["full_v2"] = ("full", {"model_version": 2})
    if before:
        kinds["full_before"] = (
            "full",
            {
                "skip_contacts_in_air": False,
                "sensors": True,
                "visuals": True,
                "skip_idle_stages": False,
                "timers": True,
            },
        )
    runs = {k: [] for k in kinds}
    cpu_runs = {k: [] for k in kinds}
    batches = {}
    for kind, (variant, kwargs) in kinds.items():
        m, d, reset = _free_flight_setup(
            p, variant, model_version=kwargs.get("model_version", DEFAULT_MODEL_VERSION)
        )
        reset()
        row = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, d, row, STATE_SPEC)
        batches[kind] = (BatchPhysics(p, nworlds, nthread=nthread, variant=variant, **kwargs), row)
    # the kinds alternate every tenth of a run, so that all see the same moments of a
    # shared machine (docs/design.md)
    chunk = max(1, steps // 10)
    for _ in range(repeats):
        spent = dict.fromkeys(batches, 0.0)
        cpu = dict.fromkeys(batches, 0.0)
        for b, row in batches.values():
            b.state[:] = row
            b.step(1)  # warm the thread pool
            b.state[:] = row
        done = 0
        while done < steps:
            k = min(chunk, steps - done)
            for kind, (b, _) in batches.items():
                c0, t0 = time.process_time(), time.perf_counter()
                b.step(k)
                spent[kind] += time.perf_counter() - t0
                cpu[kind] += time.process_time() - c0
            done += k
        for kind in batches:
            runs[kind].append(nworlds * steps / spent[kind])
            cpu_runs[kind].append(nworlds * steps / max(cpu[kind], 1e-9))
    med = {k: float(np.median(v)) for k, v in runs.items()}
    cmed = {k: float(np.median(v)) for k, v in cpu_runs.items()}
    out.update(
        {
            "batch_worlds": nworlds,
            "batch_threads": batches["full"][0].nthread,
            "batch_steps_per_run": steps,
            "batch_bare_steps_per_s": med["bare"],
            "batch_full_steps_per_s": med["full"],
            "batch_full_to_bare": med["full"] / med["bare"],
            "batch_bare_steps_per_cpu_s": cmed["bare"],
            "batch_full_steps_per_cpu_s": cmed["full"],
            "batch_full_to_bare_cpu": cmed["full"] / cmed["bare"],
            "batch_bare_runs": runs["bare"],
            "batch_full_runs": runs["full"],
        }
    )
    if model2:
        out.update(
            {
                "batch_full_v2_steps_per_s": med["full_v2"],
                "batch_full_v2_to_bare": med["full_v2"] / med["bare"],
                "batch_full_v2_steps_per_cpu_s": cmed["full_v2"],
                "batch_full_v2_to_bare_cpu": cmed["full_v2"] / cmed["bare"],
                "batch_full_v2_to_full": med["full_v2"] / med["full"],
                "batch_full_v2_to_full_cpu": cmed["full_v2"] / cmed["full"],
                "batch_full_v2_runs": runs["full_v2"],
            }
        )
    if before:
        out.update(
            {
                "batch_full_before_steps_per_s": med["full_before"],
                "batch_full_before_steps_per_cpu_s": cmed["full_before"],
                "batch_full_speedup": med["full"] / med["full_before"],
                "batch_full_speedup_cpu": cmed["full"] / cmed["full_before"],
            }
        )
    return out


class _TorchThreads:
    """torch's intra-op threads set to ``n`` for a block (the MuJoCo threads take the cores;
    the SAC recipe's ``threads``), restored after.
    """

    def __init__(self, n: int = 1):
        self.n = n

    def __enter__(self):
        import torch

        self.before = torch.get_num_threads()
        torch.set_num_threads(self.n)

    def __exit__(self, *exc):
        import torch

        torch.set_num_threads(self.before)


def env_kind_rates(
    task: str = "land_extreme",
    worlds=(64, 256, 1024),
    nthread: int = 2,
    frames: int = 40_000,
    repeats: int = 3,
    min_steps: int = 150,
) -> list[dict]:
    """Frames/s of the RL envs over n batched worlds against the bare batched landing loop.

    Per world count, interleaved ``repeats`` times: ``bare`` is :meth:`VectorLanding.run` with
    ``dslpid`` (one episode per world; control steps/s), ``torchrl`` the transformed torchrl env
    (:func:`baselines.torchrl_vector_env.make_vector_torchrl_env`, ``step_and_maybe_reset``, as
    torchrl's collectors step it) and ``gymnasium`` the Gymnasium vector env (autoreset), both
    flown by the same ``dslpid`` rule (``a = (target - position) / 2`` on the env's own
    observations: torch tensors, numpy arrays), so that all three fly the same kind of
    landings; about ``frames`` frames and at least ``min_steps`` steps (about a landing's
    length, as the bare loop's one episode per world) per run, from a reset made outside the
    clock (the bare loop's clock includes its worlds' first starts). Each env's ``*_to_bare``
    is the ratio of the medians. torch runs on one thread (:class:`_TorchThreads`).
    """
    with _TorchThreads(1):
        return _env_kind_rates(task, worlds, nthread, frames, repeats, min_steps)


def _clocked(fly, *args) -> tuple[float, float, int]:
    """(wall s, process CPU s, frames) of ``fly(*args)``, which returns its frames."""
    c0, t0 = time.process_time(), time.perf_counter()
    frames = fly(*args)
    return time.perf_counter() - t0, time.process_time() - c0, frames


def _bare_frames(vec, agent, seeds) -> int:
    return sum(r["steps"] for r in vec.run(agent, seeds))


def _torchrl_frames(env, steps: int, td) -> int:
    for _ in range(steps):
        td["action"] = 0.5 * (td["target"] - td["position"])
        _, td = env.step_and_maybe_reset(td)
    return steps * env.batch_size[0]


def _gymnasium_frames(env, steps: int, obs) -> int:
    for _ in range(steps):
        obs = env.step(0.5 * (obs["target"] - obs["position"]))[0]
    return steps * env.num_envs


def _env_kind_rates(task, worlds, nthread, frames, repeats, min_steps) -> list[dict]:
    from baselines import make_agent
    from baselines.gymnasium_env import VectorLandingEnv as GymVector
    from baselines.torchrl_vector_env import make_vector_torchrl_env
    from suite.batched.vector import VectorLanding

    rows = []
    for n in worlds:
        steps = max(min_steps, frames // n)
        vec = VectorLanding(task, nworlds=n, nthread=nthread)
        tr_env = make_vector_torchrl_env(task, n, seed=0, nthread=nthread)
        gym_env = GymVector(task, num_envs=n, nthread=nthread)
        dslpid = make_agent("dslpid")
        rates = {"bare": [], "torchrl": [], "gymnasium": []}
        cpu_rates = {k: [] for k in rates}
        for rep in range(repeats):
            seeds = list(range(rep * n, (rep + 1) * n))
            for kind in rates:
                # the envs' first reset is made outside the clock
                if kind == "bare":
                    fly, fly_args = _bare_frames, (vec, dslpid, seeds)
                elif kind == "torchrl":
                    fly, fly_args = _torchrl_frames, (tr_env, steps, tr_env.reset())
                else:
                    obs = gym_env.reset(seed=rep * n)[0]
                    fly, fly_args = _gymnasium_frames, (gym_env, steps, obs)
                wall, cpu, got = _clocked(fly, *fly_args)
                rates[kind].append(got / wall)
                cpu_rates[kind].append(got / max(cpu, 1e-9))
        med = {k: float(np.median(v)) for k, v in rates.items()}
        cmed = {k: float(np.median(v)) for k, v in cpu_rates.items()}
        rows.append(
            {
                "worlds": n,
                "threads": vec.batch.nthread,
                "env_steps_per_run": steps,
                "bare_control_steps_per_s": med["bare"],
                "torchrl_frames_per_s": med["torchrl"],
                "gymnasium_frames_per_s": med["gymnasium"],
                "torchrl_to_bare": med["torchrl"] / med["bare"],
                "gymnasium_to_bare": med["gymnasium"] / med["bare"],
                "torchrl_to_bare_cpu": cmed["torchrl"] / cmed["bare"],
                "gymnasium_to_bare_cpu": cmed["gymnasium"] / cmed["bare"],
                "runs": rates,
            }
        )
    return rows


def sac_collection_rate(
    task: str = "land_extreme",
    worlds: int = 256,
    batches: int = 8,
    per_world: int = 20,
    threads: int = 2,
) -> dict:
    """Frames/s of the SAC recipe's collection into its replay buffer, without updates.

    The recipe's own parts (:func:`baselines.sac.sac.make_sac_parts` with ``collector.envs`` =
    ``worlds``, the batched env): its untrained actor sampling actions (the random phase
    before ``init_random_frames``), torchrl's collector with ``per_world`` steps of every world
    per batch, and the recipe's ``buffer.extend`` of each batch, torch on one thread and the
    worlds on ``threads`` MuJoCo threads (``collector.threads``; the frames are the same for
    any count).
    ``sac_collect_env_share`` is the share of the wall time spent in the env's own step.
    """
    with _TorchThreads(1):
        return _sac_collection_rate(task, worlds, batches, per_world, threads)


def _sac_collection_rate(task, worlds, batches, per_world, threads) -> dict:
    import torch

    from baselines.sac import sac as sac_lib
    from baselines.sac import utils as sac_utils

    cfg = sac_utils.load_config(
        overrides={
            "env": {"task": task},
            "collector": {
                "envs": worlds,
                "frames_per_batch": worlds * per_world,
                "threads": threads,
            },
        }
    )
    torch.manual_seed(0)
    parts = sac_lib.make_sac_parts(cfg, seed=0)
    collector = sac_utils.make_collector(cfg, parts.env, parts.policy)
    base = parts.env.base_env
    spent = [0.0]
    inner = base._step

    def timed_step(td):
        t0 = time.perf_counter()
        try:
            return inner(td)
        finally:
            spent[0] += time.perf_counter() - t0

    base._step = timed_step
    it = iter(collector)
    parts.buffer.extend(next(it).select(*sac_utils.BUFFER_KEYS).reshape(-1))  # warm-up
    spent[0] = 0.0
    frames = 0
    t0 = time.perf_counter()
    for _ in range(batches):
        batch = next(it)
        parts.buffer.extend(batch.select(*sac_utils.BUFFER_KEYS).reshape(-1))
        frames += batch.numel()
    wall = time.perf_counter() - t0
    collector.shutdown()
    return {
        "sac_collect_worlds": worlds,
        "sac_collect_threads": threads,
        "sac_collect_frames": frames,
        "sac_collect_frames_per_s": frames / wall,
        "sac_collect_env_share": spent[0] / wall,
        "sac_collect_buffer_len": len(parts.buffer),
    }


def scaling(
    task: str = "land_extreme",
    worlds=(1, 4, 16, 64, 256, 1024, 4096),
    workers=(1, 2),
    nthread: int = 2,
    worker_episodes: int = 400,
    p: params_lib.ParameterSet | None = None,
    env_worlds=(64, 256, 1024),
    env_frames: int = 40_000,
    env_repeats: int = 3,
    sac_worlds: int = 256,
    sac_batches: int = 8,
    model_version: int = DEFAULT_MODEL_VERSION,
) -> dict:
    """Throughput against the number of batched worlds and of worker processes.

    * ``worlds``: ``dslpid`` landings on :class:`suite.batched.vector.VectorLanding` with N worlds
      (one episode per world) on model ``model_version`` (:mod:`suite.model`), aggregate control
      steps/s and episodes/s, plus the raw batched full-physics rates (free flight) of model 1
      and model 2 and the bare model on the same N.
    * ``workers``: the single-environment path over N local worker processes
      (:mod:`leaderboard.runner.backends`), ``worker_episodes`` episodes.
    * ``env_kinds``: :func:`env_kind_rates` at ``env_worlds`` (torchrl and Gymnasium vector env
      frames/s against the bare loop, interleaved); ``sac_collection``:
      :func:`sac_collection_rate` at ``sac_worlds`` (skipped when 0).
    """
    from baselines import make_agent
    from leaderboard.runner.evaluate import evaluate_named
    from suite.batched.vector import VectorLanding

    p = p or params_lib.load(params_lib.NOMINAL)
    agent = make_agent("dslpid")
    rows = []
    for n in worlds:
        vec = VectorLanding(task, nworlds=n, nthread=nthread, model_version=model_version)
        t0 = time.perf_counter()
        recs = vec.run(agent, list(range(n)))
        wall = time.perf_counter() - t0
        steps = sum(r["steps"] for r in recs)
        phys = batch_rates(p, nworlds=n, nthread=nthread, steps=max(20, 20000 // n), repeats=1)
        rows.append(
            {
                "worlds": n,
                "threads": vec.batch.nthread,
                "episodes": n,
                "control_steps": steps,
                "wall_s": wall,
                "control_steps_per_s": steps / wall,
                "episodes_per_s": n / wall,
                "batch_full_steps_per_s": phys["batch_full_steps_per_s"],
                "batch_bare_steps_per_s": phys["batch_bare_steps_per_s"],
                "batch_full_before_steps_per_s": phys["batch_full_before_steps_per_s"],
                "batch_full_steps_per_cpu_s": phys["batch_full_steps_per_cpu_s"],
                "batch_full_v2_steps_per_s": phys["batch_full_v2_steps_per_s"],
                "batch_full_v2_steps_per_cpu_s": phys["batch_full_v2_steps_per_cpu_s"],
            }
        )
    wrows = []
    for w in workers:
        t0 = time.perf_counter()
        r = evaluate_named("dslpid", task, worker_episodes, seed=0, progress=False, workers=w)
        wall = time.perf_counter() - t0
        steps = sum(x["steps"] for x in r["records"])
        wrows.append(
            {
                "workers": w,
                "episodes": worker_episodes,
                "control_steps": steps,
                "wall_s": wall,
                "control_steps_per_s": steps / wall,
                "episodes_per_s": worker_episodes / wall,
            }
        )
    out = {
        "task": task,
        "agent": "dslpid",
        "model_version": model_version,
        "by_worlds": rows,
        "by_workers": wrows,
    }
    if env_worlds:
        out["env_kinds"] = env_kind_rates(
            task, env_worlds, nthread=nthread, frames=env_frames, repeats=env_repeats
        )
    if sac_worlds:
        out["sac_collection"] = sac_collection_rate(task, sac_worlds, batches=sac_batches)
    return out


def scaling_svg(result: dict) -> str:
    """A plot of :func:`scaling`'s control steps/s against log2(worlds) and workers."""
    from leaderboard.render import svg

    rows = result["by_worlds"]
    xs = [math.log2(r["worlds"]) for r in rows]
    ys = [r["control_steps_per_s"] for r in rows]
    wy = [r["control_steps_per_s"] for r in result["by_workers"]]
    ymax = max(ys + wy) * 1.1
    ax = svg.Axes(
        520,
        300,
        (min(xs) - 0.3, max(xs) + 0.3),
        (0, ymax),
        title=f"{result['agent']} on {result['task']}: aggregate control steps/s",
        xlabel="log2(batched worlds)",
        ylabel="control steps / s",
    )
    ax.frame(xticks=[round(x) for x in xs], yticks=svg.nice_ticks(0, ymax))
    ax.polyline(xs, ys, stroke=svg.color(0))
    for x, y in zip(xs, ys, strict=True):
        ax.circle(ax.x(x), ax.y(y), 3, svg.color(0))
    for r in result["by_workers"]:
        y = r["control_steps_per_s"]
        ax.polyline(
            [min(xs) - 0.3, max(xs) + 0.3], [y, y], stroke=svg.color(r["workers"]), dash="4 3"
        )
    items = [("vectorized batch (mujoco.batch)", svg.color(0))] + [
        (f"single env, {r['workers']} worker process(es)", svg.color(r["workers"]))
        for r in result["by_workers"]
    ]
    return ax.svg("scaling") + svg.legend(items, 520)
