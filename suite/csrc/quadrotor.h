// Shared declarations of the C sources of the extension module suite._quadrotor:
//
//   quadrotor.c  the crazyland.quadrotor MuJoCo engine plugin: rotor thrust and yaw torque,
//                motor lag, battery sag, rotor drag, wind and ground effect in every physics
//                substep;
//   firmware.c   the drone's inner loop in C: the DSLPID controller, batched;
//   module.c     the CPython module: argument checking, the batched rigid-body snapshot,
//                the per-step guards of suite.physics.Physics.step, and the module's
//                constants (importing it registers the plugin).
//
// The plugin_state layout and the DSLPID constants layout are exported to Python as module
// constants (see PyInit__quadrotor in module.c).

#ifndef CRAZYLAND_QUADROTOR_H_
#define CRAZYLAND_QUADROTOR_H_

#include <stddef.h>

// Functions shared between the C files but not exported from the extension's shared object.
#define CRAZYLAND_INTERNAL __attribute__((visibility("hidden")))

// ---- the engine plugin (quadrotor.c) ------------------------------------------------

// plugin_state layout (per instance)
enum {
  QS_DRAG = 0,      // 3: drag force applied in the last substep, world frame, N
  QS_WIND = 3,      // 3: wind velocity at the centre of mass, world frame, m/s
  QS_GROUND = 6,    // 3: total ground-effect force in the last substep, world, N
  QS_POWER = 9,     // 1: rotor shaft power sum_i km_i omega_i^3 in the last substep, W
  QS_ENERGY = 10,   // 1: integral of QS_POWER over time since reset, J
  QS_STEADY = 11,   // 3: steady wind, world frame, m/s (input; reset from config)
  QS_NVORTEX = 14,  // 1: number of active vortices (input)
  QS_VBAT = 15,     // 1: battery voltage under load in the last substep, V (0 without battery)
  QS_VORTEX = 16,   // 8 per vortex (input): c0x c0y c0z (m) ux uy uz (m/s) r (m) a (1/s)
  QS_VORTEX_SIZE = 8,
};

// Registers the crazyland.quadrotor plugin with MuJoCo once; returns its slot, or -1.
CRAZYLAND_INTERNAL int quadrotor_register_plugin(void);

// ---- the firmware (firmware.c) -------------------------------------------------------

// DSLPID constants, packed by DSLPIDControl._packed_constants() in the order of these indices.
enum {
  DC_KPF = 0, DC_KIF = 3, DC_KDF = 6, DC_KPT = 9, DC_KIT = 12, DC_KDT = 15,
  DC_ILIMP = 18, DC_ILIMA = 21, DC_TLIM = 24, DC_SCALE = 25, DC_CONST = 26,
  DC_PWMMIN = 27, DC_PWMMAX = 28, DC_MIXER = 29, DC_WEIGHT = 41, DC_KF = 42, DC_DT = 43,
  DC_SIZE = 44,
};

// One DSLPID control step for n controllers (the same equations as suite/dslpid.py).
// Per controller i: pos, vel, target, integral_pos, integral_att, last_rpy hold 3 values at
// 3 i, quat (wxyz) and out (rotor speeds, rad/s) 4 values at 4 i, yaw (rad) and has_last one
// value at i. The integrators, last_rpy and has_last are updated in place.
CRAZYLAND_INTERNAL void firmware_dslpid_step(ptrdiff_t n, const double* constants,
                                             const double* pos, const double* quat,
                                             const double* vel, const double* target,
                                             const double* yaw, double* integral_pos,
                                             double* integral_att, double* last_rpy,
                                             double* has_last, double* out);

// One world's firmware state, the float64 array that suite.landing.Landing hands to
// suite._quadrotor.control_step, in the order of these indices: the DSLPID set-point (m, world)
// and yaw set-point (rad), the motor cut-off flag (1: cut for good), the rest height of the
// centre of mass (m), the cut-off height (m) and squared speed (m^2/s^2), the number of
// inner-loop ticks of the last fused step that read the truth, and that truth (the last such
// tick's, in the field order of suite.physics.Kinematics: position 3, velocity 3, quaternion
// 4, rotation 9 row-major, euler 3, angular velocity 3, tilt 1).
enum {
  FW_SETPOINT = 0, FW_YAW = 3, FW_CUT = 4, FW_REST = 5, FW_CUTOFF_H = 6, FW_CUTOFF_V2 = 7,
  FW_TICKS = 8, FW_TRUTH = 9, FW_TRUTH_SIZE = 26, FW_SIZE = 35,
};

// One inner-loop tick of one world's firmware from its belief (position, wxyz quaternion,
// velocity): the motor cut-off (below the cut-off height above the rest height and slower than
// the cut-off speed: cut for good), then, unless cut, one DSLPID step (batch of one) to the
// set-point. Writes the four rotor commands (rad/s; zeros when cut) to ctrl.
CRAZYLAND_INTERNAL void firmware_tick(const double* constants, double* fw, const double* pos,
                                      const double* quat, const double* vel,
                                      double* integral_pos, double* integral_att,
                                      double* last_rpy, double* has_last, double* out,
                                      double* ctrl);

// ---- helpers shared by firmware.c and module.c ------------------------------------------

static inline double clampd(double x, double lo, double hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

// Rotation matrix (body to world, row-major) of the unit quaternion q (wxyz).
static inline void quat2mat(const double* q, double* R) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}

#endif  // CRAZYLAND_QUADROTOR_H_
