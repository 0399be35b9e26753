"""Open-loop rollouts of a fitted model from logged states with the logged inputs.

From a logged state at t0 (position, velocity, attitude, body rates) the full rigid-body model
(:mod:`suite.sysid.terms` with fitted parameters) is integrated over ``horizon_s`` with the
logged rotor speeds (held, or lagged, per sample interval) by RK4, one step per sample
interval; the error is the distance between the predicted and the logged position at
t0 + horizon. Every start point of a flight is integrated at once (vectorized). This is the
held-out error the loop reports before and after adding an effect.
"""

from __future__ import annotations

import numpy as np

from suite.dynamics.rotations import quat_to_mat
from suite.sysid.data import FlightData
from suite.sysid.fit import ModelSpec
from suite.sysid.terms import Vehicle, fixed_part, make_state

SUBSTEPS = 1


def _quat_mul(a, b):
    w1, x1, y1, z1 = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    w2, x2, y2, z2 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=1,
    )


def accelerations(
    spec: ModelSpec, theta: np.ndarray, veh: Vehicle, p, v, q, w, omega, vbat=None
) -> np.ndarray:
    """(n, 6) [dv/dt world ; dw/dt body] of the model at states and rotor speeds."""
    R = quat_to_mat(q)
    s = make_state(p, v, R, w, veh, vbat)
    out = fixed_part(s, veh)
    k = 0
    for term in spec.terms:
        n = len(term.params)
        out += np.einsum("mcp,p->mc", term.features(s, omega), theta[k : k + n])
        k += n
    return out


def start_points(fd: FlightData, horizon_s: float, stride_s: float) -> tuple[np.ndarray, int]:
    """Start sample indices (every ~stride_s) whose whole horizon is good, and its length."""
    dt = float(np.median(np.diff(fd.t)))
    steps = max(1, int(round(horizon_s / dt)))
    every = max(1, int(round(stride_s / dt)))
    ok = fd.valid[:-1] & fd.valid[1:]
    c = np.concatenate([[0], np.cumsum(~ok)])
    n = fd.t.size
    cand = np.arange(0, n - steps, every)
    good = (c[cand + steps] - c[cand]) == 0
    return cand[good], steps


def rollout_errors(
    fd: FlightData,
    spec: ModelSpec,
    theta: np.ndarray,
    veh: Vehicle,
    horizon_s: float,
    stride_s: float,
) -> np.ndarray:
    """Position errors (m) at the end of the horizon, one per start point of the flight."""
    return rollout_many([fd], spec, theta, veh, horizon_s, stride_s)[0]


def rollout_many(
    flights: list[FlightData],
    spec: ModelSpec,
    theta: np.ndarray,
    veh: Vehicle,
    horizon_s: float,
    stride_s: float,
) -> list[np.ndarray]:
    """:func:`rollout_errors` for several flights at once (one batch, same model)."""
    starts, lengths, offset = [], [], 0
    t, p, v, q, w, u0, u1, vb = [], [], [], [], [], [], [], []
    steps = None
    for fd in flights:
        s, k = start_points(fd, horizon_s, stride_s)
        steps = k if steps is None else steps
        if k != steps:  # a different sample period: its own batch
            return [rollout_many([f], spec, theta, veh, horizon_s, stride_s)[0] for f in flights]
        a, b = fd.rotor_speeds(spec.tau_s, spec.motor_map)
        pad = np.zeros((1, 4))
        t.append(fd.t)
        p.append(fd.p)
        v.append(fd.v)
        q.append(fd.q)
        w.append(fd.w)
        u0.append(np.concatenate([a, pad]))
        u1.append(np.concatenate([b, pad]))
        vb.append(fd.vbat if fd.vbat is not None else np.zeros(fd.t.size))
        starts.append(s + offset)
        lengths.append(s.size)
        offset += fd.t.size
    has_vbat = all(fd.vbat is not None for fd in flights)
    t, p_log, v_log, q_log, w_log, u0, u1, vb = (
        np.concatenate(x) for x in (t, p, v, q, w, u0, u1, vb)
    )
    idx = np.concatenate(starts)
    if idx.size == 0:
        return [np.zeros(0) for _ in flights]
    p, v, q, w = p_log[idx].copy(), v_log[idx].copy(), q_log[idx].copy(), w_log[idx].copy()

    def deriv(p, v, q, w, omega, vbat):
        acc = accelerations(spec, theta, veh, p, v, q, w, omega, vbat)
        qdot = 0.5 * _quat_mul(q, np.concatenate([np.zeros((len(q), 1)), w], axis=1))
        return v, acc[:, :3], qdot, acc[:, 3:]

    for j in range(steps):
        k = idx + j
        dt = (t[k + 1] - t[k])[:, None]
        vbat = vb[k] if has_vbat else None
        h = dt / SUBSTEPS
        for sub in range(SUBSTEPS):
            f0, f1 = sub / SUBSTEPS, (sub + 1) / SUBSTEPS
            om_a = u0[k] + (u1[k] - u0[k]) * f0
            om_m = u0[k] + (u1[k] - u0[k]) * 0.5 * (f0 + f1)
            om_b = u0[k] + (u1[k] - u0[k]) * f1
            k1 = deriv(p, v, q, w, om_a, vbat)
            k2 = deriv(
                p + 0.5 * h * k1[0],
                v + 0.5 * h * k1[1],
                q + 0.5 * h * k1[2],
                w + 0.5 * h * k1[3],
                om_m,
                vbat,
            )
            k3 = deriv(
                p + 0.5 * h * k2[0],
                v + 0.5 * h * k2[1],
                q + 0.5 * h * k2[2],
                w + 0.5 * h * k2[3],
                om_m,
                vbat,
            )
            k4 = deriv(p + h * k3[0], v + h * k3[1], q + h * k3[2], w + h * k3[3], om_b, vbat)
            p = p + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            q = q + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            w = w + h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
    err = np.linalg.norm(p - p_log[idx + steps], axis=1)
    return np.split(err, np.cumsum(lengths)[:-1])
