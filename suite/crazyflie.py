"""The ``crazyflie`` domain: landing tasks at the paper's wind intensities.

Like a dm_control suite domain, each task is a small function tagged into :data:`SUITE`; all
five differ only in the wind intensity w_max (1/s). Every task has a version; a change of a
task's behaviour bumps it, and results of different versions are never compared.

=============  =======  =================================================================
task           w_max    peak speed of one vortex, w_max r exp(-1/2), r in [0.5, 2.0] m
=============  =======  =================================================================
land_calm      0.0      0 (no vortices)
land_light     0.5      0.15 - 0.61 m/s
land_moderate  1.0      0.30 - 1.21 m/s
land_strong    1.5      0.45 - 1.82 m/s
land_extreme   2.0      0.61 - 2.43 m/s
=============  =======  =================================================================

Overlapping vortices add, so the wind at a point can exceed one vortex's peak.

The five ``*_drift`` tasks (``land_calm_drift`` ... ``land_extreme_drift``) are the same five
wind intensities flown by a drifting airframe: the drone's belief (what observations, agents
and the firmware see) drifts from the truth by the hidden error parameters of the airframe
selected by the ``airframe`` task kwarg (a whole number, default
:data:`suite.drift.DEFAULT_AIRFRAME`; or an :class:`suite.drift.Airframe`, which makes the run
a non-benchmark study). See :mod:`suite.drift`. Ten benchmark tasks in all.
"""

from __future__ import annotations

import dataclasses

from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.utils import containers

from suite import model as model_lib
from suite import params as params_lib
from suite.landing import Landing, LandingConfig
from suite.params import ParameterSet
from suite.physics import Physics
from suite.reference import ReferencePhysics

SUITE = containers.TaggedTasks()

#: task name -> (w_max in 1/s, version)
TASKS: dict[str, tuple[float, int]] = {
    "land_calm": (0.0, 1),
    "land_light": (0.5, 1),
    "land_moderate": (1.0, 1),
    "land_strong": (1.5, 1),
    "land_extreme": (2.0, 1),
}

#: the model version (:mod:`suite.model`) every task version above flies: a task's version pins
#: its model, so a protocol that pins task versions pins the model too (crazyland-v1: model 1).
#: The ``model_version`` task argument flies another model as a study; its records are not
#: results of the task version.
TASK_MODEL_VERSION = 1

#: drifting-airframe task name -> its drift-free twin (same wind; see :mod:`suite.drift`)
DRIFT_TASKS: dict[str, str] = {f"{t}_drift": t for t in tuple(TASKS)}
TASKS.update({d: TASKS[t] for d, t in DRIFT_TASKS.items()})


def make_physics(
    params: ParameterSet,
    timestep_s: float = 0.002,
    variant: str = "full",
    model_version: int = model_lib.DEFAULT_MODEL_VERSION,
):
    """A Physics of the landing scene for a parameter set, model variant and model version
    (:mod:`suite.model`; the tasks fly the default, model 1).
    """
    cls = ReferencePhysics if variant == "reference" else Physics
    m = model_lib.build_model(
        params, timestep_s=timestep_s, variant=variant, model_version=model_version
    )
    physics = cls.from_model(dm_mujoco.wrapper.MjModel(m))
    physics.params = params
    physics.variant = variant
    physics.model_version = model_version
    return physics


def task_version(task_name: str) -> str:
    return f"{task_name}-v{TASKS[task_name][1]}"


def make_environment(
    config: LandingConfig,
    random=None,
    estimator=None,
    variant: str = "full",
    environment_kwargs=None,
    model_version: int = TASK_MODEL_VERSION,
) -> control.Environment:
    """A dm_control Environment for a landing configuration (on model ``model_version``: the
    benchmark tasks fly model 1, :data:`TASK_MODEL_VERSION`).
    """
    p = params_lib.load(config.params)
    physics = make_physics(
        p, timestep_s=config.physics_dt_s, variant=variant, model_version=model_version
    )
    task = Landing(config, random=random, estimator=estimator)
    kwargs = dict(environment_kwargs or {})
    kwargs.setdefault("time_limit", config.time_limit_s)
    kwargs.setdefault("control_timestep", config.control_dt_s)
    return control.Environment(physics, task, legacy_step=False, **kwargs)


class TaskArgumentError(ValueError):
    """A task keyword argument that the task does not take; the message lists the valid ones."""


def _make(
    task_name: str,
    random=None,
    environment_kwargs=None,
    params: str | None = None,
    variant: str = "full",
    estimator=None,
    _own_args: str = "estimator",
    model_version: int = TASK_MODEL_VERSION,
    **overrides,
):
    w_max, _ = TASKS[task_name]
    valid = {f.name for f in dataclasses.fields(LandingConfig)}
    unknown = sorted(set(overrides) - valid)
    if unknown:
        raise TaskArgumentError(
            f"task {task_name!r} takes no argument {', '.join(map(repr, unknown))}; valid: "
            f"random, params, variant, {_own_args}, model_version, environment_kwargs, "
            f"{', '.join(sorted(valid))}"
        )
    cfg = LandingConfig(w_max_per_s=w_max)
    if params is not None:
        overrides["params"] = params
    if overrides:
        cfg = cfg.with_overrides(**overrides)
    return make_environment(
        cfg,
        random=random,
        estimator=estimator,
        variant=variant,
        environment_kwargs=environment_kwargs,
        model_version=model_version,
    )


@SUITE.add("benchmarking")
def land_calm(random=None, environment_kwargs=None, **kwargs):
    """Land in calm air (w_max = 0)."""
    return _make("land_calm", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_light(random=None, environment_kwargs=None, **kwargs):
    """Land in light vortex wind (w_max = 0.5 1/s)."""
    return _make("land_light", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_moderate(random=None, environment_kwargs=None, **kwargs):
    """Land in moderate vortex wind (w_max = 1.0 1/s)."""
    return _make("land_moderate", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_strong(random=None, environment_kwargs=None, **kwargs):
    """Land in strong vortex wind (w_max = 1.5 1/s)."""
    return _make("land_strong", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_extreme(random=None, environment_kwargs=None, **kwargs):
    """Land in extreme vortex wind (w_max = 2.0 1/s, the top of the paper's range)."""
    return _make("land_extreme", random, environment_kwargs, **kwargs)


def _make_drift(task_name: str, random=None, environment_kwargs=None, airframe=None, **kwargs):
    from suite import drift

    if "estimator" in kwargs:
        raise TaskArgumentError(
            f"task {task_name!r} builds its own estimator from 'airframe'; "
            "pass an airframe, not an estimator"
        )
    if airframe is None:
        airframe = drift.DEFAULT_AIRFRAME
    if isinstance(airframe, drift.Airframe):
        frame = airframe
    else:
        try:
            frame = drift.airframe(airframe)
        except ValueError as e:
            raise TaskArgumentError(f"task {task_name!r}: {e}") from None
    return _make(
        task_name,
        random,
        environment_kwargs,
        estimator=drift.DriftingEstimator(frame),
        _own_args="airframe",
        **kwargs,
    )


@SUITE.add("benchmarking")
def land_calm_drift(random=None, environment_kwargs=None, **kwargs):
    """Land in calm air with a drifting airframe (task kwarg ``airframe``)."""
    return _make_drift("land_calm_drift", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_light_drift(random=None, environment_kwargs=None, **kwargs):
    """Land in light vortex wind (w_max = 0.5 1/s) with a drifting airframe."""
    return _make_drift("land_light_drift", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_moderate_drift(random=None, environment_kwargs=None, **kwargs):
    """Land in moderate vortex wind (w_max = 1.0 1/s) with a drifting airframe."""
    return _make_drift("land_moderate_drift", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_strong_drift(random=None, environment_kwargs=None, **kwargs):
    """Land in strong vortex wind (w_max = 1.5 1/s) with a drifting airframe."""
    return _make_drift("land_strong_drift", random, environment_kwargs, **kwargs)


@SUITE.add("benchmarking")
def land_extreme_drift(random=None, environment_kwargs=None, **kwargs):
    """Land in extreme vortex wind (w_max = 2.0 1/s) with a drifting airframe: both modules'
    problems at once.
    """
    return _make_drift("land_extreme_drift", random, environment_kwargs, **kwargs)
