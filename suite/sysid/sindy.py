"""SINDy-style sparse regression of the residual over generic features of state and inputs.

Beyond the named physical candidates, the loop asks whether *any* sparse combination of
generic functions of the state and inputs explains the residual the model leaves: sequentially
thresholded least squares (STLSQ, Brunton, Proctor & Kutz, PNAS 2016) on a library of
functions, fitted per body-frame channel (the three specific-force and the three
angular-acceleration components), in the weak (window-integrated) form.

The library (per window, trapezoid means; ``T`` the modelled total rotor thrust in N, ``h`` the
mean rotor height above the floor, ``v_b`` the body-frame velocity, ``w`` the body rates,
``Tk`` rotor k's modelled thrust):

    1, v_bx, v_by, v_bz, w_x, w_y, w_z, T, T v_bx, T v_by, T v_bz, |v| v_bx, |v| v_by,
    |v| v_bz, T / h, T / h^2, T1..T4, and with a battery voltage: (vbat - 3.7), T (vbat - 3.7)

Columns are scaled to unit RMS before thresholding, so the threshold is a fraction of the
residual's own scale. The terms it keeps are reported with their coefficients; they are a
diagnostic (the simulator has no generic terms), ranked alongside the physical candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suite.sysid.data import window_average, window_rotation
from suite.sysid.terms import State

BODY_CHANNELS = ("fx_body", "fy_body", "fz_body", "wdot_x", "wdot_y", "wdot_z")
VBAT_REF_V = 3.7


def library_names(with_vbat: bool) -> list[str]:
    names = [
        "1",
        "v_bx",
        "v_by",
        "v_bz",
        "w_x",
        "w_y",
        "w_z",
        "T",
        "T*v_bx",
        "T*v_by",
        "T*v_bz",
        "|v|*v_bx",
        "|v|*v_by",
        "|v|*v_bz",
        "T/h",
        "T/h^2",
        "T1",
        "T2",
        "T3",
        "T4",
    ]
    if with_vbat:
        names += ["(vbat-3.7)", "T*(vbat-3.7)"]
    return names


def library(s: State, omega: np.ndarray, kf: np.ndarray, with_vbat: bool) -> np.ndarray:
    """(n, F) generic features at states and rotor speeds."""
    vb = np.einsum("nji,nj->ni", s.R, s.v)
    Tk = kf * omega**2
    T = Tk.sum(axis=1)
    h = np.maximum(s.h.mean(axis=1), 0.01)
    speed = np.linalg.norm(vb, axis=1)
    cols = [
        np.ones(len(s)),
        vb[:, 0],
        vb[:, 1],
        vb[:, 2],
        s.w[:, 0],
        s.w[:, 1],
        s.w[:, 2],
        T,
        T * vb[:, 0],
        T * vb[:, 1],
        T * vb[:, 2],
        speed * vb[:, 0],
        speed * vb[:, 1],
        speed * vb[:, 2],
        T / h,
        T / h**2,
        Tk[:, 0],
        Tk[:, 1],
        Tk[:, 2],
        Tk[:, 3],
    ]
    if with_vbat:
        dv = s.vbat - VBAT_REF_V
        cols += [dv, T * dv]
    return np.stack(cols, axis=1)


def window_library(design, i: int, tau: float, with_vbat: bool, motor_map=None) -> np.ndarray:
    """(m, F) window means of the library for flight i (rotor speeds through ``motor_map``,
    None for the flight's own).
    """
    fd = design.flights[i]
    a, b = design._split(i)  # noqa: SLF001 - same package
    u0, u1 = design._ends(i, tau, motor_map)  # noqa: SLF001
    kf = design.veh.kf
    return window_average(fd, library(a, u0, kf, with_vbat), library(b, u1, kf, with_vbat))


def to_body(design, flights, res_world: np.ndarray) -> np.ndarray:
    """Rotate the acceleration part of window residuals (M, 6) into the body frame."""
    R = np.concatenate(
        [window_rotation(design.flights[i]) for i in flights if design.flights[i].windows.shape[0]]
    )
    out = res_world.copy()
    out[:, :3] = np.einsum("mji,mj->mi", R, res_world[:, :3])
    return out, R


def stlsq(
    A: np.ndarray, y: np.ndarray, threshold: float, iterations: int = 10, ridge: float = 1e-6
) -> np.ndarray:
    """Sequentially thresholded least squares on columns scaled to unit RMS."""
    scale = np.sqrt(np.mean(A**2, axis=0))
    scale[scale == 0] = 1.0
    An = A / scale
    ys = float(np.sqrt(np.mean(y**2))) or 1.0
    active = np.ones(A.shape[1], dtype=bool)
    coef = np.zeros(A.shape[1])
    for _ in range(iterations):
        if not active.any():
            break
        sub = An[:, active]
        c = np.linalg.solve(sub.T @ sub + ridge * len(y) * np.eye(sub.shape[1]), sub.T @ y)
        coef[:] = 0.0
        coef[active] = c
        small = np.abs(coef) < threshold * ys
        if not (small & active).any():
            break
        active &= ~small
    return coef / scale


@dataclass
class SindyModel:
    coefficients: np.ndarray  # (6, F), body channels x library
    names: list[str]

    def predict_body(self, lib: np.ndarray) -> np.ndarray:
        return lib @ self.coefficients.T

    def terms(self, top: int = 12) -> list[dict]:
        """The kept terms, largest |coefficient * typical feature| first."""
        out = []
        for c, ch in enumerate(BODY_CHANNELS):
            for f, name in enumerate(self.names):
                if self.coefficients[c, f] != 0.0:
                    out.append(
                        {
                            "channel": ch,
                            "feature": name,
                            "coefficient": float(self.coefficients[c, f]),
                        }
                    )
        return out[: max(top, 0)] if top else out


def fit(lib: np.ndarray, res_body: np.ndarray, names: list[str], threshold: float) -> SindyModel:
    coef = np.stack([stlsq(lib, res_body[:, c], threshold) for c in range(6)])
    return SindyModel(coef, names)
