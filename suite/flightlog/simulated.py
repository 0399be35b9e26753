"""Simulated flights in the flight-log schema (what ``crazyland fly`` writes).

:func:`fly` runs one seeded episode of a landing task with an agent object and records, at
every tick of the drone's inner loop (100 Hz, the firmware's rate):

- the truth: centre-of-mass position ``px..pz`` and velocity ``vx..vz`` (world), attitude
  ``qw..qz`` (body to world), body rates ``wx..wz``;
- the inputs, of the kind ``inputs`` names:

  - ``"rpm"``: ``rpm1..rpm4``, the rotor speeds the firmware commanded at that tick, which
    are held until the next tick (with an instant motor they are the rotor speeds; with a
    motor lag the rotors follow them with time constant ``rotor.motor_tau_s``);
  - ``"pwm"``: ``pwm1..pwm4`` (0-65535) and ``vbat``, what a real Crazyflie logs (the
    NanoBench importer's columns): the firmware's motor commands, the set's PWM-to-rpm line
    (``ParameterSet.motor``, which the firmware flies) inverted, 0 for a stopped motor. The
    battery turns them into rotor speeds, so the set needs the ``battery`` effect. The
    commanded rotor speeds are kept as extras ``rpm_command1..4``;
  - ``"auto"`` (the default): ``"pwm"`` when the set has the ``battery`` effect, else ``"rpm"``.

  The measured rotor speeds at the tick are kept as extras ``rpm_actual1..4``, and
  ``floor_contact`` (0/1) as well;
- ``vbat``: the battery voltage under load (V, ``Physics.battery_voltage()``), whenever the
  parameter set has the ``battery`` effect;
- the belief: ``ex..ez``, ``evx..evz``, ``eqw..eqz`` (the task's estimator).

So a real log (motor commands, motion capture, the onboard estimate) and a simulated one go
through the same pipeline. The metadata names the vehicle (mass, arm, rotor layout, parameter
set), the agent, the task (with its version) and the seed, and ``rest_pz_m``: the ``pz`` of
the drone standing on the floor, and ``physics_step_s``: the simulator's physics step (s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import suite
from suite import crazyflie
from suite.episode import run_episode
from suite.flightlog.log import FlightLog, make
from suite.params import RPM_TO_RAD_S

#: the input kinds :func:`fly` can log (its ``inputs`` argument)
INPUTS = ("auto", "rpm", "pwm")


class _Recorder:
    """Wraps the task's inner-loop hook and records one row per tick."""

    def __init__(self, task, hook):
        self.task = task
        self.hook = hook
        self.rows: list[np.ndarray] = []

    def __call__(self, physics, first: bool) -> None:
        self.hook(physics, first)
        self.record(physics)

    def record(self, physics) -> None:
        k = physics.kinematics()
        est = self.task.estimator
        row = np.concatenate(
            [
                [physics.time()],
                k.position_m,
                k.quaternion,
                k.velocity_m_s,
                k.angular_velocity_rad_s,
                physics.rotor_commands() / RPM_TO_RAD_S,
                physics.rotor_speeds() / RPM_TO_RAD_S,
                [float(physics.floor_contact())],
                est.position_m,
                est.velocity_m_s,
                est.quaternion,
                [physics.battery_voltage()],
            ]
        )
        self.rows.append(row)


_NAMES = (
    "t px py pz qw qx qy qz vx vy vz wx wy wz rpm1 rpm2 rpm3 rpm4 rpm_actual1 "
    "rpm_actual2 rpm_actual3 rpm_actual4 floor_contact ex ey ez evx evy evz eqw eqx eqy "
    "eqz vbat"
).split()
_EXTRAS = {"rpm_actual1", "rpm_actual2", "rpm_actual3", "rpm_actual4", "floor_contact"}


def fly(
    agent,
    task: str,
    seed: int,
    *,
    agent_name: str | None = None,
    params: str | None = None,
    task_kwargs: dict[str, Any] | None = None,
    inputs: str = "auto",
) -> FlightLog:
    """Flies one seeded episode with ``agent`` and returns its log (see the module docstring).

    Args:
        agent: the agent object that flies (``reset``/``act``).
        task: the landing task's name.
        seed: the episode's task seed (:func:`suite.episode.run_episode`).
        agent_name: what the log's metadata calls the agent (default: its ``name``).
        params: the parameter set the simulator flies (name or path; default the task's).
        task_kwargs: further task arguments.
        inputs: which inputs the log carries, one of :data:`INPUTS` (see the module docstring).

    Raises:
        ValueError: ``inputs`` is unknown, or ``"pwm"`` for a set without the battery effect.
    """
    if inputs not in INPUTS:
        raise ValueError(f"inputs must be one of {', '.join(INPUTS)}, got {inputs!r}")
    kwargs = dict(task_kwargs or {})
    if params is not None:
        kwargs["params"] = params
    env = suite.load("crazyflie", task, task_kwargs=kwargs)
    battery = env.physics.params.has("battery")
    requested = inputs
    if inputs == "auto":
        inputs = "pwm" if battery else "rpm"
    if inputs == "pwm" and not battery:
        raise ValueError(
            f"inputs 'pwm' need the battery effect (a PWM log carries vbat); parameter set "
            f"{env.physics.params.name!r} has none: fly inputs 'rpm'"
        )
    agent_name = agent_name or getattr(agent, "name", type(agent).__name__)
    recorders: list[_Recorder] = []

    def observe(env, timestep, action) -> None:  # noqa: ARG001 - the inner loop records
        if action is None:  # after the reset: record every inner-loop tick from here on
            recorder = _Recorder(env.task, env.physics.inner_loop)
            env.physics.inner_loop = recorder
            recorders.append(recorder)

    metrics = run_episode(env, agent, seed, observer=observe)
    physics = env.physics
    recorder = recorders[0]
    physics.inner_loop = recorder.hook
    recorder.record(physics)  # the state at the end (its input is not flown)
    data = np.array(recorder.rows)
    p = physics.params
    names = [n for n in _NAMES if n != "vbat" or p.has("battery")]
    cols = {n: data[:, _NAMES.index(n)] for n in names if n not in _EXTRAS}
    extras = {n: data[:, i] for i, n in enumerate(_NAMES) if n in _EXTRAS}
    if inputs == "pwm":
        for i in range(1, 5):
            rpm = cols.pop(f"rpm{i}")
            extras[f"rpm_command{i}"] = rpm
            cols[f"pwm{i}"] = p.motor.pwm(rpm)
    meta = {
        "flight_id": f"{agent_name}-{task}-seed{seed}",
        "origin": "simulated",
        "source": f"crazyland fly --agent {agent_name} --task {task} --seed {seed}"
        + (f" --params {params}" if params else "")
        + (f" --inputs {requested}" if requested != "auto" else ""),
        "vehicle": {
            "mass_kg": p.mass_kg,
            "arm_m": p.arm_m,
            "rotor_positions_m": [list(r) for r in p.rotor_positions_m],
            "params": p.name,
            "params_sha256": p.sha256,
        },
        "rest_pz_m": physics.rest_height(),
        "physics_step_s": float(physics.timestep()),
        "agent": agent_name,
        "task": crazyflie.task_version(task),
        "seed": int(seed),
        "inputs": inputs,
        "outcome": metrics.get("outcome"),
        "estimator": env.task.estimator.describe(),
    }
    return make(cols, meta, where=meta["flight_id"], extras=extras)
