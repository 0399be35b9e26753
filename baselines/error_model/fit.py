"""Calibration (Eq. 3-4 of Saryazdi et al.): the coefficients from M flights by pseudoinverse.

For calibration flight k the measured error at the landing is e_k = true_k(1) - internal_k(1)
and the basis errors are e~_k^i = ((P_i - P_I)(internal_k, m_k))(1). The 3 M equations
sum_i c_i e~_k^i = e_k in the P unknowns c are solved in the least-squares, minimum-norm sense
by the Moore-Penrose pseudoinverse, computed here from the singular value decomposition of the
3 M x P design matrix X (singular values below ``rcond`` times the largest are treated as
zero). The singular values are kept: for the spherical basis only 3 of them are not zero,
whatever N is (the rank note, docs/intrinsic.md).
"""

from __future__ import annotations

import contextlib
import functools
import math
from dataclasses import dataclass

import numpy as np

from baselines.error_model.basis import Basis, ErrorModelError, Flight, LinearRate

DEFAULT_RCOND = 1e-9


@functools.cache
def _openblas():
    """(get, set) of the thread count of numpy's OpenBLAS, or None for another BLAS."""
    import ctypes
    import glob
    import os

    libs = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in sorted(glob.glob(os.path.join(libs, "lib*openblas*.so*"))):
        lib = ctypes.CDLL(path)
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    return get, put
    return None


@contextlib.contextmanager
def single_threaded_blas():
    """Run numpy's OpenBLAS on one thread inside the block, then restore its thread count.

    On busy cores OpenBLAS's threads spin-wait for each other, which makes the SVD of a small
    design matrix much slower than on one thread (docs/intrinsic.md, "Onboard cost"). With
    another BLAS this does nothing (only speed is at stake, never a result: the thread count
    does not change the factorization's maths).
    """
    api = _openblas()
    if api is None:
        yield
        return
    get, put = api
    before = int(get())
    put(1)
    try:
        yield
    finally:
        put(before)


@dataclass(frozen=True)
class Fit:
    basis: Basis
    coefficients: np.ndarray  # (P,)
    singular_values: np.ndarray  # (min(3M, P),), largest first
    rank: int
    fit_residual_m: float  # RMS over flights of |e_k - X_k c| (3-D), m
    prefit_residual_m: float  # RMS over flights of |e_k|, m
    flight_ids: tuple[str, ...]
    rcond: float

    @property
    def rate(self) -> LinearRate:
        return LinearRate.from_elementary(self.basis.elementary_map() @ self.coefficients)


def required_flights(basis: Basis) -> int:
    """The fewest flights whose 3 equations each can determine the basis' unknowns."""
    return max(1, math.ceil(basis.rank_bound / 3))


def calibrate(flights, basis: Basis, rcond: float = DEFAULT_RCOND) -> Fit:
    """Fit ``basis`` to calibration flights (each with a measured landing point)."""
    flights = list(flights)
    need = required_flights(basis)
    if len(flights) < need:
        raise ErrorModelError(
            f"the {basis.kind} basis (N = {basis.n_points}) has {basis.rank_bound} unknowns that "
            f"the flights can determine; {len(flights)} calibration flight(s) give "
            f"{3 * len(flights)} equations: need at least {need} flights"
        )
    ids = [f.flight_id for f in flights]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ErrorModelError(f"calibration flight ids must be unique; repeated: {dup[:5]}")
    for f in flights:
        if not isinstance(f, Flight):
            raise ErrorModelError(f"calibration flights must be Flight records, got {type(f)}")
    if not (math.isfinite(rcond) and 0 < rcond < 1):
        raise ErrorModelError(f"rcond must be in (0, 1), got {rcond}")
    e = np.concatenate([f.end_error_m for f in flights])
    X = basis.design(flights)
    with single_threaded_blas():
        U, s, Vt = np.linalg.svd(X, full_matrices=False)
    keep = s > rcond * s[0] if s.size and s[0] > 0 else np.zeros_like(s, dtype=bool)
    c = Vt[keep].T @ ((U[:, keep].T @ e) / s[keep])
    res = (e - X @ c).reshape(-1, 3)
    return Fit(
        basis,
        c,
        s,
        int(keep.sum()),
        float(np.sqrt(np.mean(np.sum(res * res, axis=1)))),
        float(np.sqrt(np.mean(np.sum(e.reshape(-1, 3) ** 2, axis=1)))),
        tuple(ids),
        float(rcond),
    )
