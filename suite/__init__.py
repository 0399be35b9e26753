"""crazyland's landing suite, with dm_control.suite's conventions.

    import suite
    env = suite.load(domain_name="crazyflie", task_name="land_strong", task_kwargs={"random": 0})
    timestep = env.reset()

``ALL_TASKS`` and ``BENCHMARKING`` are tuples of (domain, task) pairs. Task kwargs: ``random``
(seed or RandomState), ``params`` (parameter set name or path), ``variant`` (``"full"`` or
``"reference"``) and any :class:`suite.landing.LandingConfig` field to override (an override
makes a different task: results with overrides are not benchmark results).
"""

from __future__ import annotations

import inspect
import os
import sys


def _default_gl_backend() -> None:
    """Picks MuJoCo's headless GL on Linux without a display, before mujoco is imported.

    EGL when libEGL is installed, else rendering off. An explicit MUJOCO_GL always wins.
    """
    if "MUJOCO_GL" in os.environ or sys.platform != "linux" or os.environ.get("DISPLAY"):
        return
    import ctypes.util

    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "disable"


_default_gl_backend()

from suite import crazyflie  # noqa: E402  (after the GL backend choice)
from suite.crazyflie import TaskArgumentError as TaskArgumentError  # noqa: E402

_DOMAINS = {"crazyflie": crazyflie}


def _tasks(tag: str | None = None) -> tuple[tuple[str, str], ...]:
    out: list[tuple[str, str]] = []
    for domain_name, domain in _DOMAINS.items():
        names = domain.SUITE.tagged(tag) if tag else domain.SUITE
        out.extend((domain_name, t) for t in names)
    return tuple(out)


ALL_TASKS = _tasks()
BENCHMARKING = _tasks("benchmarking")
TASKS_BY_DOMAIN = {d: tuple(t for dd, t in ALL_TASKS if dd == d) for d in _DOMAINS}


class UnknownTaskError(ValueError):
    """An unknown domain or task name; the message lists the valid ones."""


def load(domain_name: str, task_name: str, task_kwargs=None, environment_kwargs=None):
    """Build a task's environment (dm_control.suite.load's signature)."""
    if domain_name not in _DOMAINS:
        raise UnknownTaskError(f"unknown domain {domain_name!r}; valid: {', '.join(_DOMAINS)}")
    domain = _DOMAINS[domain_name]
    if task_name not in domain.SUITE:
        raise UnknownTaskError(
            f"unknown task {task_name!r} in domain {domain_name!r}; valid: "
            f"{', '.join(domain.SUITE)}"
        )
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    fn = domain.SUITE[task_name]
    inspect.signature(fn)  # raises if the task function is malformed
    return fn(**kwargs)
