"""Writing the identified model as a new named parameter set (TOML) the simulator can run.

The new set starts from the input set and changes only what the fit identified; every field
carries a comment saying where its value comes from (the fit, with its 95 % interval, or the
input set), and a ``[fitted]`` table records the effects added, their parameters and
intervals, the data and the held-out errors.

The fitted coefficients are relative to the model's nominal mass m0 (every force feature is
divided by it) and the thrust scale kappa of the declared thrust term; they become physical
constants as follows. When the logs state the vehicle mass (simulated flights), kappa is a
thrust-coefficient error: kf -> kappa kf. When they do not (NanoBench), the thrust map is taken
as right and kappa is a mass error: m -> m0 / kappa. Then ground effect and battery terms are
fractions of thrust; drag coefficients scale with the mass ratio; the roll-pitch torque
scale r rescales I_xx, I_yy by 1 / r (with an unknown mass the whole inertia first scales with
it, I -> I0 / kappa); a yaw term rescales km (its sign flipped when the fit says the rotors
turn the other way); a steady wind is read through the drag coefficients it was fitted with.
The thrust-relative parameters (ground effect, battery, torque scale, yaw) are reported
already divided by kappa.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from suite import params as params_lib
from suite.io import atomic_write_text

SECTION_ORDER = (
    "meta",
    "effects",
    "environment",
    "body",
    "rotor",
    "drag",
    "ground_effect",
    "wind",
    "mujoco_fluid",
    "motor_map",
)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(float(v))
    if isinstance(v, list | tuple):
        if v and isinstance(v[0], list | tuple):
            inner = ",\n".join("  " + _value(x) for x in v)
            return "[\n" + inner + ",\n]"
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def to_toml(doc: dict[str, dict[str, Any]], notes: dict[tuple[str, str], str], header: str) -> str:
    """TOML text of a parameter document; ``notes[(section, key)]`` is the comment."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()] + [""]
    for section in [s for s in SECTION_ORDER if s in doc] + [
        s for s in doc if s not in SECTION_ORDER
    ]:
        if section == "fitted":
            continue
        lines.append(f"[{section}]")
        for key, value in doc[section].items():
            note = notes.get((section, key))
            text = f"{key} = {_value(value)}"
            lines.append(text + (f"  # {note}" if note else ""))
        lines.append("")
    fitted = doc.get("fitted")
    if fitted:
        lines += _fitted_tables("fitted", fitted)
    return "\n".join(lines).rstrip() + "\n"


def _fitted_tables(prefix: str, table: dict) -> list[str]:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    subs = {k: v for k, v in table.items() if isinstance(v, dict)}
    out = [f"[{prefix}]"] + [f"{k} = {_value(v)}" for k, v in scalars.items()] + [""]
    for k, v in subs.items():
        out += _fitted_tables(f"{prefix}.{k}", v)
    return out


def _ci(report: dict, term: str, name: str) -> list[float] | None:
    entry = report["fitted"].get(term, {})
    return entry.get("params_ci", {}).get(name)


def build(
    result, name: str, description: str | None = None, command: str = "crazyland sysid"
) -> tuple[str, dict]:
    """(TOML text, document) of the new parameter set for a
    :class:`~suite.sysid.trace.SysidResult`."""
    import tomllib
    from pathlib import Path

    report = result.report
    p: params_lib.ParameterSet = result.model.params
    src_path = Path(result.model.params_path)
    raw = tomllib.loads(src_path.read_text())
    doc = {k: dict(v) for k, v in raw.items() if k != "fitted"}
    notes: dict[tuple[str, str], str] = {}
    src_name = report["params_in"]["name"]
    fitted = report["fitted"]
    added = [e["name"] for e in report["effects_added"]]
    nflights = len(report["flights"])
    tag = f"fitted by crazyland sysid to {nflights} flights"

    def setv(section, key, value, note):
        doc.setdefault(section, {})[key] = value
        notes[(section, key)] = note

    def ci_note(term, pname, scale=1.0):
        ci = _ci(report, term, pname)
        if ci is None:
            return tag
        a, b = sorted((ci[0] * scale, ci[1] * scale))
        return f"{tag}; 95 % interval [{a:.6g}, {b:.6g}]"

    mass_known = report.get("mass_known", False)
    if "motor_asymmetry" in added:
        scales = np.array(
            [fitted["motor_asymmetry"]["params"][f"thrust_scale_{i}"] for i in range(1, 5)]
        )
        kappa = float(np.mean(scales))
    else:
        kappa = float(fitted["thrust"]["params"]["thrust_scale"])
    mass_ratio = 1.0 if mass_known else 1.0 / kappa

    rotor = doc["rotor"]
    body = doc["body"]
    if report.get("thrust_stand"):
        setv(
            "rotor",
            "kf_n_per_rpm2",
            float(report["thrust_stand"]["kf_n_per_rpm2"]),
            "Bitcraze thrust stand (assets/data/bitcraze-thrust-stand), kf rpm^2 fit",
        )
    if mass_known:
        if "motor_asymmetry" in added:
            setv(
                "rotor",
                "thrust_scale",
                [float(x) for x in scales],
                "motor_asymmetry " + ci_note("motor_asymmetry", "thrust_scale_1"),
            )
        else:
            setv(
                "rotor",
                "kf_n_per_rpm2",
                float(rotor["kf_n_per_rpm2"]) * kappa,
                f"{src_name} kf times the fitted thrust scale {kappa:.5g} ({tag})",
            )
    else:
        setv(
            "body",
            "mass_kg",
            float(body["mass_kg"]) / kappa,
            f"{src_name} mass / fitted thrust scale {kappa:.5g} ({tag}; relative to the "
            "thrust map)",
        )
        inertia = [float(x) / kappa for x in body["inertia_kg_m2"]]
        setv(
            "body",
            "inertia_kg_m2",
            inertia,
            f"{src_name} inertia / fitted thrust scale {kappa:.5g}: the same torques turn "
            f"a vehicle scaled with its mass ({tag})",
        )
        if "motor_asymmetry" in added:
            setv(
                "rotor",
                "thrust_scale",
                [float(x / kappa) for x in scales],
                "motor_asymmetry, relative to their mean "
                + ci_note("motor_asymmetry", "thrust_scale_1"),
            )
    yaw_delta = fitted.get("yaw_torque", {}).get("params", {}).get("km_scale_delta")
    if yaw_delta is not None:
        gain = (1.0 + yaw_delta) * (kappa if mass_known else 1.0)
        km = float(rotor["km_nm_per_rpm2"]) * abs(gain)
        setv("rotor", "km_nm_per_rpm2", km, f"yaw_torque, km times |{gain:.4g}| ({tag})")
        if gain < 0:
            setv(
                "rotor",
                "yaw_torque_sign",
                [-int(s) for s in rotor["yaw_torque_sign"]],
                "yaw_torque: the fit gives the opposite reaction-torque sign",
            )
    torque = fitted.get("rotor_torque", {}).get("params", {}).get("torque_scale")
    if torque is not None:
        lo, hi = 1.0 / 3.0, 2.0
        inertia = list(doc["body"]["inertia_kg_m2"])
        if lo <= torque <= hi:
            setv(
                "body",
                "inertia_kg_m2",
                [inertia[0] / torque, inertia[1] / torque, inertia[2]],
                f"I_xx, I_yy / fitted roll-pitch torque scale {torque:.4g} "
                + ci_note("rotor_torque", "torque_scale"),
            )
        else:
            notes[("body", "inertia_kg_m2")] = (
                notes.get(("body", "inertia_kg_m2"), f"as in {src_name}")
                + f"; the fitted roll-pitch torque scale {torque:.3g} is outside [{lo:.2f}, "
                f"{hi:g}] (the logged commands do not predict the angular accelerations), "
                "so it is not written"
            )
    if p.has("drag") or "rotor_drag" in added or "drag_airspeed" in added:
        key = "drag" if p.has("drag") else "rotor_drag"
        kxy = kz = 0.0
        if key in fitted:
            kxy = fitted[key]["params"]["k_xy_n_s_per_m_rad"] * mass_ratio
            kz = fitted[key]["params"]["k_z_n_s_per_m_rad"] * mass_ratio
        note_xy = ci_note(key, "k_xy_n_s_per_m_rad", mass_ratio)
        note_z = ci_note(key, "k_z_n_s_per_m_rad", mass_ratio)
        if "drag_airspeed" in added:
            omega_hover = 4 * p.hover_rotor_speed_rad_s
            d = fitted["drag_airspeed"]["params"]
            kxy += d["d_xy_n_s_per_m"] * mass_ratio / omega_hover
            kz += d["d_z_n_s_per_m"] * mass_ratio / omega_hover
            note_xy = note_z = (
                f"{tag}: Eq. 5 coefficient plus the constant airspeed drag "
                "divided by the hover rotor-speed sum (an approximation)"
            )
        for k_name, value, note in (
            ("k_xy_n_s_per_m_rad", kxy, note_xy),
            ("k_z_n_s_per_m_rad", kz, note_z),
        ):
            if value < 0:
                value = 0.0
                note = f"{tag}: the fit gave a negative value, written as 0"
            setv("drag", k_name, float(value), note)
        doc["effects"]["drag"] = True
    if "ground_effect" in fitted:
        c = fitted["ground_effect"]["params"]["coeff"]
        setv("ground_effect", "coeff", float(max(c, 0.0)), ci_note("ground_effect", "coeff"))
        doc["effects"]["ground_effect"] = True
        setv(
            "ground_effect",
            "h_clip_m",
            float(p.ge_h_clip_m),
            "the clip height the fit used (derived from the input set's coefficient)",
        )
    if "steady_wind" in added:
        w = fitted["steady_wind"]["params"]
        kxy_nom, kz_nom = p.drag_k_xy, p.drag_k_z
        kfit = fitted.get("drag", {}).get("params", {})
        fx = kxy_nom / kfit.get("k_xy_n_s_per_m_rad", kxy_nom) if kxy_nom else 1.0
        fz = kz_nom / kfit.get("k_z_n_s_per_m_rad", kz_nom) if kz_nom else 1.0
        setv(
            "wind",
            "steady_m_s",
            [float(w["wind_x_m_s"] * fx), float(w["wind_y_m_s"] * fx), float(w["wind_z_m_s"] * fz)],
            "steady_wind " + ci_note("steady_wind", "wind_x_m_s"),
        )
        doc["effects"]["wind"] = True
    if "com_offset" in added:
        c = fitted["com_offset"]["params"]
        # alpha = c T / I: c_true = c_fit (T_0 / T_true) (I_true / I_0) = c_fit / (the
        # roll-pitch torque scale), whether kappa is a thrust-coefficient or a mass error
        factor = 1.0 / (kappa * torque) if torque else 1.0 / kappa
        setv(
            "body",
            "com_offset_m",
            [float(c["com_x_m"] * factor), float(c["com_y_m"] * factor), 0.0],
            "com_offset " + ci_note("com_offset", "com_x_m", factor),
        )
    if "motor_lag" in added:
        setv(
            "rotor",
            "motor_tau_s",
            float(report["motor_tau_s"]),
            "motor_lag " + ci_note("motor_lag", "motor_tau_s"),
        )
        doc["effects"]["motor_lag"] = True
    mm = report.get("motor_map")
    if mm is not None:
        beta = 0.0
        if "battery_voltage" in added:
            beta = fitted["battery_voltage"]["params"]["thrust_per_volt"]
        setv("motor_map", "rpm_const", float(mm["rpm_const"]), mm["source"])
        setv("motor_map", "rpm_per_pwm", float(mm["rpm_per_pwm"]), mm["source"])
        setv(
            "motor_map",
            "thrust_per_volt",
            float(beta),
            "battery_voltage " + ci_note("battery_voltage", "thrust_per_volt")
            if "battery_voltage" in added
            else "no battery effect identified",
        )
        setv("motor_map", "vbat_ref_v", float(mm["vbat_ref_v"]), mm["source"])

    doc["meta"]["name"] = name
    doc["meta"]["description"] = description or (
        f"{src_name} with the model identified by crazyland sysid "
        f"({', '.join(added) or 'no effect added'})"
    )
    doc["meta"]["fitted_from"] = command
    for key in list(doc["meta"]):
        notes.setdefault(("meta", key), "")
    doc["fitted"] = {
        "params_in": src_name,
        "flights": nflights,
        "effects_added": added,
        "heldout_metric": report["heldout_metric"]["name"],
        "heldout_error_before_m": float(report["heldout_error_before"]),
        "heldout_error_after_m": float(report["heldout_error_after"]),
        "thrust_scale": kappa,
        "mass_known": bool(mass_known),
    }
    for eff in report["effects_added"]:
        table = {}
        for k, v in eff["params"].items():
            table[k] = float(v)
            if k in eff["params_ci"]:
                table[f"{k}_ci95"] = [float(x) for x in eff["params_ci"][k]]
        doc["fitted"][eff["name"]] = table
    for section, values in doc.items():
        if section == "fitted":
            continue
        for key in values:
            notes.setdefault((section, key), f"as in {src_name} (see its sources)")
    for key in ("name", "description", "version", "fitted_from"):
        notes[("meta", key)] = ""
    header = (
        f"{name}: {doc['meta']['description']}\n\nWritten by `{command}`.\n"
        "Each value says where it comes from: fitted values carry their 95 % block-"
        "bootstrap interval;\nthe rest are the input set's, with the sources given "
        f"there ({src_path.name})."
    )
    return to_toml(doc, notes, header), doc


def write(
    result,
    path,
    name: str | None = None,
    description: str | None = None,
    command: str = "crazyland sysid",
) -> str:
    """Write the new parameter set; it must load with :func:`suite.params.load`."""
    from pathlib import Path

    path = Path(path)
    name = name or path.stem
    if path.stem != name:
        raise ValueError(f"{path}: a parameter set's file must be named after it ({name}.toml)")
    text, _ = build(result, name, description, command)
    import tomllib

    params_lib.from_dict(tomllib.loads(text), source=str(path))  # validate before writing
    atomic_write_text(path, text)
    return str(path)
