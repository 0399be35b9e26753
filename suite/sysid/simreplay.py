"""Replaying flight logs through the MuJoCo simulator: the error of a parameter set.

From a logged state (centre of mass, velocity, attitude, body rates; every ``stride_s`` where
the next ``horizon_s`` of samples is good, :func:`suite.sysid.rollout.start_points`, the same
start points and horizon as the regression's rollout error) the simulator built from a
parameter set (:func:`suite.crazyflie.make_physics`, the full model with its C plugin) is
stepped open loop with the logged rotor commands, held over each sample interval, and the
distance between the simulated and the logged centre of mass at the end is the error.

The commands are what the parameter set makes of the log's inputs: rotor speeds as logged
(rpm), or PWM and the logged battery voltage through the set's motor map
(:func:`command_rad_s`; the set's battery model is not flown, the logged voltage is the
input). Everything else (mass, inertia, centre of mass, per-rotor thrust
scales, yaw torque, motor lag, drag, steady wind, ground effect, the rotor-speed limit) is
whatever the simulator builds from the set; nothing is added here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from suite import params as params_lib
from suite.dynamics.rotations import quat_to_mat
from suite.flightlog import FlightLog
from suite.sysid.data import FlightData, commands_rad_s
from suite.sysid.motor_map import declared
from suite.sysid.rollout import start_points

#: the simulator's substep (s), the benchmark's physics step; a sample interval is a whole
#: number of substeps (the step is shortened to fit when the log's period is not a multiple)
SUBSTEP_S = 0.002


@dataclass
class Replay:
    """One flight replayed: the start samples, the errors (m) and, when kept, the simulated
    centre-of-mass paths (starts, steps + 1, 3) in the log's (rest-aligned) world frame.
    """

    flight_id: str
    starts: np.ndarray
    steps: int
    errors_m: np.ndarray
    paths_m: np.ndarray | None = None
    clipped_fraction: float = 0.0  # commanded rotor speeds above the set's limit


def command_rad_s(p: params_lib.ParameterSet, log: FlightLog) -> np.ndarray:
    """(n, 4) rotor-speed commands (rad/s) that the parameter set makes of a log's inputs.

    Rotor-speed logs: the logged rpm. PWM logs: the set's ``[motor_map]`` (or DSLPID's line
    when it declares none); its battery term scales thrust by ``1 + thrust_per_volt (vbat -
    vbat_ref_v)``, applied as the rotor-speed factor whose square it is, with the voltage
    logged at the end of each sample interval (measured under that interval's command).
    """
    if log.input_kind == "rpm":
        return log.rpm * (2.0 * np.pi / 60.0)
    return commands_rad_s(declared(p), log.pwm, log["vbat"] if log.has("vbat") else None)


class Simulator:
    """The MuJoCo model of a parameter set, set to logged states and stepped with commands."""

    def __init__(self, p: params_lib.ParameterSet, sample_dt_s: float):
        from suite import model as model_lib
        from suite.crazyflie import make_physics

        n = max(1, int(np.ceil(sample_dt_s / SUBSTEP_S - 1e-9)))
        self.timestep_s = sample_dt_s / n
        # the battery voltage is a logged input (command_rad_s applies it): the set's own
        # battery model, which would scale the rotor speeds a second time, is not flown
        flown = dataclasses.replace(p, effects=p.effects - {"battery"})
        self.physics = make_physics(flown, timestep_s=self.timestep_s)
        m = self.physics.model.ptr
        self.m, self.d = m, self.physics.data.ptr
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, model_lib.BODY)
        self.com_body = np.array(m.body_ipos[body], dtype=float)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, r) for r in model_lib.ROTORS]
        self.ctrl = np.array(ids)
        adr = [int(m.actuator_actadr[i]) for i in ids]
        self.act = np.array(adr) if adr[0] >= 0 else None
        self.omega_max = float(m.actuator_ctrlrange[ids[0], 1])

    def set_state(self, p_com, v_com, q, w_body, omega) -> None:
        """Puts the drone at a centre-of-mass state (world; body rates) with rotor speeds."""
        m, d = self.m, self.d
        mujoco.mj_resetData(m, d)
        R = quat_to_mat(q[None])[0]
        r = R @ self.com_body
        d.qpos[0:3] = p_com - r
        d.qpos[3:7] = q
        d.qvel[0:3] = v_com - np.cross(R @ w_body, r)
        d.qvel[3:6] = w_body
        if self.act is not None:
            d.act[self.act] = np.minimum(omega, self.omega_max)
        d.ctrl[self.ctrl] = omega

    def step(self, omega, dt_s: float) -> None:
        """Holds the rotor commands (rad/s) for one sample interval."""
        self.d.ctrl[self.ctrl] = omega
        mujoco.mj_step(self.m, self.d, max(1, int(round(dt_s / self.timestep_s))))

    def com(self) -> np.ndarray:
        d = self.d
        return d.qpos[0:3] + quat_to_mat(np.asarray(d.qpos[3:7])[None])[0] @ self.com_body


def replay_flight(
    p: params_lib.ParameterSet,
    log: FlightLog,
    fd: FlightData,
    horizon_s: float,
    stride_s: float,
    starts: np.ndarray | None = None,
    keep_paths: bool = False,
    sim: Simulator | None = None,
) -> Replay:
    """Replays one flight through the simulator of ``p`` (see the module docstring).

    ``fd`` gives the logged states and the good samples (:func:`suite.sysid.data.prepare`);
    ``starts`` fixes the start samples (so that two sets are compared on the same ones).
    """
    s, steps = start_points(fd, horizon_s, stride_s)
    if starts is None:
        starts = s
    dt = float(np.median(np.diff(fd.t)))
    sim = sim or Simulator(p, dt)
    cmd = command_rad_s(p, log)
    start_omega = start_rotor_speeds(p, log, fd.t, cmd)
    errors = np.empty(starts.size)
    paths = np.empty((starts.size, steps + 1, 3)) if keep_paths else None
    for i, k in enumerate(starts):
        sim.set_state(fd.p[k], fd.v[k], fd.q[k], fd.w[k], start_omega[k])
        if keep_paths:
            paths[i, 0] = sim.com()
        for j in range(steps):
            sim.step(cmd[k + j], fd.t[k + j + 1] - fd.t[k + j])
            if keep_paths:
                paths[i, j + 1] = sim.com()
        errors[i] = np.linalg.norm(sim.com() - fd.p[k + steps])
    used = np.zeros(fd.t.size, bool)
    for k in starts:
        used[k : k + steps] = True
    clipped = float(np.mean(cmd[used] > sim.omega_max)) if used.any() else 0.0
    return Replay(fd.flight_id, np.asarray(starts), steps, errors, paths, clipped)


def start_rotor_speeds(p: params_lib.ParameterSet, log: FlightLog, t, cmd) -> np.ndarray:
    """(n, 4) rotor speeds (rad/s) to start a replay from: measured ones where the log has
    them (``rpm_actual1..4``), else the commands through the set's motor lag from a settled
    start (the commands themselves without a lag).
    """
    names = [f"rpm_actual{i}" for i in range(1, 5)]
    if all(n in log.extras for n in names):
        return np.stack([np.asarray(log.extras[n], float) for n in names], axis=1) * (
            2.0 * np.pi / 60.0
        )
    return _lagged(t, cmd, p.motor_tau_s if p.has("motor_lag") else 0.0)


def _lagged(t: np.ndarray, cmd: np.ndarray, tau_s: float) -> np.ndarray:
    """Rotor speeds at every sample through a first-order lag from a settled start."""
    if tau_s <= 0.0:
        return cmd
    cmd = np.nan_to_num(cmd)
    decay = np.exp(-np.diff(t) / tau_s)
    omega = np.empty_like(cmd)
    omega[0] = cmd[0]
    for k in range(decay.size):
        omega[k + 1] = cmd[k] + (omega[k] - cmd[k]) * decay[k]
    return omega


def rms(errors) -> float:
    """RMS of a list of error arrays (NaN when there are none)."""
    parts = [np.asarray(e) for e in errors if np.asarray(e).size]
    if not parts:
        return float("nan")
    return float(np.sqrt(np.mean(np.concatenate(parts) ** 2)))
