"""Many worlds of one model, stepped together on MuJoCo's thread pool (``mujoco.batch``).

The C plugin is part of the model, and its per-episode data (the vortex table, the steady wind)
and diagnostics live in ``plugin_state``, a part of MuJoCo's integration state: every world of
a batch carries its own wind, and a batch step runs the rotor forces, drag, wind and ground
effect of every substep in C, on ``nthread`` threads, without Python in the loop.
``mujoco.batch`` guarantees that a batch step equals a loop of ``mj_step`` over one MjData per
world, bit for bit, at any thread count; ``tests/test_batch.py`` checks that on this model.

Worlds are set up by writing state rows (``mjSTATE_INTEGRATION``): :func:`state_row` takes one
from a :class:`suite.physics.Physics` after the usual set-up (reset, qpos, controls, wind), so
the same code prepares a single environment and a world of a batch.

Two exact savings in the step (no result changes, ``tests/test_batch.py``): collision detection
runs only in worlds where a drone geom can reach the floor within the step (the rule of the
single-world guard ``suite._quadrotor.contacts_for``; the other worlds step on a copy of the
model with ``mjDSBL_CONTACT``, through ``mujoco.batch``'s per-world models), and the sensors
(a gyro and an accelerometer that no code path reads from a batch; the accelerometer costs
MuJoCo's post-constraint pass) are off unless ``sensors=True``. The batch's model also leaves
out what only rendering uses (the geoms that collide with nothing, the cameras, the lights and
the sites no actuator or sensor uses; without the sensors, their IMU site too) unless
``visuals=True``: the state rows, bodies, rotor sites, contacts and plugin are the model's, and
the worlds step bit for bit as on the full model (``tests/test_vector.py``,
``tests/test_batch.py``).

Three more exact savings (``skip_idle_stages``, ``timers``): stages that compute only zeros on
this model are disabled (the passive dampers and the Euler integrator's implicit damping when
no dof, tendon, flex or actuator has damping; in the contact-free model, with no equality,
limit or friction-loss constraint either, the whole constraint stage), and MuJoCo's profiler
(``mjData.timer``, which the Python bindings turn on for every process by installing the
``mjcb_time`` callback: about 28 clock reads per substep) is off while the batch steps; the
callback is put back after every call.
"""

from __future__ import annotations

import contextlib
import copy

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from suite import _quadrotor, mjtimers
from suite import model as model_lib
from suite.params import ParameterSet

STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_DSBL = mujoco.mjtDisableBit


def idle_stage_flags(m: mujoco.MjModel) -> tuple[int, int]:
    """(flags for every world, extra flags for the contact-free worlds): the mjtDisableBit bits
    of stages whose every output is zero on model ``m``, so that disabling them changes no
    result. The dampers and Euler's implicit damping when nothing has damping; the constraint
    stage when, contacts off, no equality, joint or tendon limit or friction loss is left.
    """
    flags = 0
    damping = (m.dof_damping, m.tendon_damping, m.actuator_damping, m.flex_damping)
    if m.nflex == 0 and not any(np.any(a) for a in damping):
        flags |= int(_DSBL.mjDSBL_DAMPER) | int(_DSBL.mjDSBL_EULERDAMP)
    air = 0
    limits = (m.jnt_limited, m.tendon_limited, m.dof_frictionloss, m.tendon_frictionloss)
    if m.neq == 0 and not any(np.any(a) for a in limits):
        air |= int(_DSBL.mjDSBL_CONSTRAINT)
    return flags, air


def state_row(physics) -> np.ndarray:
    """The integration state of a Physics (or any object with .model.ptr / .data.ptr)."""
    m, d = physics.model.ptr, physics.data.ptr
    row = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, row, STATE_SPEC)
    return row


def physics_model(
    params: ParameterSet,
    timestep_s: float = 0.002,
    variant: str = "full",
    sensors: bool = True,
    model_version: int = model_lib.DEFAULT_MODEL_VERSION,
) -> mujoco.MjModel:
    """The model without what only rendering uses: geoms that collide with nothing (massless,
    contype = conaffinity = 0), cameras, lights and the sites that no actuator, sensor or rotor
    uses (the target marker); without ``sensors``, also the sensors and the sites only they use
    (the IMU). Same state layout and dynamics.
    """
    version = model_version
    model_lib.build_model(params, timestep_s, variant, model_version=version)  # checks, errors
    spec = model_lib.build_spec(params, timestep_s, variant, model_version=version)
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0:
            spec.delete(g)
    for element in [*spec.cameras, *spec.lights]:
        spec.delete(element)
    if not sensors:
        for sensor in list(spec.sensors):
            spec.delete(sensor)
    used = {a.target for a in spec.actuators} | {s.objname for s in spec.sensors}
    used |= set(model_lib.ROTORS)  # model 2's plugin names its rotor sites
    for site in list(spec.sites):
        if site.name not in used:
            spec.delete(site)
    return spec.compile()


class BatchPhysics:
    """``nworlds`` worlds of a parameter set's model (``variant`` and ``model_version`` as in
    :mod:`suite.model`; the default model version is the tasks' model 1).

    Attributes ``qpos``, ``qvel``, ``act``, ``ctrl``, ``plugin_state``, ``time`` are live
    (nworlds, ...) views of the state rows (writes take effect at the next step); ``ncon`` is
    the number of contacts of each world's last substep.

    The keywords turn the exact savings of the module docstring off one by one (to time them):
    ``skip_contacts_in_air``, ``sensors``, ``visuals``, ``skip_idle_stages`` (the disable flags
    of :func:`idle_stage_flags`), ``timers`` (MuJoCo's profiler left on while the batch steps).
    """

    def __init__(
        self,
        params: ParameterSet,
        nworlds: int,
        nthread: int = 0,
        variant: str = "full",
        timestep_s: float = 0.002,
        skip_contacts_in_air: bool = True,
        sensors: bool = False,
        visuals: bool = False,
        skip_idle_stages: bool = True,
        timers: bool = False,
        model_version: int = model_lib.DEFAULT_MODEL_VERSION,
    ):
        if nworlds < 1:
            raise ValueError(f"nworlds must be at least 1, got {nworlds}")
        self.params = params
        self.variant = variant
        self.model_version = model_version
        self.model = (
            model_lib.build_model(params, timestep_s, variant, model_version=model_version)
            if visuals
            else physics_model(params, timestep_s, variant, sensors, model_version=model_version)
        )
        if not sensors:
            self.model.opt.disableflags |= int(_DSBL.mjDSBL_SENSOR)
        self._air_flags = int(_DSBL.mjDSBL_CONTACT)
        if skip_idle_stages:
            every, air = idle_stage_flags(self.model)
            self.model.opt.disableflags |= every
            self._air_flags |= air
        self._timers_block = contextlib.nullcontext() if timers else mjtimers.OFF
        self.batch = mj_batch.Batch(self.model, int(nworlds), nthread=int(nthread))
        self.nworlds = int(nworlds)
        self.skip_contacts_in_air = bool(skip_contacts_in_air)
        b = self.batch
        self.state = b.state  # (nworlds, nstate) rows
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self.time = b.bind("time")
        self.act = b.bind("act") if self.model.na else None
        self.plugin_state = b.bind("plugin_state") if self.model.nplugin else None
        self.ncon = b.bind("ncon")
        self._setup_contact_skipping(params)

    def _setup_contact_skipping(self, params: ParameterSet) -> None:
        m = self.model
        body = m.body(model_lib.BODY).id
        floor = m.geom("floor").id
        self._floor_z = float(m.geom_pos[floor, 2])
        coll = [
            g
            for g in range(m.ngeom)
            if m.geom_bodyid[g] == body and (m.geom_contype[g] or m.geom_conaffinity[g])
        ]
        self._collision_radius = max(
            float(np.linalg.norm(m.geom_pos[g] - m.body_ipos[body]) + m.geom_rbound[g])
            for g in coll
        )
        twr = params.thrust_to_weight if params is not None else 3.0
        self._max_accel = float(np.linalg.norm(m.opt.gravity)) * (1.0 + twr)
        self._model_air = copy.copy(m)
        self._model_air.opt.disableflags |= self._air_flags
        self._in_air = np.zeros(self.nworlds, dtype=bool)  # worlds on the contact-free model
        self.batch.set_models([m] * self.nworlds)

    def _choose_models(self, ids, nstep: int) -> None:
        """Puts worlds ``ids`` on the contact-free model when no drone geom can reach the floor
        in ``nstep`` substeps (``suite._quadrotor.contacts_for``'s rule), else on the model.
        """
        rows = np.arange(self.nworlds) if ids is None else np.asarray(ids)
        if not len(rows):
            return
        t_s = nstep * self.model.opt.timestep
        v = self.qvel[rows, 0:3]
        speed = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
        clearance = (
            self.qpos[rows, 2]
            - self._floor_z
            - self._collision_radius
            - speed * t_s
            - 0.5 * self._max_accel * t_s * t_s
        )
        air = (clearance > _quadrotor.CONTACT_MARGIN_M) & (speed < _quadrotor.CONTACT_MAX_SPEED_M_S)
        if (air != self._in_air[rows]).any():
            self._in_air[rows] = air
            pick = (self.model, self._model_air)
            self.batch.set_models([pick[a] for a in self._in_air.tolist()])

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    def set_rows(self, ids, rows) -> None:
        """Load integration-state rows into worlds ``ids``."""
        self.state[np.asarray(ids)] = rows

    def step(self, nstep: int = 1, ids=None) -> None:
        """Advance worlds (all, or ``ids``) by ``nstep`` substeps."""
        if self.skip_contacts_in_air:
            self._choose_models(ids, int(nstep))
        with self._timers_block:
            self.batch.step(ids=ids, nstep=int(nstep))

    def status(self) -> np.ndarray:
        """Per world, nonzero when its last call raised an error."""
        return np.asarray(self.batch.status)

    def warning_counts(self, warnings) -> np.ndarray:
        """(nworlds,) sum of the counters of the given mjtWarning values (mjWarningStat is
        (lastinfo, number) per warning).
        """
        w = self.batch.warning
        return w[:, [int(k) for k in warnings], 1].sum(axis=1)
