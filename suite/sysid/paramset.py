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
scale r (the set's kf arm / I) sets I = I0 kappa_kf / r, kappa_kf the kf change (1 with an
unknown mass; I_zz keeps the set's I_zz / I_xx unless the yaw inertia is identified); when r
is not plausible, the inertia stays the set's, scaled with an unknown mass (I0 / kappa); the
yaw scale y (the set's km / I_zz) sets km = y km0 I_zz / I0_zz (its sign flipped when the
fit says the rotors turn the other way); a steady wind is read through the drag
coefficients it was fitted with. The thrust-relative parameters (ground effect, battery) are
reported already divided by kappa.
"""

from __future__ import annotations

import functools
import json
import textwrap
from pathlib import Path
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
    "battery",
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


class _Draft:
    """The new parameter document being written: the input set's tables, the comments per
    field, and what the fit says.
    """

    def __init__(self, result):
        import tomllib

        self.report = result.report
        self.p: params_lib.ParameterSet = result.model.params
        self.src_path = Path(result.model.params_path)
        raw = tomllib.loads(self.src_path.read_text())
        self.doc = {k: dict(v) for k, v in raw.items() if k != "fitted"}
        self.src_doc = {k: dict(v) for k, v in raw.items()}
        self.notes: dict[tuple[str, str], str] = {}
        self.src_name = self.report["params_in"]["name"]
        self.fitted = self.report["fitted"]
        self.added = [e["name"] for e in self.report["effects_added"]]
        self.tag = f"fitted by crazyland sysid to {len(self.report['flights'])} flights"
        self.mass_known = self.report.get("mass_known", False)
        self.scales = None  # per-rotor thrust scales when motor_asymmetry was added
        if "motor_asymmetry" in self.added:
            params = self.fitted["motor_asymmetry"]["params"]
            self.scales = np.array([params[f"thrust_scale_{i}"] for i in range(1, 5)])
            self.kappa = float(np.mean(self.scales))
        else:
            self.kappa = float(self.fitted["thrust"]["params"]["thrust_scale"])
        self.mass_ratio = 1.0 if self.mass_known else 1.0 / self.kappa

    def set(self, section: str, key: str, value, note: str) -> None:
        self.doc.setdefault(section, {})[key] = value
        self.notes[(section, key)] = note

    def ci_note(self, term: str, pname: str, scale: float = 1.0) -> str:
        ci = _ci(self.report, term, pname)
        if ci is None:
            return self.tag
        a, b = sorted((ci[0] * scale, ci[1] * scale))
        return f"{self.tag}; 95 % interval [{a:.6g}, {b:.6g}]"


def build(
    result, name: str, description: str | None = None, command: str = "crazyland sysid"
) -> tuple[str, dict]:
    """(TOML text, document) of the new parameter set for a
    :class:`~suite.sysid.trace.SysidResult`: the input set's document, the identified values
    written in (:func:`_write_fit`), the meta and ``[fitted]`` tables (:func:`_record`).
    """
    d = _Draft(result)
    _write_fit(d)
    header = _record(d, name, description, command)
    return to_toml(d.doc, d.notes, header), d.doc


def _write_fit(d: _Draft) -> None:
    """Writes every identified value into the draft, section by section."""
    _thrust_and_mass(d)
    torque = _roll_pitch_torque(d)
    _yaw_inertia(d)
    _yaw_torque(d)
    _drag(d)
    _ground_effect(d)
    _steady_wind(d)
    _com_offset(d, torque)
    if "motor_lag" in d.added:
        d.set(
            "rotor",
            "motor_tau_s",
            float(d.report["motor_tau_s"]),
            "motor_lag " + d.ci_note("motor_lag", "motor_tau_s"),
        )
        d.doc["effects"]["motor_lag"] = True
    _motor_map(d)


def _thrust_and_mass(d: _Draft) -> None:
    """The rotors' kf and the mass and inertia, from the thrust scale.

    kf comes from the thrust stand, or is kf times the thrust scale when the mass is known;
    else the mass and inertia are divided by the thrust scale. Per-rotor scales come from
    motor_asymmetry.
    """
    rotor, body, kappa, tag = d.doc["rotor"], d.doc["body"], d.kappa, d.tag
    if d.report.get("thrust_stand"):
        d.set(
            "rotor",
            "kf_n_per_rpm2",
            float(d.report["thrust_stand"]["kf_n_per_rpm2"]),
            "Bitcraze thrust stand (assets/data/bitcraze-thrust-stand), kf rpm^2 fit",
        )
    if d.mass_known:
        logged = d.report.get("mass_from_logs")
        if logged:
            d.set(
                "body",
                "mass_kg",
                float(logged["logged_kg"]),
                f"the logs' vehicle mass (metadata vehicle.mass_kg; {d.src_name} had "
                f"{logged['declared_kg']:.6g})",
            )
        if d.scales is not None:
            d.set(
                "rotor",
                "thrust_scale",
                [float(x) for x in d.scales],
                "motor_asymmetry " + d.ci_note("motor_asymmetry", "thrust_scale_1"),
            )
        else:
            d.set(
                "rotor",
                "kf_n_per_rpm2",
                float(rotor["kf_n_per_rpm2"]) * kappa,
                f"{d.src_name} kf times the fitted thrust scale {kappa:.5g} ({tag})",
            )
        return
    d.set(
        "body",
        "mass_kg",
        float(body["mass_kg"]) / kappa,
        f"{d.src_name} mass / fitted thrust scale {kappa:.5g} ({tag}; relative to the thrust map)",
    )
    d.set(
        "body",
        "inertia_kg_m2",
        [float(x) / kappa for x in body["inertia_kg_m2"]],
        f"{d.src_name} inertia / fitted thrust scale {kappa:.5g}: the same torques turn "
        f"a vehicle scaled with its mass ({tag})",
    )
    if d.scales is not None:
        d.set(
            "rotor",
            "thrust_scale",
            [float(x / kappa) for x in d.scales],
            "motor_asymmetry, relative to their mean "
            + d.ci_note("motor_asymmetry", "thrust_scale_1"),
        )


#: the plausible range of the fitted roll-pitch torque scale (a factor 3 below to 2 above the
#: set's): outside it the inertia is not written from it
TORQUE_SCALE_PLAUSIBLE = (1.0 / 3.0, 2.0)

#: plausible yaw reaction torque per unit thrust of a Crazyflie-size rotor (km / kf, m): a
#: factor 3 beyond the two published values, the firmware's 0.006 m and gym-pybullet-drones'
#: 0.0251 m; a yaw fit outside is not written
KM_PER_KF_PLAUSIBLE_M = (0.002, 0.075)


def _yaw_torque(d: _Draft) -> None:
    """The rotors' km: the input set's km times the fitted yaw scale (the reaction-torque sign
    flipped if negative) when the km / kf it gives is plausible; else the thrust stand's
    ratio times the written kf when a stand was given (the input set's km otherwise), with a
    comment saying why.

    The thrust scale multiplies the yaw scale when the mass is known (kf carries it, km does
    not).
    """
    km_scale = d.fitted.get("yaw_torque", {}).get("params", {}).get("km_scale")
    if km_scale is None:
        return
    rotor = d.doc["rotor"]
    kf = float(rotor["kf_n_per_rpm2"])
    # km / I_zz is what the yaw channel gives: km follows the written I_zz
    gain = km_scale * d.doc["body"]["inertia_kg_m2"][2] / d.src_doc["body"]["inertia_kg_m2"][2]
    km = float(rotor["km_nm_per_rpm2"]) * abs(gain)
    lo, hi = KM_PER_KF_PLAUSIBLE_M
    if lo <= km / kf <= hi:
        d.set(
            "rotor",
            "km_nm_per_rpm2",
            km,
            f"km times |{gain:.4g}|, the fitted yaw scale " + d.ci_note("yaw_torque", "km_scale"),
        )
        if gain < 0:
            d.set(
                "rotor",
                "yaw_torque_sign",
                [-int(s) for s in rotor["yaw_torque_sign"]],
                "yaw_torque: the fit gives the opposite reaction-torque sign",
            )
        return
    why = (
        f"the fitted yaw scale {gain:.3g} gives km / kf = {km / kf:.3g} m, outside "
        f"[{lo:g}, {hi:g}] m (the logged commands do not predict the yaw accelerations), "
        "so it is not written"
    )
    stand = d.report.get("thrust_stand")
    if stand:
        ratio = float(stand["km_per_kf_m"])
        d.set(
            "rotor",
            "km_nm_per_rpm2",
            ratio * kf,
            f"{ratio!r} m ({stand['km_per_kf_source']}) * kf_n_per_rpm2; {why}",
        )
    else:
        d.notes[("rotor", "km_nm_per_rpm2")] = f"as in {d.src_name}; {why}"


def _yaw_inertia(d: _Draft) -> None:
    """I_zz = the fitted I_zz / I_xx times the written I_xx when the fit moved it (a
    finding: the flights turned about z while rolling or pitching); else a comment gives the
    fitted ratio and why it is not written.
    """
    entry = d.fitted.get("yaw_inertia")
    if entry is None:
        return
    rho = entry["params"]["izz_over_ixx"]
    lo, hi = entry["params_ci"]["izz_over_ixx"]
    inertia = list(d.doc["body"]["inertia_kg_m2"])
    moved = any(m["term"] == "yaw_inertia" for m in d.report.get("declared_moved", []))
    torque = d.fitted.get("rotor_torque", {}).get("params", {}).get("torque_scale")
    lo_t, hi_t = TORQUE_SCALE_PLAUSIBLE
    if moved and torque is not None and not lo_t <= torque <= hi_t:
        d.notes[("body", "inertia_kg_m2")] = (
            _inertia_note(d)
            + f"; the fitted I_zz / I_xx {rho:.3g} [{lo:.3g}, {hi:.3g}] comes from the roll "
            "and pitch channels, whose torque scale is implausible: not written"
        )
        return
    if moved and rho * inertia[0] > inertia[0] + inertia[1]:
        d.notes[("body", "inertia_kg_m2")] = (
            _inertia_note(d)
            + f"; the fitted I_zz / I_xx {rho:.3g} breaks I_zz <= I_xx + I_yy, not written"
        )
        return
    if moved:
        inertia[2] = rho * inertia[0]
        d.set(
            "body",
            "inertia_kg_m2",
            inertia,
            _inertia_note(d)
            + f"; I_zz = the fitted I_zz / I_xx {rho:.4g} [{lo:.4g}, {hi:.4g}] (95 % over "
            "flights) times I_xx",
        )
        return
    support = d.report.get("declared_support", {}).get("yaw_inertia.izz_over_ixx")
    d.notes[("body", "inertia_kg_m2")] = (
        _inertia_note(d)
        + f"; I_zz / I_xx fitted {rho:.3g} [{lo:.3g}, {hi:.3g}]"
        + (f" (the flights' precision {support:.3g} x the prior's)" if support is not None else "")
        + ": not moved from the set's, I_zz not written"
    )


def _inertia_note(d: _Draft) -> str:
    """The inertia's note so far (the set's source when none)."""
    return d.notes.get(("body", "inertia_kg_m2"), f"as in {d.src_name}")


def _roll_pitch_torque(d: _Draft) -> float | None:
    """I = I0 kappa_kf / r for the fitted roll-pitch torque scale r when it is plausible (I_zz
    with I_xx, keeping the set's I_zz / I_xx until :func:`_yaw_inertia`; else a comment says
    why not); returns r when written.
    """
    torque = d.fitted.get("rotor_torque", {}).get("params", {}).get("torque_scale")
    if torque is None:
        return None
    lo, hi = TORQUE_SCALE_PLAUSIBLE
    inertia = list(d.src_doc["body"]["inertia_kg_m2"])
    kappa_kf = d.kappa if d.mass_known and d.scales is None else 1.0
    if lo <= torque <= hi:
        d.set(
            "body",
            "inertia_kg_m2",
            [x * kappa_kf / torque for x in inertia],
            f"{d.src_name}'s"
            + (f" times the kf change {kappa_kf:.5g}" if kappa_kf != 1.0 else "")
            + f" / the fitted roll-pitch torque scale {torque:.4g} "
            + d.ci_note("rotor_torque", "torque_scale")
            + " (I_zz with I_xx: the set's I_zz / I_xx)",
        )
        return torque
    d.notes[("body", "inertia_kg_m2")] = (
        _inertia_note(d)
        + f"; the fitted roll-pitch torque scale {torque:.3g} is outside [{lo:.2f}, "
        f"{hi:g}] (the logged commands do not predict the angular accelerations), "
        "so it is not written"
    )
    return None


def _drag(d: _Draft) -> None:
    """The Eq. 5 drag coefficients (declared or rotor_drag, plus drag_airspeed over the hover
    rotor-speed sum), scaled with the mass ratio; a negative one is written as 0.
    """
    p, added, fitted, mass_ratio = d.p, d.added, d.fitted, d.mass_ratio
    if not (p.has("drag") or "rotor_drag" in added or "drag_airspeed" in added):
        return
    key = "drag" if p.has("drag") else "rotor_drag"
    kxy = kz = 0.0
    if key in fitted:
        kxy = fitted[key]["params"]["k_xy_n_s_per_m_rad"] * mass_ratio
        kz = fitted[key]["params"]["k_z_n_s_per_m_rad"] * mass_ratio
    note_xy = d.ci_note(key, "k_xy_n_s_per_m_rad", mass_ratio)
    note_z = d.ci_note(key, "k_z_n_s_per_m_rad", mass_ratio)
    if "drag_airspeed" in added:
        omega_hover = 4 * p.hover_rotor_speed_rad_s
        lin = fitted["drag_airspeed"]["params"]
        kxy += lin["d_xy_n_s_per_m"] * mass_ratio / omega_hover
        kz += lin["d_z_n_s_per_m"] * mass_ratio / omega_hover
        note_xy = note_z = (
            f"{d.tag}: Eq. 5 coefficient plus the constant airspeed drag "
            "divided by the hover rotor-speed sum (an approximation)"
        )
    for k_name, value, note in (
        ("k_xy_n_s_per_m_rad", kxy, note_xy),
        ("k_z_n_s_per_m_rad", kz, note_z),
    ):
        if value < 0:
            value = 0.0
            note = f"{d.tag}: the fit gave a negative value, written as 0"
        d.set("drag", k_name, float(value), note)
    d.doc["effects"]["drag"] = True


def _ground_effect(d: _Draft) -> None:
    """The fitted ground-effect coefficient (at least 0), its shape when another shape than
    the set's was found, and the clip height the fit used.
    """
    key = "ground_effect_shape" if "ground_effect_shape" in d.added else "ground_effect"
    if key not in d.fitted:
        return
    c = d.fitted[key]["params"]["coeff"]
    d.set("ground_effect", "coeff", float(max(c, 0.0)), f"{key} " + d.ci_note(key, "coeff"))
    if key == "ground_effect_shape":
        d.set(
            "ground_effect",
            "shape",
            d.fitted[key]["shape"],
            f"ground_effect_shape: found in place of {d.src_name}'s {d.p.ge_shape!r} ({d.tag})",
        )
    d.doc["effects"]["ground_effect"] = True
    d.set(
        "ground_effect",
        "h_clip_m",
        float(d.p.ge_h_clip_m),
        "the clip height the fit used (derived from the input set's coefficient)",
    )


def _steady_wind(d: _Draft) -> None:
    """The steady wind (horizontal from steady_wind, vertical from vertical_wind, 0 where not
    added), read through the drag coefficients it was fitted with.
    """
    if "steady_wind" not in d.added and "vertical_wind" not in d.added:
        return
    kxy_nom, kz_nom = d.p.drag_k_xy, d.p.drag_k_z
    kfit = d.fitted.get("drag", {}).get("params", {})
    fx = kxy_nom / kfit.get("k_xy_n_s_per_m_rad", kxy_nom) if kxy_nom else 1.0
    fz = kz_nom / kfit.get("k_z_n_s_per_m_rad", kz_nom) if kz_nom else 1.0
    w = [0.0, 0.0, 0.0]
    notes = []
    if "steady_wind" in d.added:
        h = d.fitted["steady_wind"]["params"]
        w[0], w[1] = float(h["wind_x_m_s"] * fx), float(h["wind_y_m_s"] * fx)
        ci = [_ci(d.report, "steady_wind", k) for k in ("wind_x_m_s", "wind_y_m_s")]
        notes.append(
            f"steady_wind (x, y) {d.tag}"
            + (
                f"; 95 % intervals x [{ci[0][0] * fx:.4g}, {ci[0][1] * fx:.4g}], "
                f"y [{ci[1][0] * fx:.4g}, {ci[1][1] * fx:.4g}]"
                if ci[0] and ci[1]
                else ""
            )
        )
    else:
        notes.append("no horizontal wind identified")
    if "vertical_wind" in d.added:
        w[2] = float(d.fitted["vertical_wind"]["params"]["wind_z_m_s"] * fz)
        notes.append("vertical_wind (z) " + d.ci_note("vertical_wind", "wind_z_m_s"))
    else:
        notes.append("no vertical wind identified (z = 0)")
    d.set("wind", "steady_m_s", w, "; ".join(notes))
    d.doc["effects"]["wind"] = True


def _com_offset(d: _Draft, torque: float | None) -> None:
    """The centre-of-mass offset, divided by the thrust and the roll-pitch torque scales."""
    if "com_offset" not in d.added:
        return
    c = d.fitted["com_offset"]["params"]
    # alpha = c T / I: c_true = c_fit (T_0 / T_true) (I_true / I_0) = c_fit / (the
    # roll-pitch torque scale), whether kappa is a thrust-coefficient or a mass error; with
    # the inertia not identified, I_true / I_0 = T_true / T_0 / kappa
    factor = 1.0 / torque if torque else 1.0 / d.kappa
    d.set(
        "body",
        "com_offset_m",
        [float(c["com_x_m"] * factor), float(c["com_y_m"] * factor), 0.0],
        "com_offset " + d.ci_note("com_offset", "com_x_m", factor),
    )


def _motor_map(d: _Draft) -> None:
    """The PWM -> rotor-speed map of PWM logs, with the battery term when it was added (or
    declared), and the firmware's PWM clip.
    """
    mm = d.report.get("motor_map")
    if mm is None:
        return
    beta = 0.0
    battery = "battery_voltage" in d.added
    if battery:
        beta = d.fitted["battery_voltage"]["params"]["thrust_per_volt"]
        beta_note = "battery_voltage " + d.ci_note("battery_voltage", "thrust_per_volt")
    elif mm.get("thrust_per_volt"):
        beta = mm["thrust_per_volt"]
        beta_note = mm["source"]
    else:
        beta_note = "no battery effect identified"
    fitted = d.fitted["motor_map"]["params"] if "motor_map" in d.added else {}
    for key in ("rpm_const", "rpm_per_pwm"):
        if key in fitted:
            declared = d.fitted["motor_map"]["declared"][key]
            note = f"motor_map {d.ci_note('motor_map', key)} ({d.src_name} had {declared:.6g})"
            d.set("motor_map", key, float(fitted[key]), note)
        else:
            d.set("motor_map", key, float(mm[key]), mm["source"])
    d.set("motor_map", "thrust_per_volt", float(beta), beta_note)
    d.set("motor_map", "vbat_ref_v", float(mm["vbat_ref_v"]), mm["source"])
    limits = mm.get("pwm_limits")
    if limits:
        logged = limits.get("logged")
        seen = ""
        if logged:
            seen = (
                f"; the logged commands of the samples fitted: 0.1-99.9 percentile "
                f"{logged['percentile_0_1']:.0f}-{logged['percentile_99_9']:.0f}, "
                f"{100 * logged['fraction_outside']:.2g} % outside the clip"
            )
        for key in ("pwm_min", "pwm_max"):
            d.set("motor_map", key, float(limits[key]), limits["source"][key] + seen)
    _battery(d, beta)


def _battery(d: _Draft, thrust_per_volt: float) -> None:
    """The battery's sag over a flight, fitted to the logged vbat traces; written (with the
    effect) only when the thrust follows the voltage (a thrust per volt is written).
    """
    b = d.report.get("battery")
    if not b or not thrust_per_volt:
        return
    ci = b["ci95"]
    for key, what in (
        ("v_start_v", "median start voltage"),
        ("drain_v_per_s", "drain"),
        ("sag_v_per_load", "sag at full load"),
    ):
        d.set(
            "battery",
            key,
            float(b[key]),
            f"{what} fitted by crazyland sysid to the vbat traces of {b['flights']} flights; "
            f"95 % interval over flights [{ci[key][0]:.5g}, {ci[key][1]:.5g}]",
        )
    d.set(
        "battery",
        "fitted_from",
        f"crazyland sysid (suite.sysid.battery): {b['flights']} flights, {b['samples']} vbat "
        f"samples, residual rms {1000 * b['residual_rms_v']:.1f} mV",
        "",
    )
    d.doc["effects"]["battery"] = True
    d.notes[("effects", "battery")] = (
        "the voltage sags over a flight ([battery]); thrust follows motor_map.thrust_per_volt"
    )


def _record(d: _Draft, name: str, description: str | None, command: str) -> str:
    """Fills the meta and ``[fitted]`` tables and the remaining comments; returns the file
    header.
    """
    doc, report = d.doc, d.report
    doc["meta"]["name"] = name
    doc["meta"]["description"] = description or (
        f"{d.src_name} with the model identified by crazyland sysid "
        f"({', '.join(d.added) or 'no effect added'})"
    )
    doc["meta"]["fitted_from"] = command
    for key in list(doc["meta"]):
        d.notes.setdefault(("meta", key), "")
    doc["fitted"] = {
        "params_in": d.src_name,
        "flights": len(report["flights"]),
        "effects_added": d.added,
        "heldout_metric": report["heldout_metric"]["name"],
        "regression_heldout_error_declared_refit_m": float(
            report["regression_heldout_error_declared_refit"]
        ),
        "regression_heldout_error_identified_m": float(
            report["regression_heldout_error_identified"]
        ),
        "thrust_scale": d.kappa,
        "mass_known": bool(d.mass_known),
    }
    for key in ("heldout_error_before", "heldout_error_after"):
        if report.get(key) is not None and np.isfinite(report[key]):
            doc["fitted"][f"simulator_{key}_m"] = float(report[key])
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
            d.notes.setdefault((section, key), f"as in {d.src_name} (see its sources)")
    for key in ("name", "description", "version", "fitted_from"):
        d.notes[("meta", key)] = ""
    inherited, identified = [], []
    for (section, key), note in d.notes.items():
        if section in ("meta", "effects") or section not in doc or key not in doc[section]:
            continue
        (inherited if note.startswith(f"as in {d.src_name}") else identified).append(
            f"{section}.{key}"
        )
    wrap = functools.partial(textwrap.fill, width=94, break_on_hyphens=False)
    return (
        f"{name}: {doc['meta']['description']}\n\nWritten by `{command}`.\n"
        "Each value says where it comes from: fitted values carry their 95 % interval over "
        "flights\n(whole flights resampled); the rest are the input set's, with the sources "
        f"given there ({d.src_path.name}).\n\n"
        + wrap("From the logs, the thrust stand or the firmware: " + ", ".join(identified) + ".")
        + "\n"
        + wrap(f"Inherited from {d.src_name}: " + ", ".join(inherited) + ".")
    )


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
