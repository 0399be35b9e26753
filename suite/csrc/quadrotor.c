// crazyland quadrotor engine plugin for MuJoCo 4.
//
// One plugin instance per drone, attached to the drone's body and to its four
// rotor actuators. MuJoCo calls it inside every physics substep (mj_step), so the
// rotor forces, rotor drag, wind and ground effect are evaluated at the state of
// each substep, in C, without Python in the loop.
//
//   ACTUATOR capability: actuator_force[i] = kf_i * omega_i^2 (rotor thrust, N).
//     The actuator's site transmission puts it on the rotor axis (body z) at the
//     rotor, and its gear (0 0 1 0 0 spin_i*km_i/kf_i) adds the yaw reaction torque.
//   PASSIVE capability: adds to qfrc_passive, as one wrench at the centre of mass (mj_applyFT),
//     - rotor drag, the paper's Eq. 5 (after Forster 2015):
//         D_world = R * ( -K_aero * Omega_sum * R^T (v_world - W(x, t)) ),
//       K_aero = diag(kxy, kxy, kz), Omega_sum in rad/s, at the centre of mass;
//     - wind W(x, t): a steady world-frame wind plus Gaussian vortices, Eq. 6-7:
//         W_i(x,t) = a_i * exp(-|x - c_i(t)|^2 / (2 r_i^2)) * (-(y - c_iy), x - c_ix, 0),
//       c_i(t) = c_i0 + u_i t, a_i = (-1)^o_i * w_max (1/s);
//     - ground effect (Shi et al. 2019 form, as in gym-pybullet-drones), per rotor
//       along the body z axis at the rotor:
//         F_i = kf_i omega_i^2 * ge_coeff * (prop_radius / (4 h_i))^2,
//       h_i = max(rotor height above the floor plane z = floor_z, ge_hclip),
//       applied only while |roll| and |pitch| are below ge_max_tilt.
//
// Rotor speeds omega_i (rad/s) are the actuators' activations: MuJoCo integrates
// the first-order motor lag exactly (dyntype filterexact, dynprm = tau). With
// actearly, the speed used in a substep is the activation at the end of that
// substep, act + (ctrl - act)(1 - exp(-h/tau)); tau = 0 gives instant motors.
// Every force in a substep uses the same rotor speeds.
//
// Per-episode wind and diagnostics live in the instance's plugin_state (part of
// the MuJoCo state, so mj_getState/mj_setState and mujoco.batch carry it). The
// layout is exported to Python as module constants (see PyInit below); the
// Python reference implementation (suite/reference.py) mirrors every formula.

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define _USE_MATH_DEFINES
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

// ---- plugin_state layout (per instance) --------------------------------------
enum {
  QS_DRAG = 0,      // 3: drag force applied in the last substep, world frame, N
  QS_WIND = 3,      // 3: wind velocity at the centre of mass, world frame, m/s
  QS_GROUND = 6,    // 3: total ground-effect force in the last substep, world, N
  QS_POWER = 9,     // 1: rotor shaft power sum_i km_i omega_i^3 in the last substep, W
  QS_ENERGY = 10,   // 1: integral of QS_POWER over time since reset, J
  QS_STEADY = 11,   // 3: steady wind, world frame, m/s (input; reset from config)
  QS_NVORTEX = 14,  // 1: number of active vortices (input)
  QS_VORTEX = 15,   // 8 per vortex (input): c0x c0y c0z (m) ux uy uz (m/s) r (m) a (1/s)
  QS_VORTEX_SIZE = 8,
};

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
    "floor_z",       // m, world height of the floor plane (ground-effect reference)
    "kf",            // one per rotor actuator, N/(rad/s)^2, actuator order
    "km",            // one per rotor actuator, N m/(rad/s)^2, actuator order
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
  int free_root;  // the body is a root body with one free joint: closed-form wrench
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

  c->nrotor = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    if (c->nrotor == MAX_ROTORS) {
      mju_warning("crazyland.quadrotor: more than %d rotor actuators", MAX_ROTORS);
      return -1;
    }
    if (m->actuator_trntype[i] != mjTRN_SITE) {
      mju_warning("crazyland.quadrotor: rotor actuator %d needs a site transmission", i);
      return -1;
    }
    if (m->actuator_dyntype[i] != mjDYN_FILTEREXACT || m->actuator_actnum[i] != 1) {
      mju_warning("crazyland.quadrotor: rotor actuator %d needs dyntype filterexact, actdim 1", i);
      return -1;
    }
    c->actuator[c->nrotor] = i;
    c->site[c->nrotor] = m->actuator_trnid[2 * i];
    c->nrotor++;
  }
  if (c->nrotor == 0) {
    mju_warning("crazyland.quadrotor: instance %d has no rotor actuators", instance);
    return -1;
  }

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

  mjtNum flag, nv;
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
  return 0;
}

// ---- the physics ---------------------------------------------------------------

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
  // substep; skipping exp(-h/tau) here also avoids libm's slow underflow path
  if (tau <= mjMINVAL) return ctrl;
  return act + (ctrl - act) * (1 - exp(-m->opt.timestep / tau));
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
  mju_sub3(arm, p, d->xanchor + 3 * j);
  mju_cross(t, arm, f);
  mju_addTo3(t, tau);
  q[0] += f[0];
  q[1] += f[1];
  q[2] += f[2];
  q[3] += R[0] * t[0] + R[3] * t[1] + R[6] * t[2];
  q[4] += R[1] * t[0] + R[4] * t[1] + R[7] * t[2];
  q[5] += R[2] * t[0] + R[5] * t[1] + R[8] * t[2];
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
  mju_mulMatVec3(w_world, R, qv + 3);
  mju_sub3(arm, com, d->xpos + 3 * b);
  mju_cross(v, w_world, arm);
  mju_addTo3(v, qv);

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
    mju_mulMatTVec3(rel_b, R, rel);  // R^T rel
    mjtNum f_b[3] = {-c->kxy * osum * rel_b[0], -c->kxy * osum * rel_b[1],
                     -c->kz * osum * rel_b[2]};
    mju_mulMatVec3(drag, R, f_b);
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
        gforce[k] = c->kf[k] * omega[k] * omega[k] * c->ge_coeff * q * q;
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
  mjtNum torque[3] = {0, 0, 0};
  if (ground_on) {
    for (int k = 0; k < c->nrotor; k++) {
      mjtNum f[3] = {gforce[k] * R[2], gforce[k] * R[5], gforce[k] * R[8]};
      mjtNum arm[3], t[3];
      mju_sub3(arm, d->site_xpos + 3 * c->site[k], com);
      mju_cross(t, arm, f);
      mju_addTo3(torque, t);
    }
  }
  apply_wrench(m, d, c, force, torque, com);
}

static void advance(const mjModel* m, mjData* d, int instance) {
  mjtNum* s = d->plugin_state + m->plugin_stateadr[instance];
  s[QS_ENERGY] += m->opt.timestep * s[QS_POWER];
}

static int registered_slot = -1;

static int register_plugin(void) {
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

// ---- DSLPID inner loop (control rate), batched -----------------------------------
//
// The same equations as suite/dslpid.py (the readable reference, which tests hold this to):
// called once per control step for n controllers at once. Constants are packed by
// DSLPIDControl._packed_constants() in the order of the DC_* indices below.

enum {
  DC_KPF = 0, DC_KIF = 3, DC_KDF = 6, DC_KPT = 9, DC_KIT = 12, DC_KDT = 15,
  DC_ILIMP = 18, DC_ILIMA = 21, DC_TLIM = 24, DC_SCALE = 25, DC_CONST = 26,
  DC_PWMMIN = 27, DC_PWMMAX = 28, DC_MIXER = 29, DC_WEIGHT = 41, DC_KF = 42, DC_DT = 43,
  DC_SIZE = 44,
};

static double clampd(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static void quat2mat(const double* q, double* R) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}

static double wrap(double a) {
  double r = fmod(a + M_PI, 2 * M_PI);
  if (r < 0) r += 2 * M_PI;
  return r - M_PI;
}

static void dslpid_one(const double* c, const double* pos, const double* quat, const double* vel,
                       const double* target, double yaw_d, double* ip, double* ia, double* last,
                       double* has_last, double* out) {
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

// Acquire a writable (or read-only) C-contiguous float64 buffer of exactly `n` doubles.
static int get_f64(PyObject* obj, Py_buffer* view, Py_ssize_t n, int writable, const char* name) {
  int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(obj, view, flags) < 0) {
    PyErr_Format(PyExc_TypeError, "dslpid_step: '%s' must be a C-contiguous%s float64 array",
                 name, writable ? " writable" : "");
    return -1;
  }
  if (!view->format || strcmp(view->format, "d") || view->len != n * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "dslpid_step: '%s' must hold %zd float64 values", name, n);
    PyBuffer_Release(view);
    return -1;
  }
  return 0;
}

static PyObject* py_dslpid_step(PyObject* self, PyObject* args) {
  (void)self;
  PyObject* o[11];
  Py_ssize_t n;
  if (!PyArg_ParseTuple(args, "nOOOOOOOOOOO", &n, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5],
                        &o[6], &o[7], &o[8], &o[9], &o[10]))
    return NULL;
  static const char* names[11] = {"constants", "pos", "quat", "vel", "target", "yaw",
                                  "integral_pos", "integral_att", "last_rpy", "has_last", "out"};
  const Py_ssize_t sizes[11] = {DC_SIZE, 3 * n, 4 * n, 3 * n, 3 * n, n, 3 * n, 3 * n, 3 * n, n,
                                4 * n};
  const int writable[11] = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1};
  Py_buffer v[11];
  int got = 0;
  for (; got < 11; got++) {
    if (get_f64(o[got], &v[got], sizes[got], writable[got], names[got]) < 0) break;
  }
  if (got == 11) {
    const double* c = (const double*)v[0].buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      dslpid_one(c, (double*)v[1].buf + 3 * i, (double*)v[2].buf + 4 * i,
                 (double*)v[3].buf + 3 * i, (double*)v[4].buf + 3 * i, ((double*)v[5].buf)[i],
                 (double*)v[6].buf + 3 * i, (double*)v[7].buf + 3 * i, (double*)v[8].buf + 3 * i,
                 (double*)v[9].buf + i, (double*)v[10].buf + 4 * i);
    }
  }
  for (int k = 0; k < got; k++) PyBuffer_Release(&v[k]);
  if (got != 11) return NULL;
  Py_RETURN_NONE;
}

// ---- rigid-body snapshot, batched -------------------------------------------------
//
// For n free bodies: centre-of-mass position and velocity (world), rotation matrix (body to
// world, row-major), roll/pitch/yaw (R = Rz Ry Rx) and tilt (angle between body z and world
// z) from qpos (n x 7, position of the body origin and quaternion wxyz) and qvel (n x 6, world
// linear velocity of the origin, body angular velocity). One implementation for the single
// environment and for batches, so that both see the same numbers bit for bit.

static void kinematics_one(const double* q, const double* v, const double* com,
                           double* pos, double* vel, double* R, double* eul, double* tilt) {
  double nq = sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]);
  double qn[4] = {1, 0, 0, 0};
  if (nq > 0) { qn[0] = q[3] / nq; qn[1] = q[4] / nq; qn[2] = q[5] / nq; qn[3] = q[6] / nq; }
  quat2mat(qn, R);
  double arm[3] = {R[0] * com[0] + R[1] * com[1] + R[2] * com[2],
                   R[3] * com[0] + R[4] * com[1] + R[5] * com[2],
                   R[6] * com[0] + R[7] * com[1] + R[8] * com[2]};
  double w[3] = {R[0] * v[3] + R[1] * v[4] + R[2] * v[5],
                 R[3] * v[3] + R[4] * v[4] + R[5] * v[5],
                 R[6] * v[3] + R[7] * v[4] + R[8] * v[5]};
  pos[0] = q[0] + arm[0]; pos[1] = q[1] + arm[1]; pos[2] = q[2] + arm[2];
  vel[0] = v[0] + (w[1] * arm[2] - w[2] * arm[1]);
  vel[1] = v[1] + (w[2] * arm[0] - w[0] * arm[2]);
  vel[2] = v[2] + (w[0] * arm[1] - w[1] * arm[0]);
  eul[0] = atan2(R[7], R[8]);
  eul[1] = asin(clampd(-R[6], -1, 1));
  eul[2] = atan2(R[3], R[0]);
  *tilt = acos(clampd(R[8], -1, 1));
}

static PyObject* py_kinematics(PyObject* self, PyObject* args) {
  (void)self;
  PyObject* o[8];
  Py_ssize_t n;
  if (!PyArg_ParseTuple(args, "nOOOOOOOO", &n, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6],
                        &o[7]))
    return NULL;
  static const char* names[8] = {"qpos", "qvel", "com_body", "pos", "vel", "rot", "euler",
                                 "tilt"};
  const Py_ssize_t sizes[8] = {7 * n, 6 * n, 3, 3 * n, 3 * n, 9 * n, 3 * n, n};
  const int writable[8] = {0, 0, 0, 1, 1, 1, 1, 1};
  Py_buffer b[8];
  int got = 0;
  for (; got < 8; got++) {
    if (get_f64(o[got], &b[got], sizes[got], writable[got], names[got]) < 0) break;
  }
  if (got == 8) {
    const double* com = (const double*)b[2].buf;
    for (Py_ssize_t i = 0; i < n; i++) {
      kinematics_one((const double*)b[0].buf + 7 * i, (const double*)b[1].buf + 6 * i, com,
                     (double*)b[3].buf + 3 * i, (double*)b[4].buf + 3 * i,
                     (double*)b[5].buf + 9 * i, (double*)b[6].buf + 3 * i,
                     (double*)b[7].buf + i);
    }
  }
  for (int k = 0; k < got; k++) PyBuffer_Release(&b[k]);
  if (got != 8) return NULL;
  Py_RETURN_NONE;
}

// ---- per-step guards of suite.physics.Physics.step (one world) -------------------
// The single-environment step's bookkeeping around mj_step, in C: it ran as a dozen Python
// attribute reads per control step. The model and data come as the addresses of the
// mjModel / mjData that `MjModel._address` / `MjData._address` give (suite.physics only).

static int bad_warning_count(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
         d->warning[mjWARN_BADQACC].number;
}

static PyObject* py_bad_warnings(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long da;
  if (!PyArg_ParseTuple(args, "K", &da)) return NULL;
  return PyLong_FromLong(bad_warning_count((const mjData*)(uintptr_t)da));
}

// 0: fine; 1: MuJoCo flagged a bad position, velocity or acceleration since `before`;
// 2: qpos, qvel or act is not finite.
static PyObject* py_state_check(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long ma, da;
  int before;
  if (!PyArg_ParseTuple(args, "KKi", &ma, &da, &before)) return NULL;
  const mjModel* m = (const mjModel*)(uintptr_t)ma;
  const mjData* d = (const mjData*)(uintptr_t)da;
  if (bad_warning_count(d) != before) return PyLong_FromLong(1);
  double sum = 0.0;
  for (int i = 0; i < m->nq; i++) sum += d->qpos[i] * d->qpos[i];
  for (int i = 0; i < m->nv; i++) sum += d->qvel[i] * d->qvel[i];
  for (int i = 0; i < m->na; i++) sum += d->act[i] * d->act[i];
  return PyLong_FromLong(isfinite(sum) ? 0 : 2);
}

// Collision detection off for the next nstep substeps when no drone geom can reach the floor
// in that time (exact: there would be no contact to find), on otherwise:
// CoM height - floor - collision radius - |v| T - a_max T^2 / 2 > 1 cm (and |v| < 50 m/s).
static PyObject* py_contacts_for(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long ma, da;
  int nstep;
  double floor_z, radius, amax;
  if (!PyArg_ParseTuple(args, "KKiddd", &ma, &da, &nstep, &floor_z, &radius, &amax))
    return NULL;
  mjModel* m = (mjModel*)(uintptr_t)ma;
  const mjData* d = (const mjData*)(uintptr_t)da;
  const double T = nstep * m->opt.timestep;
  const double* v = d->qvel;
  const double speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double clearance = d->qpos[2] - floor_z - radius - speed * T - 0.5 * amax * T * T;
  if (clearance > 0.01 && speed < 50.0) {
    m->opt.disableflags |= mjDSBL_CONTACT;
  } else {
    m->opt.disableflags &= ~mjDSBL_CONTACT;
  }
  Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"dslpid_step", py_dslpid_step, METH_VARARGS,
     "dslpid_step(n, constants, pos, quat, vel, target, yaw, integral_pos, integral_att, "
     "last_rpy, has_last, out): one DSLPID control step for n controllers (float64 arrays; "
     "the integrators, last_rpy and has_last are updated in place, out receives rad/s)."},
    {"kinematics", py_kinematics, METH_VARARGS,
     "kinematics(n, qpos, qvel, com_body, pos, vel, rot, euler, tilt): rigid-body snapshot of "
     "n free bodies (float64 arrays; outputs written in place)."},
    {"bad_warnings", py_bad_warnings, METH_VARARGS,
     "bad_warnings(data_address): MuJoCo's bad qpos + qvel + qacc warning count."},
    {"state_check", py_state_check, METH_VARARGS,
     "state_check(model_address, data_address, before): 0 fine, 1 a new bad-state warning, "
     "2 a non-finite qpos, qvel or act."},
    {"contacts_for", py_contacts_for, METH_VARARGS,
     "contacts_for(model_address, data_address, nstep, floor_z, radius, max_accel): collision "
     "detection off for the next nstep substeps when the drone cannot reach the floor."},
    {NULL, NULL, 0, NULL},
};

// ---- Python module: importing it registers the plugin --------------------------

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_quadrotor",
    "Registers the crazyland.quadrotor MuJoCo engine plugin (C) on import and "
    "exports its plugin_state layout.",
    -1, module_methods,
};

PyMODINIT_FUNC PyInit__quadrotor(void) {
  PyObject* mod = PyModule_Create(&module_def);
  if (!mod) return NULL;
  int slot = register_plugin();
  if (slot < 0) {
    Py_DECREF(mod);
    PyErr_SetString(PyExc_RuntimeError, "could not register the crazyland.quadrotor plugin");
    return NULL;
  }
  PyModule_AddStringConstant(mod, "PLUGIN_NAME", "crazyland.quadrotor");
  PyModule_AddIntConstant(mod, "SLOT", slot);
  PyModule_AddIntConstant(mod, "QS_DRAG", QS_DRAG);
  PyModule_AddIntConstant(mod, "QS_WIND", QS_WIND);
  PyModule_AddIntConstant(mod, "QS_GROUND", QS_GROUND);
  PyModule_AddIntConstant(mod, "QS_POWER", QS_POWER);
  PyModule_AddIntConstant(mod, "QS_ENERGY", QS_ENERGY);
  PyModule_AddIntConstant(mod, "QS_STEADY", QS_STEADY);
  PyModule_AddIntConstant(mod, "QS_NVORTEX", QS_NVORTEX);
  PyModule_AddIntConstant(mod, "QS_VORTEX", QS_VORTEX);
  PyModule_AddIntConstant(mod, "QS_VORTEX_SIZE", QS_VORTEX_SIZE);
  PyModule_AddIntConstant(mod, "DSLPID_CONSTANTS", DC_SIZE);
  return mod;
}
