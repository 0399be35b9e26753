// A minimal C mj_step loop on a crazyland model, for comparison with `crazyland perf`.
//
//   .venv/bin/crazyland model --variant bare -o /tmp/cf2_bare.xml
//   sed -i '/<extension>/,/<\/extension>/d' /tmp/cf2_bare.xml    (no plugin instance is left)
//   MJ=.venv/lib/python3.11/site-packages/mujoco
//   cc -O2 -o /tmp/mj_step_loop leaderboard/studies/mj_step_loop.c -I$MJ/include
//      $MJ/libmujoco.so.* -Wl,-rpath,$MJ -lm
//   /tmp/mj_step_loop /tmp/cf2_bare.xml 200000
//
// The bare variant has no plugin: its rotor actuators are plain forces (N), held at the hover
// thrust m g / 4 each. Prints substeps/s in free flight (1 m up, reset every 1000 substeps, as
// perf's Python loop), resting on the floor (contacts every substep), and in free flight with
// collision detection and the sensors off, and in free flight with the disable flags the batched
// worlds run with in the air (suite.batched.batch: contacts, constraint solver, sensors, dampers
// and Euler's implicit damping off). Each figure is the median of 5 runs, the kinds interleaved,
// in substeps per wall-clock second and per CPU-second of the process. A C program installs no
// mjcb_time, so MuJoCo's profiler timers are off here, as in the batch's steps.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

static double now_s(clockid_t clock) {
  struct timespec t;
  clock_gettime(clock, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void reset(const mjModel* m, mjData* d, double z, double thrust) {
  mj_resetData(m, d);
  d->qpos[2] = z;
  for (int i = 0; i < m->nu; i++) d->ctrl[i] = thrust;
}

// substeps per wall-clock second; *cpu_rate gets substeps per CPU-second of the process
static double rate(mjModel* m, mjData* d, long steps, double z, double thrust, int flags,
                   double* cpu_rate) {
  int saved = m->opt.disableflags;
  m->opt.disableflags |= flags;
  reset(m, d, z, thrust);
  double t0 = now_s(CLOCK_MONOTONIC), c0 = now_s(CLOCK_PROCESS_CPUTIME_ID);
  for (long i = 0; i < steps; i++) {
    mj_step(m, d);
    if (i % 1000 == 999) reset(m, d, z, thrust);
  }
  *cpu_rate = steps / (now_s(CLOCK_PROCESS_CPUTIME_ID) - c0);
  double r = steps / (now_s(CLOCK_MONOTONIC) - t0);
  m->opt.disableflags = saved;
  return r;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s model.xml [steps]\n", argv[0]);
    return 2;
  }
  long steps = argc > 2 ? atol(argv[2]) : 200000;
  char err[1000] = "";
  mjModel* m = mj_loadXML(argv[1], NULL, err, sizeof(err));
  if (!m) {
    fprintf(stderr, "%s: %s\n", argv[1], err);
    return 2;
  }
  mjData* d = mj_makeData(m);
  double mass = 0.0;
  for (int b = 0; b < m->nbody; b++) mass += m->body_mass[b];
  double thrust = mass * -m->opt.gravity[2] / m->nu;
  // resting height: let the drone settle on the floor with the rotors off
  reset(m, d, 0.1, 0.0);
  for (int i = 0; i < 2000; i++) mj_step(m, d);
  double rest_z = d->qpos[2];
  const int quiet = mjDSBL_CONTACT | mjDSBL_SENSOR;
  const int batch = quiet | mjDSBL_CONSTRAINT | mjDSBL_DAMPER | mjDSBL_EULERDAMP;
  const char* names[4] = {"air", "ground", "air_no_contact_no_sensor", "air_batch_flags"};
  double wall[4][5], cpu[4][5];
  for (int k = 0; k < 5; k++) {
    wall[0][k] = rate(m, d, steps, 1.0, thrust, 0, &cpu[0][k]);
    wall[1][k] = rate(m, d, steps, rest_z, 0.0, 0, &cpu[1][k]);
    wall[2][k] = rate(m, d, steps, 1.0, thrust, quiet, &cpu[2][k]);
    wall[3][k] = rate(m, d, steps, 1.0, thrust, batch, &cpu[3][k]);
  }
  printf("{\"mujoco\": \"%s\", \"ngeom\": %d, \"steps_per_run\": %ld", mj_versionString(),
         (int)m->ngeom, steps);
  for (int i = 0; i < 4; i++) {
    qsort(wall[i], 5, sizeof(double), cmp);
    qsort(cpu[i], 5, sizeof(double), cmp);
    printf(", \"%s_steps_per_s\": %.0f, \"%s_steps_per_cpu_s\": %.0f", names[i], wall[i][2],
           names[i], cpu[i][2]);
  }
  printf("}\n");
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
