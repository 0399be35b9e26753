"""Counting the floating-point operations that code performs, by running it on counting numbers.

:class:`Counted` is a float that adds one to its :class:`OpCount` for every arithmetic operation
it takes part in (``+ - * /``, negation); :class:`CountingMath` stands in for the ``math`` module
and counts ``sqrt`` and ``sin``/``cos``. numpy arrays of :class:`Counted` (``dtype=object``)
count their element operations too, so the code under test runs unchanged: the figures are
what it does, not what a comment says it does. Adding or multiplying by an exact integer 0 or 1
(numpy's object reductions start from them) is not counted.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from unittest import mock

import numpy as np


@dataclass
class OpCount:
    """Operations counted so far: arithmetic, square roots and sines/cosines."""

    arithmetic: int = 0
    sqrt: int = 0
    sin_cos: int = 0
    by_op: dict[str, int] = field(default_factory=dict)

    def add(self, op: str) -> None:
        """Counts one arithmetic operation ``op``."""
        self.arithmetic += 1
        self.by_op[op] = self.by_op.get(op, 0) + 1

    def reset(self) -> None:
        """Starts counting from zero."""
        self.arithmetic = self.sqrt = self.sin_cos = 0
        self.by_op = {}


def _trivial(x) -> bool:
    return type(x) is int and x in (0, 1)


class Counted:
    """A float that counts the operations it takes part in."""

    __slots__ = ("value", "count")

    def __init__(self, value: float, count: OpCount):
        self.value = float(value)
        self.count = count

    def _op(self, other, op: str, fn, reverse: bool = False):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Counted):
            b = other.value
        elif isinstance(other, int | float | np.floating | np.integer):
            if _trivial(other):
                a, b = (other, self.value) if reverse else (self.value, other)
                return Counted(fn(a, b), self.count)
            b = float(other)
        else:
            return NotImplemented
        self.count.add(op)
        a, b = (b, self.value) if reverse else (self.value, b)
        return Counted(fn(a, b), self.count)

    def __add__(self, o):
        return self._op(o, "+", lambda a, b: a + b)

    def __radd__(self, o):
        return self._op(o, "+", lambda a, b: a + b, True)

    def __sub__(self, o):
        return self._op(o, "-", lambda a, b: a - b)

    def __rsub__(self, o):
        return self._op(o, "-", lambda a, b: a - b, True)

    def __mul__(self, o):
        return self._op(o, "*", lambda a, b: a * b)

    def __rmul__(self, o):
        return self._op(o, "*", lambda a, b: a * b, True)

    def __truediv__(self, o):
        return self._op(o, "/", lambda a, b: a / b)

    def __rtruediv__(self, o):
        return self._op(o, "/", lambda a, b: a / b, True)

    def __neg__(self):
        self.count.add("neg")
        return Counted(-self.value, self.count)

    def __float__(self) -> float:
        return self.value


class CountingMath:
    """A stand-in for the ``math`` module that counts sqrt, sin and cos."""

    def __init__(self, count: OpCount):
        self.count = count

    def sqrt(self, x):
        self.count.sqrt += 1
        return Counted(math.sqrt(float(x)), self.count)

    def sin(self, x):
        self.count.sin_cos += 1
        return Counted(math.sin(float(x)), self.count)

    def cos(self, x):
        self.count.sin_cos += 1
        return Counted(math.cos(float(x)), self.count)

    def __getattr__(self, name):
        return getattr(math, name)


def counted(values, count: OpCount) -> np.ndarray:
    """An object array of :class:`Counted` with the values of ``values``."""
    a = np.asarray(values, dtype=float)
    out = np.empty(a.shape, dtype=object)
    for idx in np.ndindex(a.shape):
        out[idx] = Counted(a[idx], count)
    return out


@contextlib.contextmanager
def counting_math(count: OpCount, *modules):
    """Within the block, ``math`` in each of ``modules`` is a :class:`CountingMath`."""
    with contextlib.ExitStack() as stack:
        for m in modules:
            stack.enter_context(mock.patch.object(m, "math", CountingMath(count)))
        yield count
