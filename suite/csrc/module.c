// The CPython extension module suite._quadrotor: importing it registers the
// crazyland.quadrotor MuJoCo engine plugin (quadrotor.c) and exports the plugin_state and
// DSLPID constants layouts (quadrotor.h). Its functions check their float64 buffers and call
// the firmware (firmware.c), take the batched rigid-body snapshot, and run the per-step guards
// of suite.physics.Physics.step.

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "quadrotor.h"

// ---- DSLPID inner loop (control rate), batched: argument checking ------------------

// Acquire a writable (or read-only) C-contiguous float64 buffer of exactly `n` doubles.
// `func` names the calling function in the error messages.
static int get_f64_in(const char* func, PyObject* obj, Py_buffer* view, Py_ssize_t n,
                      int writable, const char* name) {
  int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(obj, view, flags) < 0) {
    PyErr_Format(PyExc_TypeError, "%s: '%s' must be a C-contiguous%s float64 array", func,
                 name, writable ? " writable" : "");
    return -1;
  }
  if (!view->format || strcmp(view->format, "d") || view->len != n * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "%s: '%s' must hold %zd float64 values", func, name, n);
    PyBuffer_Release(view);
    return -1;
  }
  return 0;
}

static int get_f64(PyObject* obj, Py_buffer* view, Py_ssize_t n, int writable, const char* name) {
  return get_f64_in("dslpid_step", obj, view, n, writable, name);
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
    firmware_dslpid_step(n, c, (const double*)v[1].buf, (const double*)v[2].buf,
                         (const double*)v[3].buf, (const double*)v[4].buf,
                         (const double*)v[5].buf, (double*)v[6].buf, (double*)v[7].buf,
                         (double*)v[8].buf, (double*)v[9].buf, (double*)v[10].buf);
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
    if (get_f64_in("kinematics", o[got], &b[got], sizes[got], writable[got], names[got]) < 0) break;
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
// The single-environment step's bookkeeping around mj_step, in C. The model and data come as
// the addresses of the mjModel / mjData that `MjModel._address` / `MjData._address` give
// (suite.physics only).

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

// Collision detection off for the next nstep substeps when no drone geom can reach the floor
// in that time (exact: there would be no contact to find), on otherwise:
// CoM height - floor - collision radius - |v| T - a_max T^2 / 2 > CONTACT_MARGIN_M (and
// |v| < CONTACT_MAX_SPEED_M_S). The batched worlds apply the same rule with these constants.
#define CONTACT_MARGIN_M 0.01
#define CONTACT_MAX_SPEED_M_S 50.0
static void set_contacts(mjModel* m, const mjData* d, int nstep, double floor_z, double radius,
                         double amax) {
  const double T = nstep * m->opt.timestep;
  const double* v = d->qvel;
  const double speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double clearance = d->qpos[2] - floor_z - radius - speed * T - 0.5 * amax * T * T;
  if (clearance > CONTACT_MARGIN_M && speed < CONTACT_MAX_SPEED_M_S) {
    m->opt.disableflags |= mjDSBL_CONTACT;
  } else {
    m->opt.disableflags &= ~mjDSBL_CONTACT;
  }
}

static PyObject* py_contacts_for(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long ma, da;
  int nstep;
  double floor_z, radius, amax;
  if (!PyArg_ParseTuple(args, "KKiddd", &ma, &da, &nstep, &floor_z, &radius, &amax))
    return NULL;
  set_contacts((mjModel*)(uintptr_t)ma, (const mjData*)(uintptr_t)da, nstep, floor_z, radius,
               amax);
  Py_RETURN_NONE;
}

// 0: fine; 1: MuJoCo flagged a bad position, velocity or acceleration since `before`;
// 2: qpos, qvel or act is not finite.
static int state_code(const mjModel* m, const mjData* d, int before) {
  if (bad_warning_count(d) != before) return 1;
  double sum = 0.0;
  for (int i = 0; i < m->nq; i++) sum += d->qpos[i] * d->qpos[i];
  for (int i = 0; i < m->nv; i++) sum += d->qvel[i] * d->qvel[i];
  for (int i = 0; i < m->na; i++) sum += d->act[i] * d->act[i];
  return isfinite(sum) ? 0 : 2;
}

// The end of a step: the state code and, on 0, the integration state saved into `saved`
// (mj_stateSize doubles).
static int end_step(const mjModel* m, mjData* d, int before, double* saved) {
  int code = state_code(m, d, before);
  if (code == 0) mj_getState(m, d, saved, mjSTATE_INTEGRATION);
  return code;
}

// The state that suite.physics.Physics restores on divergence: mj_getState's
// mjSTATE_INTEGRATION, into a float64 buffer of exactly mj_stateSize doubles.
static int get_state_buffer(const mjModel* m, PyObject* obj, Py_buffer* view) {
  return get_f64_in("step_end", obj, view, mj_stateSize(m, mjSTATE_INTEGRATION), 1, "saved");
}

// Guards after a step: the state code, and on 0 the integration state saved into `saved`.
static PyObject* py_step_end(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long ma, da;
  int before;
  PyObject* saved_obj;
  if (!PyArg_ParseTuple(args, "KKiO", &ma, &da, &before, &saved_obj)) return NULL;
  const mjModel* m = (const mjModel*)(uintptr_t)ma;
  mjData* d = (mjData*)(uintptr_t)da;
  Py_buffer saved;
  if (get_state_buffer(m, saved_obj, &saved) < 0) return NULL;
  int code = end_step(m, d, before, (double*)saved.buf);
  PyBuffer_Release(&saved);
  return PyLong_FromLong(code);
}

// ---- the fused control step of one world -------------------------------------------
// suite.physics.Physics.step with the landing task's firmware as its inner loop, in one call:
// the guards of the step, then every `period` substeps one firmware tick (the first from the
// belief passed in, the later ones from the truth: the perfect estimator) and mj_step with
// MuJoCo's profiler clock off (as in suite.mjtimers.OFF), then the state check and, on a fine
// state, the saved integration state. The truth of the last
// tick that read it goes to the firmware state (FW_TRUTH), their number to FW_TICKS.

static void truth_snapshot(const mjData* d, const double* com, double* t) {
  kinematics_one(d->qpos, d->qvel, com, t, t + 3, t + 10, t + 19, t + 25);
  memcpy(t + 6, d->qpos + 3, 4 * sizeof(double));
  memcpy(t + 22, d->qvel + 3, 3 * sizeof(double));
}

static PyObject* py_snapshot(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long da;
  PyObject *com_obj, *out_obj;
  if (!PyArg_ParseTuple(args, "KOO", &da, &com_obj, &out_obj)) return NULL;
  Py_buffer com, out;
  if (get_f64_in("snapshot", com_obj, &com, 3, 0, "com_body") < 0) return NULL;
  if (get_f64_in("snapshot", out_obj, &out, FW_TRUTH_SIZE, 1, "out") < 0) {
    PyBuffer_Release(&com);
    return NULL;
  }
  truth_snapshot((const mjData*)(uintptr_t)da, (const double*)com.buf, (double*)out.buf);
  PyBuffer_Release(&out);
  PyBuffer_Release(&com);
  Py_RETURN_NONE;
}

// ---- MuJoCo's profiler clock off (suite.mjtimers.OFF) ------------------------------
// One process-wide count of the blocks in which mjcb_time is cleared: the first to enter saves
// and clears it, the last to leave puts it back. The functions run under the GIL, so the
// count needs no lock of its own.

static int timers_depth = 0;
static mjfTime timers_saved = NULL;

static void timers_off(void) {
  if (timers_depth++ == 0) {
    timers_saved = mjcb_time;
    mjcb_time = NULL;
  }
}

static void timers_on(void) {
  if (timers_depth > 0 && --timers_depth == 0) {
    mjcb_time = timers_saved;
    timers_saved = NULL;
  }
}

static PyObject* py_timers_off(PyObject* self, PyObject* args) {
  (void)self;
  (void)args;
  timers_off();
  Py_RETURN_NONE;
}

static PyObject* py_timers_on(PyObject* self, PyObject* args) {
  (void)self;
  (void)args;
  timers_on();
  Py_RETURN_NONE;
}

#define CS_NBUF 12
static PyObject* py_control_step(PyObject* self, PyObject* args) {
  (void)self;
  unsigned long long ma, da;
  int nstep, period, skip;
  Py_ssize_t ctrl_adr;
  double floor_z, radius, amax;
  PyObject* o[CS_NBUF];
  if (!PyArg_ParseTuple(args, "KKiipdddnOOOOOOOOOOOO", &ma, &da, &nstep, &period, &skip,
                        &floor_z, &radius, &amax, &ctrl_adr, &o[0], &o[1], &o[2], &o[3],
                        &o[4], &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11]))
    return NULL;
  mjModel* m = (mjModel*)(uintptr_t)ma;
  mjData* d = (mjData*)(uintptr_t)da;
  if (period < 1 || nstep < 0 || ctrl_adr < 0 || ctrl_adr + 4 > m->nu || m->nq < 7 ||
      m->nv < 6) {
    PyErr_SetString(PyExc_ValueError,
                    "control_step: needs period >= 1, nstep >= 0, four controls from ctrl_adr "
                    "and a free joint first");
    return NULL;
  }
  static const char* names[CS_NBUF] = {"com_body", "saved", "firmware", "constants",
                                       "integral_pos", "integral_att", "last_rpy", "has_last",
                                       "out", "belief_pos", "belief_quat", "belief_vel"};
  const Py_ssize_t sizes[CS_NBUF] = {3, mj_stateSize(m, mjSTATE_INTEGRATION), FW_SIZE, DC_SIZE,
                                     3, 3, 3, 1, 4, 3, 4, 3};
  const int writable[CS_NBUF] = {0, 1, 1, 0, 1, 1, 1, 1, 1, 0, 0, 0};
  Py_buffer b[CS_NBUF];
  int got = 0;
  for (; got < CS_NBUF; got++) {
    if (get_f64_in("control_step", o[got], &b[got], sizes[got], writable[got], names[got]) < 0)
      break;
  }
  int code = -1;
  if (got == CS_NBUF) {
    const double* com = (const double*)b[0].buf;
    double* fw = (double*)b[2].buf;
    const double* c = (const double*)b[3].buf;
    double *ip = (double*)b[4].buf, *ia = (double*)b[5].buf, *last = (double*)b[6].buf;
    double *has = (double*)b[7].buf, *out = (double*)b[8].buf;
    const int before = bad_warning_count(d);
    if (skip) set_contacts(m, d, nstep, floor_z, radius, amax);
    fw[FW_TICKS] = 0;
    timers_off();
    Py_BEGIN_ALLOW_THREADS
    for (int i = 0; i < nstep; i += period) {
      const double *p = (const double*)b[9].buf, *q = (const double*)b[10].buf,
                   *v = (const double*)b[11].buf;
      if (i > 0) {
        double* t = fw + FW_TRUTH;
        truth_snapshot(d, com, t);
        fw[FW_TICKS] += 1;
        p = t;
        q = t + 6;
        v = t + 3;
      }
      firmware_tick(c, fw, p, q, v, ip, ia, last, has, out, d->ctrl + ctrl_adr);
      const int k = period < nstep - i ? period : nstep - i;
      for (int j = 0; j < k; j++) mj_step(m, d);
    }
    Py_END_ALLOW_THREADS
    timers_on();
    code = end_step(m, d, before, (double*)b[1].buf);
  }
  for (int k = 0; k < got; k++) PyBuffer_Release(&b[k]);
  if (code < 0) return NULL;
  return PyLong_FromLong(code);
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
    {"contacts_for", py_contacts_for, METH_VARARGS,
     "contacts_for(model_address, data_address, nstep, floor_z, radius, max_accel): collision "
     "detection off for the next nstep substeps when the drone cannot reach the floor."},
    {"timers_off", py_timers_off, METH_NOARGS,
     "timers_off(): enter a block without MuJoCo's profiler clock (mjcb_time saved and "
     "cleared by the first block)."},
    {"timers_on", py_timers_on, METH_NOARGS,
     "timers_on(): leave such a block (the last one puts mjcb_time back)."},
    {"snapshot", py_snapshot, METH_VARARGS,
     "snapshot(data_address, com_body, out): the rigid-body snapshot of the free body whose "
     "joint comes first (kinematics' numbers, then the quaternion qpos[3:7] and the angular "
     "velocity qvel[3:6]) into out, FW_TRUTH_SIZE float64 values in suite.physics.Kinematics' "
     "field order."},
    {"step_end", py_step_end, METH_VARARGS,
     "step_end(model_address, data_address, before, saved): 0 fine, 1 a new bad-state "
     "warning since the count before, 2 a non-finite qpos, qvel or act; on 0 the "
     "integration state (mj_getState, mjSTATE_INTEGRATION) saved into the float64 array saved."},
    {"control_step", py_control_step, METH_VARARGS,
     "control_step(model_address, data_address, nstep, period, skip_contacts, floor_z, radius, "
     "max_accel, ctrl_adr, com_body, saved, firmware, constants, integral_pos, integral_att, "
     "last_rpy, has_last, out, belief_pos, belief_quat, belief_vel): one world's control step "
     "with the firmware's inner loop in C (suite.physics.Physics.step); returns "
     "step_end's code. A MuJoCo error inside it (mju_error) reaches MuJoCo's own handler, "
     "which ends the process: the Python bindings' FatalError is not raised here."},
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
  int slot = quadrotor_register_plugin();
  if (slot < 0) {
    Py_DECREF(mod);
    PyErr_SetString(PyExc_RuntimeError, "could not register the crazyland.quadrotor plugin");
    return NULL;
  }
  PyModule_AddStringConstant(mod, "PLUGIN_NAME", "crazyland.quadrotor");
  PyModule_AddIntConstant(mod, "SLOT", slot);
  PyModule_AddObject(mod, "CONTACT_MARGIN_M", PyFloat_FromDouble(CONTACT_MARGIN_M));
  PyModule_AddObject(mod, "CONTACT_MAX_SPEED_M_S", PyFloat_FromDouble(CONTACT_MAX_SPEED_M_S));
  PyModule_AddIntConstant(mod, "QS_DRAG", QS_DRAG);
  PyModule_AddIntConstant(mod, "QS_WIND", QS_WIND);
  PyModule_AddIntConstant(mod, "QS_GROUND", QS_GROUND);
  PyModule_AddIntConstant(mod, "QS_POWER", QS_POWER);
  PyModule_AddIntConstant(mod, "QS_ENERGY", QS_ENERGY);
  PyModule_AddIntConstant(mod, "QS_STEADY", QS_STEADY);
  PyModule_AddIntConstant(mod, "QS_NVORTEX", QS_NVORTEX);
  PyModule_AddIntConstant(mod, "QS_VBAT", QS_VBAT);
  PyModule_AddIntConstant(mod, "QS_VORTEX", QS_VORTEX);
  PyModule_AddIntConstant(mod, "QS_VORTEX_SIZE", QS_VORTEX_SIZE);
  PyModule_AddIntConstant(mod, "DSLPID_CONSTANTS", DC_SIZE);
  PyModule_AddIntConstant(mod, "FW_SETPOINT", FW_SETPOINT);
  PyModule_AddIntConstant(mod, "FW_YAW", FW_YAW);
  PyModule_AddIntConstant(mod, "FW_CUT", FW_CUT);
  PyModule_AddIntConstant(mod, "FW_REST", FW_REST);
  PyModule_AddIntConstant(mod, "FW_CUTOFF_H", FW_CUTOFF_H);
  PyModule_AddIntConstant(mod, "FW_CUTOFF_V2", FW_CUTOFF_V2);
  PyModule_AddIntConstant(mod, "FW_TICKS", FW_TICKS);
  PyModule_AddIntConstant(mod, "FW_TRUTH", FW_TRUTH);
  PyModule_AddIntConstant(mod, "FW_TRUTH_SIZE", FW_TRUTH_SIZE);
  PyModule_AddIntConstant(mod, "FW_SIZE", FW_SIZE);
  return mod;
}
