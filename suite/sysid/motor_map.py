"""Motor maps: from a motor command (PWM, 0-65535) and the battery voltage to rotor speed.

A real Crazyflie logs PWM commands, not rotor speeds; the rotor speed a command gives depends
on the battery voltage. The map used here, per rotor:

    rpm = rpm_const + rpm_per_pwm * pwm                       (PWM only)
    thrust = kf * rpm^2 * (1 + thrust_per_volt * (vbat - vbat_ref_v))      (with the battery)

A command of exactly 0 is a stopped motor (rpm 0). The PWM-only part is what the
gym-pybullet-drones DSLPID controller assumes (PWM2RPM_SCALE 0.2685, PWM2RPM_CONST 4070.3,
:mod:`suite.dslpid`); a parameter set can declare its own in ``[motor_map]``.
:func:`fit_thrust_stand` fits both parts, and the thrust coefficient, to the Bitcraze
load-cell data (:mod:`suite.flightlog.thrust_stand`), where rotor speed and thrust are measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suite.params import MotorMap, ParameterSet


def map_dict(mm: MotorMap) -> dict:
    """A motor map as the sysid report writes it (the line, the battery term, the source)."""
    return {
        "rpm_const": mm.rpm_const,
        "rpm_per_pwm": mm.rpm_per_pwm,
        "thrust_per_volt": mm.thrust_per_volt,
        "vbat_ref_v": mm.vbat_ref_v,
        "source": mm.source,
    }


def declared(p: ParameterSet) -> MotorMap:
    """The parameter set's motor map (:attr:`ParameterSet.motor`: its ``[motor_map]``, or
    DSLPID's PWM-to-rpm line when it declares none).
    """
    return p.motor


#: The yaw reaction torque per unit rotor thrust (km / kf, m) of the Crazyflie 2.x: the
#: firmware's thrustToTorque (crazyflie-firmware, src/modules/src/power_distribution_quadrotor.c).
#: The thrust stand measures thrust and rotor speed, not torque; a set fitted with the stand's
#: kf takes km = this times kf unless the flights identify the yaw reaction plausibly.
CRAZYFLIE_THRUST_TO_TORQUE_M = 0.005964552


@dataclass(frozen=True)
class ThrustStandFit:
    kf_n_per_rpm2: float
    kf_rms_n: float  # per-rotor thrust residual of kf rpm^2
    pwm_only: MotorMap  # at the stand's mean battery voltage
    with_battery: MotorMap
    rpm_rms: float
    samples: int
    files: tuple[str, ...]

    def as_dict(self) -> dict:
        return {
            "kf_n_per_rpm2": self.kf_n_per_rpm2,
            "km_per_kf_m": CRAZYFLIE_THRUST_TO_TORQUE_M,
            "km_per_kf_source": (
                "the Crazyflie firmware's thrustToTorque (crazyflie-firmware, "
                "power_distribution_quadrotor.c); the stand measures no torque"
            ),
            "kf_rms_n": self.kf_rms_n,
            "pwm_only": map_dict(self.pwm_only),
            "with_battery": map_dict(self.with_battery),
            "rpm_rms": self.rpm_rms,
            "samples": self.samples,
            "files": list(self.files),
        }


#: PWM at which the stand's battery dependence is expressed as a thrust fraction per volt
#: (NanoBench hovers at 50,000-59,000)
PWM_REF = 50000.0


def fit_thrust_stand(records) -> ThrustStandFit:
    """Fit kf (thrust = kf rpm^2 per rotor) and the PWM(+vbat) maps to thrust-stand records.

    The rotor speed is fitted jointly on the command and the voltage,
    rpm = a + b pwm + c pwm (vbat - v_ref), v_ref the stand's mean voltage (under load the
    voltage falls as the command rises, so the two must be fitted together). ``pwm_only`` is
    the line at v_ref; ``with_battery`` adds the battery term as a thrust fraction per volt at
    :data:`PWM_REF`: d ln(T) / d vbat = 2 c PWM_REF / rpm(PWM_REF), the quantity the flight
    logs identify.
    """
    rpm, pwm, vbat, thrust, files = [], [], [], [], []
    for d in records:
        s = d.spinning
        rpm.append(d.rpm[s].mean(axis=1))
        pwm.append(d.pwm[s])
        vbat.append(d.vbat_v[s])
        thrust.append(d.thrust_n[s] / 4.0)
        files.append(d.name)
    rpm, pwm, vbat, thrust = (np.concatenate(x) for x in (rpm, pwm, vbat, thrust))
    if rpm.size < 20:
        raise ValueError("thrust-stand data: fewer than 20 samples with the rotors turning")
    r2 = rpm**2
    kf = float(r2 @ thrust / (r2 @ r2))
    kf_rms = float(np.sqrt(np.mean((thrust - kf * r2) ** 2)))
    v_ref = float(np.mean(vbat))
    A = np.column_stack([np.ones_like(pwm), pwm, pwm * (vbat - v_ref)])
    c, *_ = np.linalg.lstsq(A, rpm, rcond=None)
    line = MotorMap(float(c[0]), float(c[1]), 0.0, v_ref, "thrust stand, PWM only (at v_ref)")
    per_volt = float(2.0 * c[2] * PWM_REF / (c[0] + c[1] * PWM_REF))
    full = MotorMap(
        line.rpm_const,
        line.rpm_per_pwm,
        per_volt,
        v_ref,
        "thrust stand, PWM and vbat (battery term at PWM 50,000)",
    )
    rpm_rms = float(np.sqrt(np.mean((A @ c - rpm) ** 2)))
    return ThrustStandFit(kf, kf_rms, line, full, rpm_rms, int(rpm.size), tuple(files))
