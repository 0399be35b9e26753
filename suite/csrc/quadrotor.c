// crazyland quadrotor engine plugin for MuJoCo 4.
//
// One plugin instance per drone, attached to the drone's body and to its four
// rotor actuators. MuJoCo calls it inside every physics substep (mj_step), so the
// rotor forces, rotor drag, wind and ground effect are evaluated at the state of
// each substep, in C, without Python in the loop.
//
//   ACTUATOR capability: actuator_force[i] = kf_i * omega_i^2 (rotor thrust, N).
//     Two ways to apply it (attribute "rotor_wrench"):
//     0 (default; crazyland model 1): the actuator's site transmission puts it on the rotor
//       axis (body z) at the rotor, and its gear (0 0 1 0 0 spin_i*km_i/kf_i) adds the yaw
//       reaction torque;
//     1 (crazyland model 2): the actuators' transmissions carry no force (gear zero, on a
//       transmission of no cost such as the free joint), and the PASSIVE capability applies
//       the four rotors' thrusts and yaw torques as one closed-form wrench on the free body:
//         F_world = R sum_i f_i a_i,  tau_body = sum_i f_i (r_i x a_i + yaw_i a_i),
//       with f_i = kf_i omega_i^2, a_i the rotor axis (the z axis of the site named in
//       "rotor_sites") and r_i its position relative to the free joint's anchor, both in the
//       body frame, and yaw_i = spin_i km_i / kf_i ("rotor_yaw", the gear entry of model 1).
//       Mathematically the same generalized force as the site transmissions' J^T (f_i gear_i),
//       without a site Jacobian per rotor.
//   PASSIVE capability: adds to qfrc_passive, as one wrench at the centre of mass (mj_applyFT),
//     - rotor drag, the paper's Eq. 5 (after Forster 2015):
//         D_world = R * ( -K_aero * Omega_sum * R^T (v_world - W(x, t)) ),
//       K_aero = diag(kxy, kxy, kz), Omega_sum in rad/s, at the centre of mass;
//     - wind W(x, t): a steady world-frame wind plus Gaussian vortices, Eq. 6-7:
//         W_i(x,t) = a_i * exp(-|x - c_i(t)|^2 / (2 r_i^2)) * (-(y - c_iy), x - c_ix, 0),
//       c_i(t) = c_i0 + u_i t, a_i = (-1)^o_i * w_max (1/s);
//     - body damping (optional, attribute "damping" = lin quad): F = -m v (lin + quad |v|) on
//       the ground velocity of the centre of mass, what pybullet's default link damping does
//       to a gym-pybullet-drones drone (the parity set only);
//     - ground effect, per rotor along the body z axis at the rotor, with
//       g_i = ge_coeff * (prop_radius / (4 h_i))^2 and
//       h_i = max(rotor height above the floor plane z = floor_z, ge_hclip):
//         ge_shape "shi" (default; Shi et al. 2019, as in gym-pybullet-drones):
//           F_i = kf_i omega_i^2 * g_i,
//         ge_shape "cheeseman" (Cheeseman & Bennett 1955, T_IGE / T_OGE = 1 / (1 - g_i)):
//           F_i = kf_i omega_i^2 * g_i / (1 - g_i),
//       applied only while |roll| and |pitch| are below ge_max_tilt.
//
// Battery (optional, attribute "battery" = v_start drain sag thrust_per_volt vbat_ref omega_max):
// the voltage under load is vbat = v_start - drain t - sag load, load = sum_i omega_i^2 /
// (n omega_max^2), and every rotor turns at omega_i sqrt(1 + thrust_per_volt (vbat - vbat_ref)),
// so that its thrust carries the motor map's voltage term. Without it, the rotors turn at the
// commanded (lagged) speeds.
//
// Rotor speeds omega_i (rad/s) are the actuators' activations: MuJoCo integrates
// the first-order motor lag exactly (dyntype filterexact, dynprm = tau). With
// actearly, the speed used in a substep is the activation at the end of that
// substep, act + (ctrl - act)(1 - exp(-h/tau)); tau = 0 gives instant motors.
// An instant motor can also be written as MuJoCo's Euler filter (dyntype filter) with tau
// equal to the timestep, which reaches the command within one substep without the exact
// filter's exp(-h/tau) (whose underflow at tau = 0 takes libm's error path): the speed is
// then the command, as for filterexact with tau = 0. A filter with another tau is MuJoCo's
// Euler update, act + h (ctrl - act) / tau.
// Every force in a substep uses the same rotor speeds.
//
// Per-episode wind and diagnostics live in the instance's plugin_state (part of
// the MuJoCo state, so mj_getState/mj_setState and mujoco.batch carry it). The
// layout (quadrotor.h) is exported to Python as module constants (see PyInit__quadrotor in
// module.c); the Python reference implementation (suite/reference.py) mirrors every formula.

#define _USE_MATH_DEFINES
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "quadrotor.h"

#define MAX_ROTORS 8

static const char* kAttributes[] = {
    "mode",          // "full" (default) or "off": no force, no diagnostics (reference path)
    "drag",          // 0/1
    "drag_kxy",      // N per (m/s) per (rad/s)
    "drag_kz",       // N per (m/s) per (rad/s)
    "wind",          // 0/1
    "max_vortices",  // capacity of the vortex table
    "steady_wind",   // 3 numbers, m/s, world
    "ground_effect", // 0/1
    "ge_coeff",      // dimensionless
    "ge_hclip",      // m
    "prop_radius",   // m
    "ge_max_tilt",   // rad
    "ge_shape",      // "shi" (default) or "cheeseman"
    "floor_z",       // m, world height of the floor plane (ground-effect reference)
    "kf",            // one per rotor actuator, N/(rad/s)^2, actuator order
    "km",            // one per rotor actuator, N m/(rad/s)^2, actuator order
    "battery",       // empty (off) or 6 numbers: V, V/s, V, 1/V, V, rad/s (see above)
    "damping",       // empty (off) or 2 numbers: 1/s, 1/m (pybullet's link damping, below)
    "rotor_wrench",  // 0 (default): site transmissions; 1: the plugin's closed-form wrench
    "rotor_sites",   // with rotor_wrench 1: one site name per rotor actuator, actuator order
    "rotor_yaw",     // with rotor_wrench 1: one per rotor, yaw torque per thrust (m)
};
#define NATTR ((int)(sizeof(kAttributes) / sizeof(kAttributes[0])))

typedef struct {
  int off;
  int body;
  int nrotor;
  int actuator[MAX_ROTORS];
  int site[MAX_ROTORS];
  mjtNum kf[MAX_ROTORS];
  mjtNum km[MAX_ROTORS];
  int drag;
  mjtNum kxy, kz;
  int wind;
  int max_vortices;
  mjtNum steady[3];
  int ground;
  mjtNum ge_coeff, ge_hclip, prop_radius, ge_max_tilt, floor_z;
  mjtNum ge_sin_pitch, ge_cos_roll;  // derived from ge_max_tilt, see tilt_ok
  int ge_cheeseman;                   // ge_shape is "cheeseman"
  int free_root;  // the body is a root body with one free joint: closed-form wrench
  int damping;
  mjtNum damp_lin, damp_quad, mass;  // 1/s, 1/m, kg (the body's)
  int battery;
  mjtNum bat_v0, bat_drain, bat_sag, bat_tpv, bat_vref, bat_inv_load;  // see "battery"
  int wrench;  // rotor_wrench: the plugin applies the rotor thrusts and yaw torques
  mjtNum rotor_axis[MAX_ROTORS][3];    // rotor axis a_i, body frame (rotor_wrench)
  mjtNum rotor_moment[MAX_ROTORS][3];  // r_i x a_i + yaw_i a_i, body frame, m (rotor_wrench)
} Config;

// ---- configuration parsing -----------------------------------------------------

static const char* attr(const mjModel* m, int instance, const char* name) {
  const char* v = mj_getPluginConfig(m, instance, name);
  return (v && v[0]) ? v : NULL;
}

static int read_numbers(const char* s, mjtNum* out, int n) {
  int k = 0;
  char* end;
  while (s && *s && k < n) {
    double x = strtod(s, &end);
    if (end == s) return -1;
    out[k++] = x;
    s = end;
  }
  while (s && *s == ' ') s++;
  if (s && *s) return -1;  // trailing garbage or too many numbers
  return k;
}

static int read_scalar(const mjModel* m, int instance, const char* name, mjtNum dflt, mjtNum* out) {
  const char* v = attr(m, instance, name);
  if (!v) {
    *out = dflt;
    return 0;
  }
  if (read_numbers(v, out, 1) != 1) {
    mju_warning("crazyland.quadrotor: attribute '%s' must be one number, got '%s'", name, v);
    return -1;
  }
  return 0;
}

// The rotor sites ("rotor_sites") and yaw ratios ("rotor_yaw") of the closed-form rotor wrench,
// and each rotor's body-frame axis and moment per newton of thrust, from the model.
static int rotor_wrench_config(const mjModel* m, int instance, Config* c) {
  const char* names = attr(m, instance, "rotor_sites");
  char name[256];
  int k = 0;
  while (names && *names) {
    while (*names == ' ') names++;
    if (!*names) break;
    int len = 0;
    while (names[len] && names[len] != ' ') len++;
    if (k == c->nrotor || len >= (int)sizeof(name)) {
      k = -1;
      break;
    }
    memcpy(name, names, len);
    name[len] = 0;
    int id = mj_name2id(m, mjOBJ_SITE, name);
    if (id < 0 || m->site_bodyid[id] != c->body) {
      mju_warning("crazyland.quadrotor: rotor site '%s' is not a site of the plugin's body", name);
      return -1;
    }
    c->site[k++] = id;
    names += len;
  }
  if (k != c->nrotor) {
    mju_warning("crazyland.quadrotor: 'rotor_sites' needs %d site names", c->nrotor);
    return -1;
  }
  mjtNum yaw[MAX_ROTORS];
  const char* y = attr(m, instance, "rotor_yaw");
  if (!y || read_numbers(y, yaw, MAX_ROTORS) != c->nrotor) {
    mju_warning("crazyland.quadrotor: 'rotor_yaw' needs %d numbers", c->nrotor);
    return -1;
  }
  const mjtNum* anchor = m->jnt_pos + 3 * m->body_jntadr[c->body];
  for (int r = 0; r < c->nrotor; r++) {
    const mjtNum* q = m->site_quat + 4 * c->site[r];
    mjtNum R[9];
    mju_quat2Mat(R, q);
    mjtNum a[3] = {R[2], R[5], R[8]};  // the site's z axis in the body frame
    mjtNum p[3] = {m->site_pos[3 * c->site[r] + 0] - anchor[0],
                   m->site_pos[3 * c->site[r] + 1] - anchor[1],
                   m->site_pos[3 * c->site[r] + 2] - anchor[2]};
    mjtNum* mom = c->rotor_moment[r];
    mom[0] = p[1] * a[2] - p[2] * a[1] + yaw[r] * a[0];
    mom[1] = p[2] * a[0] - p[0] * a[2] + yaw[r] * a[1];
    mom[2] = p[0] * a[1] - p[1] * a[0] + yaw[r] * a[2];
    c->rotor_axis[r][0] = a[0];
    c->rotor_axis[r][1] = a[1];
    c->rotor_axis[r][2] = a[2];
  }
  return 0;
}

static int config_from_model(const mjModel* m, int instance, Config* c) {
  memset(c, 0, sizeof(*c));
  const char* mode = attr(m, instance, "mode");
  if (mode && strcmp(mode, "full") && strcmp(mode, "off")) {
    mju_warning("crazyland.quadrotor: mode must be 'full' or 'off', got '%s'", mode);
    return -1;
  }
  c->off = mode && !strcmp(mode, "off");

  c->body = -1;
  for (int b = 0; b < m->nbody; b++) {
    if (m->body_plugin[b] == instance) {
      if (c->body != -1) {
        mju_warning("crazyland.quadrotor: instance %d is attached to several bodies", instance);
        return -1;
      }
      c->body = b;
    }
  }
  if (c->body < 0) {
    mju_warning("crazyland.quadrotor: instance %d is attached to no body", instance);
    return -1;
  }
  c->free_root = m->body_parentid[c->body] == 0 && m->body_jntnum[c->body] == 1 &&
                 m->jnt_type[m->body_jntadr[c->body]] == mjJNT_FREE;

  mjtNum flag, nv;
  if (read_scalar(m, instance, "rotor_wrench", 0, &flag)) return -1;
  c->wrench = flag != 0;
  if (c->wrench && !c->free_root) {
    mju_warning("crazyland.quadrotor: rotor_wrench needs a root body with one free joint");
    return -1;
  }

  c->nrotor = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    if (c->nrotor == MAX_ROTORS) {
      mju_warning("crazyland.quadrotor: more than %d rotor actuators", MAX_ROTORS);
      return -1;
    }
    if (c->wrench) {
      // the transmission must carry no force: the plugin's wrench applies it
      for (int k = 0; k < 6; k++) {
        if (m->actuator_gear[6 * i + k] != 0) {
          mju_warning("crazyland.quadrotor: with rotor_wrench, rotor actuator %d needs gear 0", i);
          return -1;
        }
      }
      if (m->actuator_forcelimited[i]) {
        mju_warning("crazyland.quadrotor: with rotor_wrench, rotor actuator %d cannot be "
                    "forcelimited", i);
        return -1;
      }
    } else if (m->actuator_trntype[i] != mjTRN_SITE) {
      mju_warning("crazyland.quadrotor: rotor actuator %d needs a site transmission", i);
      return -1;
    }
    int dyn = m->actuator_dyntype[i];
    if ((dyn != mjDYN_FILTEREXACT && dyn != mjDYN_FILTER) || m->actuator_actnum[i] != 1) {
      mju_warning("crazyland.quadrotor: rotor actuator %d needs dyntype filterexact or filter, "
                  "actdim 1", i);
      return -1;
    }
    c->actuator[c->nrotor] = i;
    c->site[c->nrotor] = c->wrench ? -1 : m->actuator_trnid[2 * i];
    c->nrotor++;
  }
  if (c->nrotor == 0) {
    mju_warning("crazyland.quadrotor: instance %d has no rotor actuators", instance);
    return -1;
  }
  if (c->wrench && rotor_wrench_config(m, instance, c)) return -1;

  const char* kf = attr(m, instance, "kf");
  const char* km = attr(m, instance, "km");
  if (!kf || read_numbers(kf, c->kf, MAX_ROTORS) != c->nrotor) {
    mju_warning("crazyland.quadrotor: 'kf' needs %d numbers", c->nrotor);
    return -1;
  }
  if (!km || read_numbers(km, c->km, MAX_ROTORS) != c->nrotor) {
    mju_warning("crazyland.quadrotor: 'km' needs %d numbers", c->nrotor);
    return -1;
  }

  if (read_scalar(m, instance, "drag", 1, &flag)) return -1;
  c->drag = flag != 0;
  if (read_scalar(m, instance, "drag_kxy", 0, &c->kxy)) return -1;
  if (read_scalar(m, instance, "drag_kz", 0, &c->kz)) return -1;
  if (read_scalar(m, instance, "wind", 1, &flag)) return -1;
  c->wind = flag != 0;
  if (read_scalar(m, instance, "max_vortices", 16, &nv)) return -1;
  if (nv < 0 || nv > 1024) {
    mju_warning("crazyland.quadrotor: max_vortices must be in [0, 1024]");
    return -1;
  }
  c->max_vortices = (int)nv;
  const char* steady = attr(m, instance, "steady_wind");
  if (steady && read_numbers(steady, c->steady, 3) != 3) {
    mju_warning("crazyland.quadrotor: 'steady_wind' needs 3 numbers");
    return -1;
  }
  if (read_scalar(m, instance, "ground_effect", 1, &flag)) return -1;
  c->ground = flag != 0;
  if (read_scalar(m, instance, "ge_coeff", 0, &c->ge_coeff)) return -1;
  if (read_scalar(m, instance, "ge_hclip", 0.01, &c->ge_hclip)) return -1;
  if (read_scalar(m, instance, "prop_radius", 0, &c->prop_radius)) return -1;
  if (read_scalar(m, instance, "ge_max_tilt", 1.5707963267948966, &c->ge_max_tilt)) return -1;
  if (read_scalar(m, instance, "floor_z", 0, &c->floor_z)) return -1;
  c->ge_sin_pitch = sin(c->ge_max_tilt < M_PI / 2 ? c->ge_max_tilt : M_PI / 2);
  c->ge_cos_roll = cos(c->ge_max_tilt);
  if (c->ge_hclip <= 0) {
    mju_warning("crazyland.quadrotor: ge_hclip must be positive");
    return -1;
  }
  const char* shape = attr(m, instance, "ge_shape");
  if (shape && strcmp(shape, "shi") && strcmp(shape, "cheeseman")) {
    mju_warning("crazyland.quadrotor: ge_shape must be 'shi' or 'cheeseman', got '%s'", shape);
    return -1;
  }
  c->ge_cheeseman = shape && !strcmp(shape, "cheeseman");
  if (c->ge_cheeseman) {
    mjtNum q = c->prop_radius / (4 * c->ge_hclip);
    if (!(c->ge_coeff * q * q < 1)) {
      mju_warning("crazyland.quadrotor: ge_shape 'cheeseman' needs ge_coeff (prop_radius / "
                  "(4 ge_hclip))^2 below 1");
      return -1;
    }
  }
  const char* damp = attr(m, instance, "damping");
  if (damp) {
    mjtNum b[2];
    if (read_numbers(damp, b, 2) != 2) {
      mju_warning("crazyland.quadrotor: 'damping' needs 2 numbers");
      return -1;
    }
    c->damping = 1;
    c->damp_lin = b[0];
    c->damp_quad = b[1];
    c->mass = m->body_mass[c->body];
  }
  const char* bat = attr(m, instance, "battery");
  if (bat) {
    mjtNum b[6];
    if (read_numbers(bat, b, 6) != 6 || !(b[5] > 0)) {
      mju_warning("crazyland.quadrotor: 'battery' needs 6 numbers, the last positive");
      return -1;
    }
    c->battery = 1;
    c->bat_v0 = b[0];
    c->bat_drain = b[1];
    c->bat_sag = b[2];
    c->bat_tpv = b[3];
    c->bat_vref = b[4];
    c->bat_inv_load = 1 / (c->nrotor * b[5] * b[5]);
  }
  return 0;
}

// ---- the physics ---------------------------------------------------------------

// 3-vector helpers: MuJoCo's mju_sub3, mju_addTo3, mju_cross, mju_mulMatVec3 and
// mju_mulMatTVec3 with the same operations in the same order, inlined (the library's are calls
// through the PLT).
static inline void sub3(mjtNum r[3], const mjtNum a[3], const mjtNum b[3]) {
  r[0] = a[0] - b[0];
  r[1] = a[1] - b[1];
  r[2] = a[2] - b[2];
}

static inline void add_to3(mjtNum r[3], const mjtNum a[3]) {
  r[0] += a[0];
  r[1] += a[1];
  r[2] += a[2];
}

static inline void cross3(mjtNum r[3], const mjtNum a[3], const mjtNum b[3]) {
  mjtNum r0 = a[1] * b[2] - a[2] * b[1];
  mjtNum r1 = a[2] * b[0] - a[0] * b[2];
  mjtNum r2 = a[0] * b[1] - a[1] * b[0];
  r[0] = r0;
  r[1] = r1;
  r[2] = r2;
}

// r = M v (row = 3, col = 1) or M^T v (row = 1, col = 3) for a row-major 3x3 M
static inline void mat_vec3(mjtNum r[3], const mjtNum M[9], const mjtNum v[3], int row, int col) {
  mjtNum out[3];
  for (int i = 0; i < 3; i++) {
    out[i] = M[i * row] * v[0] + M[i * row + col] * v[1] + M[i * row + 2 * col] * v[2];
  }
  r[0] = out[0];
  r[1] = out[1];
  r[2] = out[2];
}

// Rotor speed (rad/s) that acts during this substep: the activation after the
// substep's exact filter update when the actuator is actearly, else the current one.
static mjtNum rotor_speed(const mjModel* m, const mjData* d, int i) {
  mjtNum act = d->act[m->actuator_actadr[i]];
  if (!m->actuator_actearly[i]) return act;
  mjtNum ctrl = d->ctrl[i];
  if (m->actuator_ctrllimited[i]) {
    const mjtNum* r = m->actuator_ctrlrange + 2 * i;
    ctrl = ctrl < r[0] ? r[0] : (ctrl > r[1] ? r[1] : ctrl);
  }
  mjtNum tau = m->actuator_dynprm[i * mjNDYN];
  // an instant motor (tau at or below MuJoCo's mjMINVAL) reaches the command within the
  // substep, without exp(-h/tau)
  if (tau <= mjMINVAL) return ctrl;
  if (m->actuator_dyntype[i] == mjDYN_FILTER) {
    // MuJoCo's Euler filter; with tau equal to the timestep it reaches the command
    if (tau == m->opt.timestep) return ctrl;
    return act + (ctrl - act) / tau * m->opt.timestep;
  }
  return act + (ctrl - act) * (1 - exp(-m->opt.timestep / tau));
}

// Battery sag: scales the rotor speeds omega (rad/s) by the voltage term of the motor map and
// writes the voltage under load to the state.
static __attribute__((noinline)) void battery_sag(const Config* c, mjtNum t, mjtNum* omega,
                                                  mjtNum* s) {
  mjtNum load = 0;
  for (int k = 0; k < c->nrotor; k++) load += omega[k] * omega[k];
  load *= c->bat_inv_load;
  mjtNum vbat = c->bat_v0 - c->bat_drain * t - c->bat_sag * load;
  mjtNum gain = 1 + c->bat_tpv * (vbat - c->bat_vref);
  mjtNum scale = gain > 0 ? sqrt(gain) : 0;
  for (int k = 0; k < c->nrotor; k++) omega[k] *= scale;
  s[QS_VBAT] = vbat;
}

static int tilt_ok(const Config* c, const mjtNum* R) {
  if (!(fabs(R[6]) < c->ge_sin_pitch)) return 0;  // |pitch| < min(max_tilt, pi/2)
  if (c->ge_max_tilt >= M_PI) return 1;
  mjtNum n = sqrt(R[7] * R[7] + R[8] * R[8]);
  return n > 0 && R[8] > n * c->ge_cos_roll;  // cos(roll) > cos(max_tilt)
}

static int nstate(const mjModel* m, int instance) {
  mjtNum nv = 16;
  const char* v = attr(m, instance, "max_vortices");
  if (v && read_numbers(v, &nv, 1) != 1) nv = 0;
  if (nv < 0) nv = 0;
  if (nv > 1024) nv = 1024;
  return QS_VORTEX + QS_VORTEX_SIZE * (int)nv;
}

static int init(const mjModel* m, mjData* d, int instance) {
  Config* c = (Config*)malloc(sizeof(Config));
  if (!c) return -1;
  if (config_from_model(m, instance, c)) {
    free(c);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)c;
  return 0;
}

static void destroy(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  Config* c = (Config*)malloc(sizeof(Config));
  if (c) memcpy(c, (const void*)src->plugin_data[instance], sizeof(Config));
  dest->plugin_data[instance] = (uintptr_t)c;
}

static void reset(const mjModel* m, mjtNum* state, void* plugin_data, int instance) {
  const Config* c = (const Config*)plugin_data;
  int n = nstate(m, instance);
  for (int k = 0; k < n; k++) state[k] = 0;
  if (c) {
    state[QS_STEADY + 0] = c->steady[0];
    state[QS_STEADY + 1] = c->steady[1];
    state[QS_STEADY + 2] = c->steady[2];
  }
}

// Wind velocity (world, m/s) at world point x, time t, from the instance state.
static void wind_at(const Config* c, const mjtNum* s, const mjtNum x[3], mjtNum t, mjtNum w[3]) {
  w[0] = s[QS_STEADY + 0];
  w[1] = s[QS_STEADY + 1];
  w[2] = s[QS_STEADY + 2];
  int nv = (int)s[QS_NVORTEX];
  if (nv > c->max_vortices) nv = c->max_vortices;
  for (int k = 0; k < nv; k++) {
    const mjtNum* v = s + QS_VORTEX + QS_VORTEX_SIZE * k;
    mjtNum dx = x[0] - (v[0] + v[3] * t);
    mjtNum dy = x[1] - (v[1] + v[4] * t);
    mjtNum dz = x[2] - (v[2] + v[5] * t);
    mjtNum r = v[6];
    if (r <= 0) continue;
    mjtNum g = v[7] * exp(-(dx * dx + dy * dy + dz * dz) / (2 * r * r));
    w[0] += -dy * g;
    w[1] += dx * g;
  }
}

// Add a world-frame force and torque, applied at world point p of the body, to qfrc_passive.
// For a free-floating root body (the drone), the free joint's Jacobian is known in closed form:
// translation dofs take the force, the (body-frame) rotation dofs take
// R^T (tau + (p - anchor) x f). Other kinematic trees go through mj_applyFT.
static void apply_wrench(const mjModel* m, mjData* d, const Config* c, const mjtNum f[3],
                         const mjtNum tau[3], const mjtNum p[3]) {
  if (!c->free_root) {
    mj_applyFT(m, d, f, tau, p, c->body, d->qfrc_passive);
    return;
  }
  const int j = m->body_jntadr[c->body];
  mjtNum* q = d->qfrc_passive + m->jnt_dofadr[j];
  const mjtNum* R = d->xmat + 9 * c->body;
  mjtNum arm[3], t[3];
  sub3(arm, p, d->xanchor + 3 * j);
  cross3(t, arm, f);
  add_to3(t, tau);
  q[0] += f[0];
  q[1] += f[1];
  q[2] += f[2];
  q[3] += R[0] * t[0] + R[3] * t[1] + R[6] * t[2];
  q[4] += R[1] * t[0] + R[4] * t[1] + R[7] * t[2];
  q[5] += R[2] * t[0] + R[5] * t[1] + R[8] * t[2];
}

// The rotors' thrusts and yaw torques as one generalized force on the free body (rotor_wrench):
// the world-frame force on the translation dofs, the body-frame torque about the joint anchor on
// the rotation dofs.
static void add_rotor_wrench(const mjModel* m, mjData* d, const Config* c, const mjtNum* omega,
                             const mjtNum* R) {
  mjtNum f_b[3] = {0, 0, 0}, t_b[3] = {0, 0, 0};
  for (int k = 0; k < c->nrotor; k++) {
    mjtNum f = c->kf[k] * (omega[k] * omega[k]);
    const mjtNum* a = c->rotor_axis[k];
    const mjtNum* mom = c->rotor_moment[k];
    f_b[0] += f * a[0];
    f_b[1] += f * a[1];
    f_b[2] += f * a[2];
    t_b[0] += f * mom[0];
    t_b[1] += f * mom[1];
    t_b[2] += f * mom[2];
  }
  mjtNum* q = d->qfrc_passive + m->jnt_dofadr[m->body_jntadr[c->body]];
  mjtNum f_w[3];
  mat_vec3(f_w, R, f_b, 3, 1);
  q[0] += f_w[0];
  q[1] += f_w[1];
  q[2] += f_w[2];
  q[3] += t_b[0];
  q[4] += t_b[1];
  q[5] += t_b[2];
}

static void compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  const Config* c = (const Config*)d->plugin_data[instance];
  if (!c) return;
  mjtNum* s = d->plugin_state + m->plugin_stateadr[instance];

  if (c->off) {  // reference mode: the rotors carry no force; Python applies everything
    if (capability_bit & mjPLUGIN_ACTUATOR) {
      for (int k = 0; k < c->nrotor; k++) d->actuator_force[c->actuator[k]] = 0;
    }
    return;
  }

  mjtNum omega[MAX_ROTORS];
  for (int k = 0; k < c->nrotor; k++) omega[k] = rotor_speed(m, d, c->actuator[k]);
  if (__builtin_expect(c->battery, 0)) battery_sag(c, d->time, omega, s);

  if (capability_bit & mjPLUGIN_ACTUATOR) {
    mjtNum power = 0;
    for (int k = 0; k < c->nrotor; k++) {
      mjtNum w2 = omega[k] * omega[k];
      d->actuator_force[c->actuator[k]] = c->kf[k] * w2;
      power += c->km[k] * w2 * fabs(omega[k]);
    }
    s[QS_POWER] = power;
  }

  if (!(capability_bit & mjPLUGIN_PASSIVE)) return;
  const int b = c->body;
  const mjtNum* R = d->xmat + 9 * b;  // body to world, row-major
  const mjtNum* com = d->xipos + 3 * b;
  // velocity of the centre of mass: the free joint's linear velocity is that of the body
  // origin (world frame), its angular velocity is in the body frame
  const mjtNum* qv = d->qvel + m->jnt_dofadr[m->body_jntadr[b]];
  mjtNum w_world[3], arm[3], v[3];
  mat_vec3(w_world, R, qv + 3, 3, 1);
  sub3(arm, com, d->xpos + 3 * b);
  cross3(v, w_world, arm);
  add_to3(v, qv);

  // wind at the centre of mass
  mjtNum w[3] = {0, 0, 0};
  if (c->wind) wind_at(c, s, com, d->time, w);
  s[QS_WIND + 0] = w[0];
  s[QS_WIND + 1] = w[1];
  s[QS_WIND + 2] = w[2];

  // rotor drag on the air-relative velocity, computed in the body frame
  mjtNum drag[3] = {0, 0, 0};
  if (c->drag) {
    mjtNum osum = 0;
    for (int k = 0; k < c->nrotor; k++) osum += fabs(omega[k]);
    mjtNum rel[3] = {v[0] - w[0], v[1] - w[1], v[2] - w[2]};
    mjtNum rel_b[3];
    mat_vec3(rel_b, R, rel, 1, 3);  // R^T rel
    mjtNum f_b[3] = {-c->kxy * osum * rel_b[0], -c->kxy * osum * rel_b[1],
                     -c->kz * osum * rel_b[2]};
    mat_vec3(drag, R, f_b, 3, 1);
  }
  s[QS_DRAG + 0] = drag[0];
  s[QS_DRAG + 1] = drag[1];
  s[QS_DRAG + 2] = drag[2];

  // ground effect: extra thrust along body z at each rotor
  mjtNum gsum[3] = {0, 0, 0};
  mjtNum gforce[MAX_ROTORS];
  int ground_on = 0;
  if (c->ground) {
    // |roll| < max_tilt and |pitch| < max_tilt (ZYX Euler angles), without trigonometry:
    // pitch = -asin(R20) and roll = atan2(R21, R22) with cos(pitch) >= 0
    if (tilt_ok(c, R)) {
      ground_on = 1;
      for (int k = 0; k < c->nrotor; k++) {
        mjtNum h = d->site_xpos[3 * c->site[k] + 2] - c->floor_z;
        if (h < c->ge_hclip) h = c->ge_hclip;
        mjtNum q = c->prop_radius / (4 * h);
        if (__builtin_expect(c->ge_cheeseman, 0)) {
          mjtNum g = c->ge_coeff * q * q;
          gforce[k] = c->kf[k] * omega[k] * omega[k] * (g / (1 - g));
        } else {
          gforce[k] = c->kf[k] * omega[k] * omega[k] * c->ge_coeff * q * q;
        }
        gsum[0] += gforce[k] * R[2];
        gsum[1] += gforce[k] * R[5];
        gsum[2] += gforce[k] * R[8];
      }
    }
  }
  s[QS_GROUND + 0] = gsum[0];
  s[QS_GROUND + 1] = gsum[1];
  s[QS_GROUND + 2] = gsum[2];

  // one wrench at the centre of mass: drag plus the rotors' ground-effect forces, with the
  // torque of those forces about the centre of mass
  mjtNum force[3] = {drag[0] + gsum[0], drag[1] + gsum[1], drag[2] + gsum[2]};
  if (__builtin_expect(c->damping, 0)) {
    mjtNum k = -c->mass * (c->damp_lin + c->damp_quad * mju_norm3(v));
    force[0] += k * v[0];
    force[1] += k * v[1];
    force[2] += k * v[2];
  }
  mjtNum torque[3] = {0, 0, 0};
  if (ground_on) {
    for (int k = 0; k < c->nrotor; k++) {
      mjtNum f[3] = {gforce[k] * R[2], gforce[k] * R[5], gforce[k] * R[8]};
      mjtNum arm[3], t[3];
      sub3(arm, d->site_xpos + 3 * c->site[k], com);
      cross3(t, arm, f);
      add_to3(torque, t);
    }
  }
  apply_wrench(m, d, c, force, torque, com);
  if (c->wrench) add_rotor_wrench(m, d, c, omega, R);
}

static void advance(const mjModel* m, mjData* d, int instance) {
  mjtNum* s = d->plugin_state + m->plugin_stateadr[instance];
  s[QS_ENERGY] += m->opt.timestep * s[QS_POWER];
}

static int registered_slot = -1;

int quadrotor_register_plugin(void) {
  if (registered_slot >= 0) return registered_slot;
  mjpPlugin p;
  mjp_defaultPlugin(&p);
  p.name = "crazyland.quadrotor";
  p.capabilityflags = mjPLUGIN_ACTUATOR | mjPLUGIN_PASSIVE;
  p.nattribute = NATTR;
  p.attributes = kAttributes;
  p.nstate = nstate;
  p.init = init;
  p.destroy = destroy;
  p.copy = copy;
  p.reset = reset;
  p.compute = compute;
  p.advance = advance;
  registered_slot = mjp_registerPlugin(&p);
  return registered_slot;
}
