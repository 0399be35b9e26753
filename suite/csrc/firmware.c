// crazyland firmware in C: the drone's inner loop at the control rate.
//
// The DSLPID controller, the same equations as suite/dslpid.py (the readable reference, which
// tests hold this to): called once per control step for n controllers at once. Constants are
// packed by DSLPIDControl._packed_constants() in the order of the DC_* indices (quadrotor.h).
// One world's whole tick (motor cut-off, then DSLPID), the rule of suite.landing.Landing's
// Python inner loop, for the fused control step of suite._quadrotor.control_step.

#define _USE_MATH_DEFINES
#include <math.h>

#include "quadrotor.h"

// Angle a (rad) wrapped to [-pi, pi).
static double wrap(double a) {
  double r = fmod(a + M_PI, 2 * M_PI);
  if (r < 0) r += 2 * M_PI;
  return r - M_PI;
}

// One controller's step; always inlined into the batch loop below.
static inline __attribute__((always_inline)) void dslpid_one(
    const double* c, const double* pos, const double* quat, const double* vel,
    const double* target, double yaw_d, double* ip, double* ia, double* last, double* has_last,
    double* out) {
  double R[9];
  quat2mat(quat, R);
  const double dt = c[DC_DT];
  double e_p[3], f[3];
  for (int i = 0; i < 3; i++) {
    e_p[i] = target[i] - pos[i];
    ip[i] = clampd(ip[i] + e_p[i] * dt, -c[DC_ILIMP + i], c[DC_ILIMP + i]);
    f[i] = c[DC_KPF + i] * e_p[i] + c[DC_KIF + i] * ip[i] + c[DC_KDF + i] * (-vel[i]);
  }
  f[2] += c[DC_WEIGHT];
  double scalar = f[0] * R[2] + f[1] * R[5] + f[2] * R[8];
  if (scalar < 0) scalar = 0;
  double thrust_pwm = (sqrt(scalar / (4 * c[DC_KF])) - c[DC_CONST]) / c[DC_SCALE];

  double nf = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  double zd[3] = {0, 0, 1};
  if (nf > 0) { zd[0] = f[0] / nf; zd[1] = f[1] / nf; zd[2] = f[2] / nf; }
  double xc[3] = {cos(yaw_d), sin(yaw_d), 0};
  double yd[3] = {zd[1] * xc[2] - zd[2] * xc[1], zd[2] * xc[0] - zd[0] * xc[2],
                  zd[0] * xc[1] - zd[1] * xc[0]};
  double ny = sqrt(yd[0] * yd[0] + yd[1] * yd[1] + yd[2] * yd[2]);
  yd[0] /= ny; yd[1] /= ny; yd[2] /= ny;
  double xd[3] = {yd[1] * zd[2] - yd[2] * zd[1], yd[2] * zd[0] - yd[0] * zd[2],
                  yd[0] * zd[1] - yd[1] * zd[0]};
  // Rd columns: xd, yd, zd -> Rd[r][k]
  double Rd[9] = {xd[0], yd[0], zd[0], xd[1], yd[1], zd[1], xd[2], yd[2], zd[2]};
  // A = R^T Rd ; M = A^T - A = Rd^T R - R^T Rd
  double A[9];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      A[3 * i + k] = R[i] * Rd[k] + R[3 + i] * Rd[3 + k] + R[6 + i] * Rd[6 + k];
  double e_R[3] = {A[3 * 1 + 2] - A[3 * 2 + 1],   // M[2][1] = A[1][2] - A[2][1]
                   A[3 * 2 + 0] - A[3 * 0 + 2],   // M[0][2] = A[2][0] - A[0][2]
                   A[3 * 0 + 1] - A[3 * 1 + 0]};  // M[1][0] = A[0][1] - A[1][0]
  double rpy[3] = {atan2(R[7], R[8]), asin(clampd(-R[6], -1, 1)), atan2(R[3], R[0])};
  double torque[3];
  for (int i = 0; i < 3; i++) {
    double d_rpy = *has_last != 0 ? wrap(rpy[i] - last[i]) : 0;
    last[i] = rpy[i];
    double e_w = -d_rpy / dt;
    ia[i] = clampd(ia[i] - e_R[i] * dt, -c[DC_ILIMA + i], c[DC_ILIMA + i]);
    torque[i] = clampd(-c[DC_KPT + i] * e_R[i] + c[DC_KDT + i] * e_w + c[DC_KIT + i] * ia[i],
                       -c[DC_TLIM], c[DC_TLIM]);
  }
  *has_last = 1;
  const double rpm_to_rad = 2 * M_PI / 60;
  for (int k = 0; k < 4; k++) {
    const double* mx = c + DC_MIXER + 3 * k;
    double pwm = thrust_pwm + mx[0] * torque[0] + mx[1] * torque[1] + mx[2] * torque[2];
    pwm = clampd(pwm, c[DC_PWMMIN], c[DC_PWMMAX]);
    out[k] = (c[DC_SCALE] * pwm + c[DC_CONST]) * rpm_to_rad;
  }
}

void firmware_dslpid_step(ptrdiff_t n, const double* constants, const double* pos,
                          const double* quat, const double* vel, const double* target,
                          const double* yaw, double* integral_pos, double* integral_att,
                          double* last_rpy, double* has_last, double* out) {
  for (ptrdiff_t i = 0; i < n; i++) {
    dslpid_one(constants, pos + 3 * i, quat + 4 * i, vel + 3 * i, target + 3 * i, yaw[i],
               integral_pos + 3 * i, integral_att + 3 * i, last_rpy + 3 * i, has_last + i,
               out + 4 * i);
  }
}

void firmware_tick(const double* constants, double* fw, const double* pos, const double* quat,
                   const double* vel, double* integral_pos, double* integral_att,
                   double* last_rpy, double* has_last, double* out, double* ctrl) {
  if (fw[FW_CUT] == 0 && pos[2] - fw[FW_REST] < fw[FW_CUTOFF_H]) {
    if (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2] < fw[FW_CUTOFF_V2]) fw[FW_CUT] = 1;
  }
  if (fw[FW_CUT] != 0) {
    for (int k = 0; k < 4; k++) ctrl[k] = 0;
    return;
  }
  dslpid_one(constants, pos, quat, vel, fw + FW_SETPOINT, fw[FW_YAW], integral_pos,
             integral_att, last_rpy, has_last, out);
  for (int k = 0; k < 4; k++) ctrl[k] = out[k];
}
