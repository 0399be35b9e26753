"""The model builder: MJCF structure (assets/crazyflie) + a parameter set -> MjModel.

``cf2.xml`` holds the Crazyflie's structure and geometry; every physical constant comes from
the parameter set (:mod:`suite.params`) and is written in here, through ``mujoco.MjSpec``:
mass, inertia and centre of mass, rotor positions, thrust and torque coefficients (plugin
config and actuator gear), rotor-speed limits, the motor time constant, drag and ground-effect
coefficients, gravity and MuJoCo's fluid model (off unless the parameter set turns it on).

Variants (``variant=``):

``"full"``       every effect of the parameter set, applied per substep by the C plugin.
``"reference"``  the same model with the plugin's forces off (``mode="off"``); the Python
                 reference path (:mod:`suite.reference`) applies the forces instead.
``"bare"``       no plugin: the rotors are plain MuJoCo actuators whose force is the control
                 (N). Used by ``crazyland perf`` to time MuJoCo's own step on the same model.

Model versions (``model_version=``, default :data:`DEFAULT_MODEL_VERSION`; the changelog
``assets/crazyflie/CHANGELOG.md`` lists them). Both fly the same physics; they differ in how
MuJoCo is asked to compute it, so trajectories agree up to floating-point rounding, not bit
for bit, and results of the two are not mixed (the benchmark tasks fly model 1):

``1``  each rotor is a plugin actuator on a site transmission: MuJoCo's site Jacobian and
       gear put the thrust on the rotor axis and add the yaw reaction torque; instant motors
       (tau = 0) are MuJoCo's exact filter (``filterexact``) with tau = 0.
``2``  the plugin applies the four rotors' thrusts and yaw torques itself, as one closed-form
       wrench on the free body in its passive forces (plugin attribute ``rotor_wrench``); the
       rotor actuators keep their activations (rotor speeds, motor lag) and their forces
       (``actuator_force``, kf omega^2) on a transmission that carries nothing and costs
       almost nothing (the free joint, gear 0: no site Jacobian). Instant motors are MuJoCo's
       Euler filter (``filter``) with tau equal to the timestep, which reaches the command in
       one substep without the exact filter's ``exp(-h/tau)``. Only the ``"full"`` variant
       exists: the ``"bare"`` variant is the same plain-MuJoCo vehicle for both versions, and
       the Python reference path reads the exact filter's tau.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from suite import params as params_lib
from suite.plugin import ensure_registered

ASSET_DIR = Path(__file__).resolve().parent.parent / "assets" / "crazyflie"
ROBOT_XML = ASSET_DIR / "cf2.xml"
SCENE_XML = ASSET_DIR / "scene.xml"

BODY = "cf2"
ROOT_JOINT = "cf2_root"
PLUGIN_INSTANCE = "cf2_quadrotor"
ROTORS = tuple(f"cf2_rotor_{i}" for i in range(4))
FEET = tuple(f"cf2_foot_{i}" for i in range(4))
VARIANTS = ("full", "reference", "bare")
MODEL_VERSIONS = (1, 2)
DEFAULT_MODEL_VERSION = 1


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def rotor_yaw_m(p: params_lib.ParameterSet) -> list[float]:
    """Per rotor, the yaw reaction torque per newton of thrust (m): spin_i km_i / kf_i, or 0
    without the ``rotor_torque`` effect (model 1's gear entry, model 2's ``rotor_yaw``).
    """
    kf, km = p.kf_n_s2_per_rad2, p.km_nm_s2_per_rad2
    if not p.has("rotor_torque"):
        return [0.0] * len(ROTORS)
    return [p.yaw_torque_sign[i] * km[i] / kf[i] for i in range(len(ROTORS))]


def check_model_version(model_version: int, variant: str = "full") -> int:
    """``model_version`` as an int; ValueError naming the valid versions (and, for model 2, the
    one variant it has) otherwise.
    """
    if isinstance(model_version, bool) or model_version not in MODEL_VERSIONS:
        raise ValueError(
            f"unknown model version {model_version!r}; valid: {', '.join(map(str, MODEL_VERSIONS))}"
        )
    if model_version == 2 and variant != "full":
        raise ValueError(
            f"model version 2 has only the 'full' variant, not {variant!r} (the bare variant is "
            "the same plain-MuJoCo vehicle for every version; the reference path flies model 1)"
        )
    return int(model_version)


def plugin_config(
    p: params_lib.ParameterSet, mode: str = "full", model_version: int = DEFAULT_MODEL_VERSION
) -> dict[str, str]:
    """The crazyland.quadrotor plugin's configuration for a parameter set and model version."""
    wrench = (
        {
            "rotor_wrench": "1",
            "rotor_sites": " ".join(ROTORS),
            "rotor_yaw": _fmt(rotor_yaw_m(p)),
        }
        if model_version == 2
        else {}
    )
    return {
        "mode": mode,
        "kf": _fmt(p.kf_n_s2_per_rad2),
        "km": _fmt(p.km_nm_s2_per_rad2),
        "drag": "1" if p.has("drag") else "0",
        "drag_kxy": _fmt(p.drag_k_xy),
        "drag_kz": _fmt(p.drag_k_z),
        "wind": "1" if p.has("wind") else "0",
        "max_vortices": "16",
        "steady_wind": _fmt(p.steady_wind_m_s),
        "ground_effect": "1" if p.has("ground_effect") else "0",
        "ge_coeff": _fmt(p.ge_coeff),
        "ge_hclip": _fmt(p.ge_h_clip_m),
        "prop_radius": _fmt(p.prop_radius_m),
        "ge_max_tilt": _fmt(p.ge_max_tilt_rad),
        "ge_shape": p.ge_shape,
        "floor_z": _fmt(p.floor_height_m),
        **({"battery": _battery(p)} if p.has("battery") else {}),
        **(
            {"damping": _fmt([p.pybullet_damping["lin_per_s"], p.pybullet_damping["quad_per_m"]])}
            if p.has("pybullet_damping")
            else {}
        ),
        **wrench,
    }


def _battery(p: params_lib.ParameterSet) -> str:
    """The plugin's battery attribute: v_start drain sag thrust_per_volt vbat_ref omega_max."""
    b, mm = p.battery, p.motor
    return _fmt(
        [
            b["v_start_v"],
            b["drain_v_per_s"],
            b["sag_v_per_load"],
            mm.thrust_per_volt,
            mm.vbat_ref_v,
            mm.max_rotor_speed_rad_s,
        ]
    )


def build_spec(
    p: params_lib.ParameterSet,
    timestep_s: float = 0.002,
    variant: str = "full",
    scene: bool = True,
    model_version: int = DEFAULT_MODEL_VERSION,
) -> mujoco.MjSpec:
    """An MjSpec of the scene (or the robot alone) with the parameter set written in, as model
    ``model_version`` (see the module docstring).
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown model variant {variant!r}; valid: {', '.join(VARIANTS)}")
    model_version = check_model_version(model_version, variant)
    ensure_registered()
    spec = mujoco.MjSpec.from_file(str(SCENE_XML if scene else ROBOT_XML))

    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -p.gravity_m_s2]
    if p.has("mujoco_fluid"):
        spec.option.density = p.fluid_density_kg_m3
        spec.option.viscosity = p.fluid_viscosity_pa_s
    else:
        spec.option.density = 0.0
        spec.option.viscosity = 0.0

    body = spec.body(BODY)
    body.explicitinertial = True
    body.mass = p.mass_kg
    body.inertia = list(p.inertia_kg_m2)
    body.ipos = list(p.com_offset_m)
    body.iquat = [1.0, 0.0, 0.0, 0.0]

    # floor height: shift the floor plane (the scene puts it at z = 0)
    if scene and p.floor_height_m != 0.0:
        spec.geom("floor").pos = [0.0, 0.0, p.floor_height_m]

    tau = p.motor_tau_s if p.has("motor_lag") else 0.0
    kf = p.kf_n_s2_per_rad2
    omega_max = p.max_rotor_speed_rad_s
    yaws = rotor_yaw_m(p)
    for i, name in enumerate(ROTORS):
        spec.site(name).pos = list(p.rotor_positions_m[i])
        act = spec.actuator(name)
        act.gear = [0.0, 0.0, 1.0, 0.0, 0.0, yaws[i]]
        if variant == "bare":
            # a plain MuJoCo actuator: force (N) = ctrl, no activation, no plugin
            act.plugin.active = False
            act.trntype = mujoco.mjtTrn.mjTRN_SITE
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE
            act.actdim = 0
            act.actearly = False
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.gainprm[0] = 1.0
            act.biastype = mujoco.mjtBias.mjBIAS_NONE
            act.ctrlrange = [0.0, kf[i] * omega_max**2]
        else:
            act.dynprm[0] = tau
            act.ctrlrange = [0.0, omega_max]
            if model_version == 2:
                # the plugin applies the force: the free joint carries the actuator at gear 0
                act.trntype = mujoco.mjtTrn.mjTRN_JOINT
                act.target = ROOT_JOINT
                act.gear = [0.0] * 6
                if tau == 0.0:  # instant: Euler's filter with tau = h reaches the command
                    act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
                    act.dynprm[0] = timestep_s

    if variant == "bare":
        body.plugin.active = False
        for plugin in list(spec.plugins):
            spec.delete(plugin)
    else:
        mode = "full" if variant == "full" else "off"
        (plugin,) = [pl for pl in spec.plugins if pl.name == PLUGIN_INSTANCE]
        plugin.config = plugin_config(p, mode, model_version)
    return spec


def build_model(
    p: params_lib.ParameterSet | str = params_lib.NOMINAL,
    timestep_s: float = 0.002,
    variant: str = "full",
    model_version: int = DEFAULT_MODEL_VERSION,
) -> mujoco.MjModel:
    """Compile the scene with a parameter set (object, name or path) as model
    ``model_version``.
    """
    if isinstance(p, str | Path):
        p = params_lib.load(p)
    spec = build_spec(p, timestep_s, variant, model_version=model_version)
    try:
        return spec.compile()
    except ValueError as e:  # MuJoCo reports compile errors as ValueError
        raise params_lib.ParameterError(
            f"{p.source}: MuJoCo could not compile the model: {e}"
        ) from None


def resolved_xml(
    p: params_lib.ParameterSet,
    timestep_s: float = 0.002,
    variant: str = "full",
    model_version: int = DEFAULT_MODEL_VERSION,
):
    """The fully resolved MJCF (every number written in) for inspection or export. MuJoCo writes
    numbers with 6 significant digits, so the export is for reading and viewing; simulations
    build the model from the parameter set directly.
    """
    spec = build_spec(p, timestep_s, variant, model_version=model_version)
    spec.compile()
    return spec.to_xml()
