"""Model terms linear in their parameters: the declared model and the candidate effects.

The rigid-body model the loop fits is

    dv/dt     = g + sum_j theta_j . A_j(x, omega)              (world frame, m/s^2)
    d(w)/dt   = I^-1 (sum_j theta_j . Q_j(x, omega) - w x I w) (body frame, rad/s^2)

with v the centre-of-mass velocity, w the body rates, omega the four rotor speeds (rad/s) and
theta_j the parameters of term j. Every term returns its *features*: an (n, 6, p) array whose
column k is the term's contribution to [dv/dt ; dw/dt] per unit of its k-th parameter (the
torque already divided by the inertia). Pure numpy, no MuJoCo.

Rotor i sits at ``rotor_positions_m[i]`` (body frame, relative to the body origin); the centre
of mass at ``com_offset_m``; moments are taken about the centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from suite.dynamics.ground_effect import ground_effect_gain
from suite.params import RPM_TO_RAD_S, ParameterSet

CHANNELS = ("ax_world", "ay_world", "az_world", "wdot_x_body", "wdot_y_body", "wdot_z_body")


@dataclass
class State:
    """Samples of the state (n of them); see the module docstring for frames."""

    p: np.ndarray  # (n, 3) centre of mass, world, m
    v: np.ndarray  # (n, 3) world, m/s
    R: np.ndarray  # (n, 3, 3) body to world
    w: np.ndarray  # (n, 3) body rates, rad/s
    h: np.ndarray  # (n, 4) rotor heights above the floor, m
    level: np.ndarray  # (n,) |roll|, |pitch| below the ground-effect tilt limit
    vbat: np.ndarray | None = None  # (n,) V

    def __len__(self) -> int:
        return int(self.p.shape[0])


@dataclass(frozen=True)
class Vehicle:
    """What the terms need of a parameter set (SI units, rotor speeds in rad/s)."""

    mass_kg: float
    inertia_kg_m2: np.ndarray  # (3,) principal, body
    gravity_m_s2: float
    arms_m: np.ndarray  # (4, 3) rotor positions relative to the centre of mass, body
    kf: np.ndarray  # (4,) N s^2
    km: np.ndarray  # (4,) N m s^2
    yaw_sign: np.ndarray  # (4,)
    prop_radius_m: float
    ge_coeff: float
    ge_h_clip_m: float
    ge_max_tilt_rad: float
    ge_shape: str
    drag_k: tuple[float, float]  # k_xy, k_z
    steady_wind_m_s: np.ndarray
    floor_m: float
    effects: frozenset = field(default_factory=frozenset)

    @classmethod
    def from_params(cls, p: ParameterSet) -> Vehicle:
        com = np.asarray(p.com_offset_m, dtype=float)
        return cls(
            p.mass_kg,
            np.asarray(p.inertia_kg_m2, dtype=float),
            p.gravity_m_s2,
            np.asarray(p.rotor_positions_m, dtype=float) - com,
            np.asarray(p.kf_n_s2_per_rad2),
            np.asarray(p.km_nm_s2_per_rad2),
            np.asarray(p.yaw_torque_sign, dtype=float),
            p.prop_radius_m,
            p.ge_coeff,
            p.ge_h_clip_m,
            p.ge_max_tilt_rad,
            p.ge_shape,
            (p.drag_k_xy, p.drag_k_z),
            np.asarray(p.steady_wind_m_s, dtype=float) if p.has("wind") else np.zeros(3),
            p.floor_height_m,
            p.effects,
        )


def rotor_heights(p: np.ndarray, R: np.ndarray, arms: np.ndarray, floor_m: float) -> np.ndarray:
    """(n, 4) heights of the rotors above the floor (m)."""
    return p[:, 2:3] + np.einsum("nj,ij->ni", R[:, 2, :], arms) - floor_m


def make_state(p, v, R, w, vehicle: Vehicle, vbat=None) -> State:
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    lim = vehicle.ge_max_tilt_rad
    level = (np.abs(roll) < lim) & (np.abs(pitch) < lim)
    return State(p, v, R, w, rotor_heights(p, R, vehicle.arms_m, vehicle.floor_m), level, vbat)


def fixed_part(s: State, veh: Vehicle) -> np.ndarray:
    """(n, 6): gravity and the gyroscopic term -I^-1 (w x I w) without its I_zz part in the
    roll and pitch channels, which :class:`YawInertia` carries.
    """
    out = np.zeros((len(s), 6))
    out[:, 2] = -veh.gravity_m_s2
    inertia = veh.inertia_kg_m2
    no_zz = np.array([inertia[0], inertia[1], 0.0])
    out[:, 3:] = -np.cross(s.w, s.w * no_zz) / inertia
    return out


def rotor_force_features(s: State, veh: Vehicle, thrust: np.ndarray) -> np.ndarray:
    """(n, 6, 4): per rotor, a force ``thrust`` (n, 4) along body z at the rotor."""
    n = len(s)
    out = np.zeros((n, 6, 4))
    out[:, 0:3, :] = s.R[:, :, 2][:, :, None] * (thrust / veh.mass_kg)[:, None, :]
    arms = veh.arms_m
    # arm x (0, 0, T) = (arm_y T, -arm_x T, 0)
    out[:, 3, :] = arms[:, 1] * thrust / veh.inertia_kg_m2[0]
    out[:, 4, :] = -arms[:, 0] * thrust / veh.inertia_kg_m2[1]
    return out


def yaw_features(veh: Vehicle, omega: np.ndarray) -> np.ndarray:
    """(n, 4): per rotor, the body-z angular acceleration of its reaction torque."""
    return veh.yaw_sign * veh.km * omega**2 / veh.inertia_kg_m2[2]


class Term:
    """A group of features with named parameters (nominal values for the declared ones)."""

    name = "term"
    params: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    #: physically plausible range of each parameter; a fit outside it is not added
    bounds: tuple[tuple[float, float], ...] = ()
    #: the parameters are fractions of the rotor thrust: their physical values are the fitted
    #: coefficients divided by the thrust scale (reported so; bounds apply to those)
    relative = False
    #: parameters that only absorb a part of the model (not findings, not written)
    nuisance: tuple[str, ...] = ()

    def __init__(self, veh: Vehicle):
        self.veh = veh

    @property
    def nominal(self) -> np.ndarray:
        return np.zeros(len(self.params))

    def features(self, s: State, omega: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


# ---- the declared model -------------------------------------------------------------------


class Thrust(Term):
    """Rotor thrust kf_i omega_i^2 at each rotor, times a common scale (1 = the parameter
    set; it absorbs a mass or thrust-coefficient error). The force only: the roll-pitch
    torques (:class:`RotorTorque`) and the yaw reaction (:class:`YawTorque`) have scales of
    their own, since a mass error moves the force and not the torques over the inertia.
    """

    name = "thrust"
    params = ("thrust_scale",)
    units = ("1",)
    bounds = ((0.2, 5.0),)

    @property
    def nominal(self):
        return np.ones(1)

    def per_rotor(self, s: State, omega: np.ndarray) -> np.ndarray:
        thrust = self.veh.kf * omega**2
        f = rotor_force_features(s, self.veh, thrust)
        f[:, 5, :] = yaw_features(self.veh, omega)
        return f

    def features(self, s, omega):
        f = self.per_rotor(s, omega).sum(axis=2, keepdims=True)
        f[:, 3:6] = 0.0  # roll and pitch: RotorTorque; yaw: YawTorque
        return f


class OnThrust(Term):
    """A term built on the declared thrust term's per-rotor features."""

    def __init__(self, veh: Vehicle, thrust: Thrust):
        super().__init__(veh)
        self.thrust = thrust


class RotorTorque(OnThrust):
    """The rotors' roll and pitch torques (thrust times arm), with their own scale: the
    angular response to the same thrusts identifies arm / inertia, apart from the thrust to
    mass ratio the force channels identify: the scale is the set's kf arm / I_xx's, I_xx, I_yy
    -> I / scale with the set's kf.
    """

    name = "rotor_torque"
    params = ("torque_scale",)
    units = ("1",)
    bounds = ((0.33, 2.0),)  # I_xx, I_yy between 0.5 and 3 times the parameter set's

    @property
    def nominal(self):
        return np.ones(1)

    def features(self, s, omega):
        f = self.thrust.per_rotor(s, omega).sum(axis=2, keepdims=True)
        out = np.zeros_like(f)
        out[:, 3:5] = f[:, 3:5]
        return out


class Drag(Term):
    """The paper's Eq. 5: -R K R^T (v - W) Omega_sum / m, K = diag(k_xy, k_xy, k_z)."""

    name = "drag"
    params = ("k_xy_n_s_per_m_rad", "k_z_n_s_per_m_rad")
    units = ("N s/(m rad)", "N s/(m rad)")
    bounds = ((0.0, 1e-5), (0.0, 1e-5))

    @property
    def nominal(self):
        return np.array(self.veh.drag_k)

    def features(self, s, omega):
        rel_body = np.einsum("nji,nj->ni", s.R, s.v - self.veh.steady_wind_m_s)
        osum = np.abs(omega).sum(axis=1)
        out = np.zeros((len(s), 6, 2))
        fxy = rel_body.copy()
        fxy[:, 2] = 0.0
        fz = np.zeros_like(rel_body)
        fz[:, 2] = rel_body[:, 2]
        out[:, 0:3, 0] = -np.einsum("nij,nj->ni", s.R, fxy) * (osum / self.veh.mass_kg)[:, None]
        out[:, 0:3, 1] = -np.einsum("nij,nj->ni", s.R, fz) * (osum / self.veh.mass_kg)[:, None]
        return out


def shi_gain(h: np.ndarray, prop_radius_m: float, h_clip_m: float) -> np.ndarray:
    """(r_p / (4 max(h, h_clip)))^2: the Shi et al. ground-effect shape, per unit coefficient."""
    return ground_effect_gain(h, 1.0, prop_radius_m, h_clip_m, "shi")


def ground_effect_basis(
    h: np.ndarray, prop_radius_m: float, h_clip_m: float, shape: str, coeff_ref: float
) -> np.ndarray:
    """The extra thrust fraction per unit coefficient of a ground-effect shape, linear in the
    coefficient c at ``coeff_ref``: q^2 for ``"shi"`` (g = c q^2, exact), q^2 / (1 - c_ref
    q^2) for ``"cheeseman"`` (g = c q^2 / (1 - c q^2), exact at c = c_ref), q = r_p / (4 h).
    """
    q2 = shi_gain(h, prop_radius_m, h_clip_m)
    if shape == "shi":
        return q2
    if shape == "cheeseman":
        return q2 / (1.0 - coeff_ref * q2)
    raise ValueError(f"unknown ground-effect shape {shape!r}")


class GroundEffect(Term):
    """Ground effect: extra thrust kf omega_i^2 g(h_i) per rotor, g of the parameter set's
    shape (:func:`ground_effect_basis`). The rotors' extra forces act at the rotors, so the
    term has a force part (``coeff``, the set's coefficient, a fraction of the thrust like the
    thrust scale) and a roll-pitch torque part (``torque_coeff``, a nuisance: the torques over
    the inertia scale apart from the force over the mass, as the torque scale does, so one
    coefficient for both would be pulled by a mass error).
    """

    name = "ground_effect"
    params = ("coeff", "torque_coeff")
    units = ("1", "1")
    bounds = ((0.0, 100.0), (-1000.0, 1000.0))
    nuisance = ("torque_coeff",)
    relative = True

    def __init__(
        self,
        veh: Vehicle,
        h_clip_m: float | None = None,
        declared: bool = True,
        shape: str | None = None,
        coeff_ref: float | None = None,
    ):
        super().__init__(veh)
        self.h_clip_m = veh.ge_h_clip_m if h_clip_m is None else h_clip_m
        self.declared = declared
        self.shape = veh.ge_shape if shape is None else shape
        self.coeff_ref = veh.ge_coeff if coeff_ref is None else coeff_ref

    @property
    def nominal(self):
        c = self.veh.ge_coeff if self.declared else 0.0
        return np.array([c, c])

    def features(self, s, omega):
        gain = ground_effect_basis(
            s.h, self.veh.prop_radius_m, self.h_clip_m, self.shape, self.coeff_ref
        )
        thrust = self.veh.kf * omega**2 * gain * s.level[:, None]
        f = rotor_force_features(s, self.veh, thrust).sum(axis=2)
        out = np.zeros((len(s), 6, 2))
        out[:, 0:3, 0] = f[:, 0:3]
        out[:, 3:5, 1] = f[:, 3:5]
        return out


class GroundEffectShape(GroundEffect):
    """The ground effect of another shape than the set's (:func:`ground_effect_basis` at
    ``coeff_ref``), replacing the declared one: the coefficient's search grid is the
    candidate's (:func:`suite.sysid.trace.shape_candidate`).
    """

    name = "ground_effect_shape"

    def __init__(self, veh: Vehicle, shape: str, coeff_ref: float):
        super().__init__(veh, declared=False, shape=shape, coeff_ref=coeff_ref)


# ---- candidate effects --------------------------------------------------------------------


class RotorAsymmetry(OnThrust):
    """One thrust scale per rotor (a weak or strong motor), on the rotor's thrust, torques
    and yaw reaction; replaces the common thrust, roll-pitch and yaw scales.
    """

    name = "motor_asymmetry"
    params = ("thrust_scale_1", "thrust_scale_2", "thrust_scale_3", "thrust_scale_4")
    units = ("1", "1", "1", "1")
    bounds = ((0.2, 2.0),) * 4
    replaces = ("thrust", "rotor_torque", "yaw_torque")

    @property
    def nominal(self):
        return np.ones(4)

    def features(self, s, omega):
        return self.thrust.per_rotor(s, omega)


class Battery(Term):
    """Thrust and rotor torques changing with the battery voltage: kf omega^2 (1 + b (vbat -
    v_ref)) at a given command. The simulator scales every rotor's speed, so the rotor's force,
    roll-pitch torque and yaw reaction alike; the three have a coefficient each here (the
    torques' beside the force's), since the declared roll-pitch and yaw scales are fitted apart
    from the thrust scale and a torque share tied to the force's would bias them.
    ``thrust_per_volt`` is the set's ``motor_map.thrust_per_volt``.
    """

    name = "battery_voltage"
    params = ("thrust_per_volt", "roll_pitch_torque_per_volt", "yaw_torque_per_volt")
    units = ("1/V", "1/V", "1/V")
    bounds = ((-1.0, 2.0), (-5.0, 5.0), (-5.0, 5.0))
    relative = True

    def __init__(self, veh: Vehicle, thrust: Thrust, vbat_ref_v: float):
        super().__init__(veh)
        self.thrust = thrust
        self.vbat_ref_v = vbat_ref_v

    def features(self, s, omega):
        f = self.thrust.per_rotor(s, omega).sum(axis=2) * (s.vbat - self.vbat_ref_v)[:, None]
        out = np.zeros((len(s), 6, 3))
        out[:, 0:3, 0] = f[:, 0:3]
        out[:, 3:5, 1] = f[:, 3:5]
        out[:, 5, 2] = f[:, 5]
        return out


class LinearDrag(Term):
    """Drag proportional to the airspeed, -R D R^T v / m, D = diag(d_xy, d_xy, d_z)."""

    name = "drag_airspeed"
    params = ("d_xy_n_s_per_m", "d_z_n_s_per_m")
    units = ("N s/m", "N s/m")
    bounds = ((0.0, 0.2), (0.0, 0.2))

    def features(self, s, omega):
        vb = np.einsum("nji,nj->ni", s.R, s.v)
        out = np.zeros((len(s), 6, 2))
        xy = vb.copy()
        xy[:, 2] = 0.0
        z = np.zeros_like(vb)
        z[:, 2] = vb[:, 2]
        out[:, 0:3, 0] = -np.einsum("nij,nj->ni", s.R, xy) / self.veh.mass_kg
        out[:, 0:3, 1] = -np.einsum("nij,nj->ni", s.R, z) / self.veh.mass_kg
        return out


class RotorDrag(Drag):
    """Rotor-speed dependent drag (Eq. 5) when the parameter set does not declare drag."""

    name = "rotor_drag"

    @property
    def nominal(self):
        return np.zeros(2)


def _drag_matrix(s: State, veh: Vehicle, omega: np.ndarray) -> np.ndarray:
    """(n, 3, 3) R diag(k_xy, k_xy, k_z) R^T Omega_sum / m: the world acceleration per m/s of
    a uniform wind through the declared drag.
    """
    kxy, kz = veh.drag_k
    K = np.array([kxy, kxy, kz])
    osum = np.abs(omega).sum(axis=1)
    return np.einsum("nij,j,nkj->nik", s.R, K, s.R) * (osum / veh.mass_kg)[:, None, None]


class SteadyWind(Term):
    """A uniform steady horizontal wind (W_x, W_y) seen through the declared drag:
    + R K R^T W Omega_sum / m. The vertical component is a candidate of its own
    (:class:`VerticalWind`).
    """

    name = "steady_wind"
    params = ("wind_x_m_s", "wind_y_m_s")
    units = ("m/s", "m/s")
    bounds = ((-10.0, 10.0), (-10.0, 10.0))

    def features(self, s, omega):
        out = np.zeros((len(s), 6, 2))
        out[:, 0:3, :] = _drag_matrix(s, self.veh, omega)[:, :, 0:2]
        return out


class VerticalWind(Term):
    """A uniform steady vertical wind W_z seen through the declared drag. Level, its force
    k_z W_z Omega_sum / m points along the thrust and grows with the rotor speeds as the
    thrust does, so the thrust scale absorbs most of it: a candidate of its own, added only
    when it explains the held-out residual by itself.
    """

    name = "vertical_wind"
    params = ("wind_z_m_s",)
    units = ("m/s",)
    bounds = ((-3.0, 3.0),)

    def features(self, s, omega):
        out = np.zeros((len(s), 6, 1))
        out[:, 0:3, 0] = _drag_matrix(s, self.veh, omega)[:, :, 2]
        return out


class ExternalForce(Term):
    """A constant force in the world frame (N), whatever causes it."""

    name = "external_force"
    params = ("force_x_n", "force_y_n", "force_z_n")
    units = ("N", "N", "N")
    bounds = ((-1.0, 1.0),) * 3

    def features(self, s, omega):
        out = np.zeros((len(s), 6, 3))
        for k in range(3):
            out[:, k, k] = 1.0 / self.veh.mass_kg
        return out


class ComOffset(OnThrust):
    """The centre of mass off the rotors' centre by (c_x, c_y): a torque -c x F_thrust."""

    name = "com_offset"
    params = ("com_x_m", "com_y_m")
    units = ("m", "m")
    bounds = ((-0.02, 0.02), (-0.02, 0.02))

    def features(self, s, omega):
        total = (self.veh.kf * omega**2).sum(axis=1)
        inertia = self.veh.inertia_kg_m2
        out = np.zeros((len(s), 6, 2))
        out[:, 4, 0] = total / inertia[1]  # c_x: torque_y = +c_x T
        out[:, 3, 1] = -total / inertia[0]  # c_y: torque_x = -c_y T
        return out


class YawInertia(Term):
    """The yaw inertia's part of the gyroscopic coupling of roll and pitch: -w_y w_z I_zz /
    I_xx and + w_x w_z I_zz / I_yy, with ``izz_over_ixx`` = I_zz / I_xx (the set's I_xx /
    I_yy ratio kept). The yaw channel gives only km / I_zz (:class:`YawTorque`); this term is
    what tells I_zz apart, when the flights turn about z while they roll or pitch.
    """

    name = "yaw_inertia"
    params = ("izz_over_ixx",)
    units = ("1",)
    bounds = ((0.3, 2.0),)  # I_zz <= I_xx + I_yy

    @property
    def nominal(self):
        inertia = self.veh.inertia_kg_m2
        return np.array([inertia[2] / inertia[0]])

    def features(self, s, omega):
        inertia = self.veh.inertia_kg_m2
        out = np.zeros((len(s), 6, 1))
        out[:, 3, 0] = -s.w[:, 1] * s.w[:, 2]
        out[:, 4, 0] = s.w[:, 0] * s.w[:, 2] * inertia[0] / inertia[1]
        return out


class YawTorque(Term):
    """The rotors' yaw reaction torques sum_i s_i km_i omega_i^2 over I_zz, with a scale of
    their own (1 = the parameter set; a negative scale is a reaction torque of the opposite
    sign): the scale is the set's km / I_zz's.
    """

    name = "yaw_torque"
    params = ("km_scale",)
    units = ("1",)
    bounds = ((-4.0, 4.0),)

    @property
    def nominal(self):
        return np.ones(1)

    def features(self, s, omega):
        out = np.zeros((len(s), 6, 1))
        out[:, 5, 0] = yaw_features(self.veh, omega).sum(axis=1)
        return out


def rpm(omega_rad_s):
    return np.asarray(omega_rad_s) / RPM_TO_RAD_S
