"""MuJoCo's profiler clock off while crazyland steps.

MuJoCo's Python bindings install a process-wide ``mjcb_time`` callback, which ``mj_step`` calls
about 28 times a substep to fill ``MjData.timer``; no crazyland code reads those timers.
``with OFF:`` clears the callback and puts it back on leaving (also on an error); the
simulation's result does not depend on it (``tests/test_batch.py``). The C slot is written
through ctypes: ``mujoco.set_mjcb_time(None)`` leaves it set (MuJoCo 4.0.1). Where MuJoCo's
library is not found, the block warns once and changes nothing (slower steps, same results).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import threading
import warnings

import mujoco


@functools.cache
def timer_callback() -> ctypes.c_void_p | None:
    """MuJoCo's global ``mjcb_time`` (the profiler's clock), as a writable ctypes pointer into
    the loaded MuJoCo library; None, with a warning, where the library is not found.
    """
    found = [
        f
        for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
        for f in glob.glob(os.path.join(os.path.dirname(mujoco.__file__), pattern))
    ]
    if not found:
        warnings.warn(
            f"MuJoCo's library was not found next to {mujoco.__file__}: crazyland steps with "
            "MuJoCo's profiler callback on (slower; the results are the same)",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return ctypes.c_void_p.in_dll(ctypes.CDLL(found[0]), "mjcb_time")


class _TimersOff:
    """A block in which MuJoCo's profiler callback is cleared, shared by every batch of the
    process: the first block to enter saves and clears it, the last to leave puts it back, so
    that batches stepped from several Python threads cannot leave it cleared.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._saved = None

    def __enter__(self):
        with self._lock:
            slot = timer_callback()
            if self._depth == 0 and slot is not None:
                self._saved = slot.value
                slot.value = None
            self._depth += 1

    def __exit__(self, *exc):
        with self._lock:
            self._depth -= 1
            slot = timer_callback()
            if self._depth == 0 and slot is not None:
                slot.value = self._saved


OFF = _TimersOff()
"""The process's one block: ``with OFF:`` steps without the profiler."""
