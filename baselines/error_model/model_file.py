"""The error-model file: a small JSON, written atomically, read strictly.

Fields (``format`` ``crazyland-error-model-v1``; every field required, no others allowed)::

  basis                  "spherical" | "body3" | "rich"   (:class:`~.basis.Basis`)
  N                      lattice points (3 for body3: the body axes)
  alpha                  scale of Eq. 2 (m of error per m flown per unit coefficient)
  coefficients           N numbers c_i
  extra_coefficients     rich basis: {"gain_body": 3 x 3, "yaw_per_s": number}; else {}
  body_drift_per_m       w = alpha sum_i c_i b_i (3 numbers, body frame): derived, checked
  airframe               the airframe the flights were flown with (null: unknown / real data)
  calibration_flights    the flight ids (M of them)
  singular_values        of the 3 M x P design matrix, largest first
  rank                   singular values kept by the pseudoinverse
  rcond                  the relative cut-off of the pseudoinverse
  fit_residual_m         RMS over the calibration flights of |e_k - X_k c| (m)
  prefit_residual_m      RMS of |e_k| before the fit (m)
  provenance             free-form: how the flights were flown (task, pilot, seeds, data)

A file that breaks any of this is refused with a :class:`~.basis.ErrorModelError` naming the
file and the field.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from baselines.error_model.basis import BASES, Basis, ErrorModelError, LinearRate
from baselines.error_model.fit import Fit
from suite.io import dumps_json, write_json

FORMAT = "crazyland-error-model-v1"
FIELDS = (
    "format",
    "basis",
    "N",
    "alpha",
    "coefficients",
    "extra_coefficients",
    "body_drift_per_m",
    "airframe",
    "calibration_flights",
    "singular_values",
    "rank",
    "rcond",
    "fit_residual_m",
    "prefit_residual_m",
    "provenance",
)


@dataclass(frozen=True)
class ErrorModel:
    """A calibrated error model (what the file holds); :attr:`rate` is what the drone runs."""

    basis: Basis
    coefficients: np.ndarray
    extra: dict
    airframe: int | None
    calibration_flights: tuple[str, ...]
    singular_values: np.ndarray
    rank: int
    rcond: float
    fit_residual_m: float
    prefit_residual_m: float
    provenance: dict = field(default_factory=dict)
    source: str | None = None  # the file it was read from

    @classmethod
    def from_fit(cls, fit: Fit, airframe: int | None, provenance: dict | None = None):
        n = fit.basis.n_points
        extra = {}
        if fit.basis.kind == "rich":
            extra = {
                "gain_body": fit.coefficients[n : n + 9].reshape(3, 3).tolist(),
                "yaw_per_s": float(fit.coefficients[n + 9]),
            }
        return cls(
            fit.basis,
            np.asarray(fit.coefficients[:n], dtype=float),
            extra,
            airframe,
            fit.flight_ids,
            np.asarray(fit.singular_values, dtype=float),
            fit.rank,
            fit.rcond,
            fit.fit_residual_m,
            fit.prefit_residual_m,
            dict(provenance or {}),
        )

    @property
    def all_coefficients(self) -> np.ndarray:
        if self.basis.kind != "rich":
            return self.coefficients
        return np.concatenate(
            [
                self.coefficients,
                np.asarray(self.extra["gain_body"], dtype=float).reshape(-1),
                [float(self.extra["yaw_per_s"])],
            ]
        )

    @property
    def rate(self) -> LinearRate:
        return LinearRate.from_elementary(self.basis.elementary_map() @ self.all_coefficients)

    @property
    def flights(self) -> int:
        return len(self.calibration_flights)

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "basis": self.basis.kind,
            "N": int(self.basis.n_points),
            "alpha": float(self.basis.alpha),
            "coefficients": [float(x) for x in self.coefficients],
            "extra_coefficients": self.extra,
            "body_drift_per_m": [float(x) for x in self.rate.drift_per_m_body],
            "airframe": self.airframe,
            "calibration_flights": list(self.calibration_flights),
            "singular_values": [float(x) for x in self.singular_values],
            "rank": int(self.rank),
            "rcond": float(self.rcond),
            "fit_residual_m": float(self.fit_residual_m),
            "prefit_residual_m": float(self.prefit_residual_m),
            "provenance": self.provenance,
        }

    def digest(self) -> str:
        """sha256 of the canonical JSON (what an eval result records)."""
        return hashlib.sha256(dumps_json(self.to_json()).encode()).hexdigest()

    def describe(self) -> dict:
        """What a result file records about the model it used."""
        return {
            "source": self.source,
            "sha256": self.digest(),
            "basis": self.basis.kind,
            "N": int(self.basis.n_points),
            "alpha": float(self.basis.alpha),
            "airframe": self.airframe,
            "calibration_flights": self.flights,
            "fit_residual_m": float(self.fit_residual_m),
            "body_drift_per_m": [float(x) for x in self.rate.drift_per_m_body],
        }


def save(model: ErrorModel, path) -> Path:

    return write_json(path, model.to_json())


def _numbers(where: str, value, shape) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ErrorModelError(f"{where} must be numbers") from None
    if isinstance(value, (str, bool)) or a.shape != shape:
        raise ErrorModelError(f"{where} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ErrorModelError(f"{where} must be finite (no NaN or inf)")
    return a


def from_json(doc, source: str = "<error model>") -> ErrorModel:
    """Check every field of a parsed error-model document (see the module docstring)."""
    where = source
    if not isinstance(doc, dict):
        raise ErrorModelError(f"{where}: an error model is a JSON object")
    missing = [k for k in FIELDS if k not in doc]
    if missing:
        raise ErrorModelError(f"{where}: missing field(s) {', '.join(missing)}")
    unknown = sorted(set(doc) - set(FIELDS))
    if unknown:
        raise ErrorModelError(f"{where}: unknown field(s) {', '.join(unknown)}")
    if doc["format"] != FORMAT:
        raise ErrorModelError(f"{where}: field 'format' is {doc['format']!r}, expected {FORMAT!r}")
    if doc["basis"] not in BASES:
        raise ErrorModelError(
            f"{where}: field 'basis' is {doc['basis']!r}; valid: {', '.join(BASES)}"
        )
    n = doc["N"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ErrorModelError(f"{where}: field 'N' must be a whole number >= 1, got {n!r}")
    alpha = doc["alpha"]
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)):
        raise ErrorModelError(f"{where}: field 'alpha' must be a number, got {alpha!r}")
    try:
        basis = Basis(doc["basis"], n, float(alpha))
    except ErrorModelError as e:
        raise ErrorModelError(f"{where}: {e}") from None
    coeffs = doc["coefficients"]
    if not isinstance(coeffs, list):
        raise ErrorModelError(f"{where}: field 'coefficients' must be a list of N numbers")
    if len(coeffs) != n:
        raise ErrorModelError(
            f"{where}: field 'N' is {n} but 'coefficients' has {len(coeffs)} entries"
        )
    c = _numbers(f"{where}: field 'coefficients'", coeffs, (n,))
    extra = doc["extra_coefficients"]
    if not isinstance(extra, dict):
        raise ErrorModelError(f"{where}: field 'extra_coefficients' must be an object")
    if basis.kind == "rich":
        if set(extra) != {"gain_body", "yaw_per_s"}:
            raise ErrorModelError(
                f"{where}: the rich basis needs extra_coefficients "
                f"'gain_body' and 'yaw_per_s' (and nothing else)"
            )
        _numbers(f"{where}: field 'extra_coefficients.gain_body'", extra["gain_body"], (3, 3))
        _numbers(f"{where}: field 'extra_coefficients.yaw_per_s'", extra["yaw_per_s"], ())
    elif extra:
        raise ErrorModelError(
            f"{where}: field 'extra_coefficients' must be empty for the {basis.kind} basis"
        )
    af = doc["airframe"]
    if af is not None and (isinstance(af, bool) or not isinstance(af, int) or af < 0):
        raise ErrorModelError(f"{where}: field 'airframe' must be a whole number >= 0 or null")
    ids = doc["calibration_flights"]
    if not isinstance(ids, list) or not ids or not all(isinstance(i, str) for i in ids):
        raise ErrorModelError(
            f"{where}: field 'calibration_flights' must be a non-empty list of flight ids"
        )
    sv = doc["singular_values"]
    if not isinstance(sv, list) or not sv:
        raise ErrorModelError(f"{where}: field 'singular_values' must be a non-empty list")
    s = _numbers(f"{where}: field 'singular_values'", sv, (len(sv),))
    if np.any(np.diff(s) > 1e-12 * max(1.0, float(s[0]))) or np.any(s < 0):
        raise ErrorModelError(f"{where}: field 'singular_values' must be >= 0 and largest first")
    if len(s) != min(3 * len(ids), basis.size):
        raise ErrorModelError(
            f"{where}: field 'singular_values' has {len(s)} entries; "
            f"{len(ids)} flights and {basis.size} coefficients give "
            f"{min(3 * len(ids), basis.size)}"
        )
    rank = doc["rank"]
    if isinstance(rank, bool) or not isinstance(rank, int) or not 0 <= rank <= len(s):
        raise ErrorModelError(f"{where}: field 'rank' must be a whole number in 0..{len(s)}")
    scalars = {}
    for k in ("rcond", "fit_residual_m", "prefit_residual_m"):
        v = doc[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ErrorModelError(f"{where}: field {k!r} must be a finite number >= 0")
        scalars[k] = float(v)
    if not isinstance(doc["provenance"], dict):
        raise ErrorModelError(f"{where}: field 'provenance' must be an object")
    model = ErrorModel(
        basis,
        c,
        {k: extra[k] for k in extra},
        af,
        tuple(ids),
        s,
        rank,
        scalars["rcond"],
        scalars["fit_residual_m"],
        scalars["prefit_residual_m"],
        dict(doc["provenance"]),
        source,
    )
    w = _numbers(f"{where}: field 'body_drift_per_m'", doc["body_drift_per_m"], (3,))
    derived = model.rate.drift_per_m_body
    if not np.allclose(w, derived, rtol=1e-9, atol=1e-12):
        raise ErrorModelError(
            f"{where}: field 'body_drift_per_m' {w.tolist()} does not equal "
            f"alpha sum_i c_i b_i = {derived.tolist()} (edited or corrupt)"
        )
    return model


def load(path) -> ErrorModel:
    """Read an error-model file strictly; every problem is an ErrorModelError naming it."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ErrorModelError(f"{p}: no such error-model file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as e:
        raise ErrorModelError(f"{p}: cannot read the error model ({type(e).__name__})") from None
    try:
        doc = json.loads(text)
    except RecursionError:
        raise ErrorModelError(f"{p}: not an error model (JSON nested too deeply)") from None
    except json.JSONDecodeError as e:
        raise ErrorModelError(f"{p}: not valid JSON ({e.msg} at line {e.lineno})") from None
    return from_json(doc, str(p))
