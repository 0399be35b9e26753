"""MuJoCo's profiler clock off while crazyland steps.

MuJoCo's Python bindings install a process-wide ``mjcb_time`` callback, which ``mj_step`` calls
about 28 times a substep to fill ``MjData.timer``; no crazyland code reads those timers.
``with OFF:`` clears the callback and puts it back on leaving (also on an error); the
simulation's result does not depend on it (``tests/test_batch.py``). The C slot is written by
the extension ``suite._quadrotor`` (``timers_off``/``timers_on``, linked to the libmujoco that
``import mujoco`` loaded: ``mujoco.set_mjcb_time(None)`` leaves it set, MuJoCo 4.0.1), which
keeps one count of open blocks for the process, shared with the fused control step of
:class:`suite.physics.Physics` (which clears the clock the same way). :func:`timer_callback`
reads the slot through ctypes, for checks.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import warnings

import mujoco

from suite import _quadrotor


@functools.cache
def timer_callback() -> ctypes.c_void_p | None:
    """MuJoCo's global ``mjcb_time`` (the profiler's clock), as a ctypes pointer into the
    loaded MuJoCo library (to read it); None, with a warning, where the library is not found.
    """
    found = [
        f
        for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
        for f in glob.glob(os.path.join(os.path.dirname(mujoco.__file__), pattern))
    ]
    if not found:
        warnings.warn(
            f"MuJoCo's library was not found next to {mujoco.__file__}: its profiler slot "
            "(mjcb_time) cannot be read from Python",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return ctypes.c_void_p.in_dll(ctypes.CDLL(found[0]), "mjcb_time")


class _TimersOff:
    """A block in which MuJoCo's profiler callback is cleared, shared by every batch of the
    process: the first block to enter saves and clears it, the last to leave puts it back, so
    that batches stepped from several Python threads cannot leave it cleared (the count is
    the extension's, changed under the GIL).
    """

    def __enter__(self):
        _quadrotor.timers_off()

    def __exit__(self, *exc):
        _quadrotor.timers_on()


OFF = _TimersOff()
"""The process's one block: ``with OFF:`` steps without the profiler."""
