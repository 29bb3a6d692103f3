// One env step of many MuJoCo worlds, each with its own mjModel and mjData, on POSIX threads.
//
// The step of torchrl_abs.envs.worlds.ThreadWorlds in C: per world, ctrl <- its row, nstep x
// mj_step (in PD mode: nstep x {the torque PD law into ctrl; mj_step}), optionally mj_step1
// (dm_control) and mj_rnePostConstraint (Gymnasium's contact forces), the clock check that flags
// a diverged world, and the copy of the observed mjData fields into (B, size) rows. Worlds are
// handed out one at a time from an atomic counter, so a slow body does not hold up a whole chunk.
// Compiled at first use against the headers of the installed mujoco wheel and linked to its
// libmujoco (see _native.py); the caller releases the GIL (ctypes does) and joins every thread
// before it returns.

#include <math.h>
#include <pthread.h>
#include <string.h>

#include <mujoco/mujoco.h>

typedef struct {
  mjModel** models;          // per world
  mjData** datas;            // per world
  const long long* worlds;   // the n worlds to step
  int n;
  const mjtNum* ctrl;        // (B, nu), row w for world w
  int nu;
  int nstep;
  int step1;                 // run mj_step1 after the steps
  int post;                  // run mj_rnePostConstraint after the steps
  mjtNum* clock;             // (B,) expected clock, advanced here
  unsigned char* unstable;   // (B,) set where the clock did not advance (MuJoCo reset the world)
  int nfield;
  mjtNum** src;              // (B, nfield) pointers into each world's mjData
  mjtNum** dst;              // (nfield,) base of the (B, size[f]) output rows
  const int* size;           // (nfield,) elements per row
  // PD mode (pd_target != NULL): before every mj_step, for each PD joint i,
  //   ctrl[pd_act[i]] = (target[w, i] - qpos[pd_qadr[i]]) * kp[i] + (0.0 - qvel[pd_vadr[i]]) * kd[i],
  // clipped to [-effort[i], effort[i]] when pd_effort != NULL; ctrl above is then unused.
  const mjtNum* pd_target;   // (B, npd), row w for world w
  int npd;
  const int* pd_qadr;        // (npd,) qpos addresses
  const int* pd_vadr;        // (npd,) qvel addresses
  const int* pd_act;         // (npd,) actuator ids
  const mjtNum* pd_kp;       // (npd,)
  const mjtNum* pd_kd;       // (npd,)
  const mjtNum* pd_effort;   // (npd,) or NULL: no clip
  int next;                  // work counter
} tabs_job;

// The torque PD law of one world into its ctrl. The expression is numpy's, operation by operation
// (two products and a sum, each rounded: _native.py compiles with -ffp-contract=off, so no FMA);
// the clip is numpy's np.clip for a positive bound (NaN passes through).
static void pd_torque(const tabs_job* j, mjData* d, const mjtNum* target) {
  for (int i = 0; i < j->npd; i++) {
    mjtNum tau = (target[i] - d->qpos[j->pd_qadr[i]]) * j->pd_kp[i] +
                 (0.0 - d->qvel[j->pd_vadr[i]]) * j->pd_kd[i];
    if (j->pd_effort) {
      mjtNum e = j->pd_effort[i];
      if (tau < -e) {
        tau = -e;
      } else if (tau > e) {
        tau = e;
      }
    }
    d->ctrl[j->pd_act[i]] = tau;
  }
}

static void step_world(tabs_job* j, long long w) {
  mjModel* m = j->models[w];
  mjData* d = j->datas[w];
  mjtNum expected = j->clock[w] + j->nstep * m->opt.timestep;
  if (j->pd_target) {
    const mjtNum* target = j->pd_target + w * j->npd;
    for (int k = 0; k < j->nstep; k++) {
      pd_torque(j, d, target);
      mj_step(m, d);
    }
  } else {
    memcpy(d->ctrl, j->ctrl + w * j->nu, sizeof(mjtNum) * j->nu);
    for (int k = 0; k < j->nstep; k++) {
      mj_step(m, d);
    }
  }
  if (j->step1) {
    mj_step1(m, d);
  }
  if (j->post) {
    mj_rnePostConstraint(m, d);
  }
  j->clock[w] = expected;
  j->unstable[w] = fabs(d->time - expected) > 1e-6;
  for (int f = 0; f < j->nfield; f++) {
    memcpy(j->dst[f] + w * j->size[f], j->src[w * j->nfield + f], sizeof(mjtNum) * j->size[f]);
  }
}

static void* worker(void* arg) {
  tabs_job* j = (tabs_job*)arg;
  for (;;) {
    int i = __atomic_fetch_add(&j->next, 1, __ATOMIC_RELAXED);
    if (i >= j->n) {
      return NULL;
    }
    step_world(j, j->worlds[i]);
  }
}

// Step the job's worlds on nthread threads (the caller's included); returns the number of
// helper threads that could not be started (their share is done by the others).
int tabs_step(tabs_job* j, int nthread) {
  enum { kMaxThreads = 256 };
  pthread_t threads[kMaxThreads];
  int started = 0, failed = 0;
  j->next = 0;
  if (nthread > kMaxThreads) {
    nthread = kMaxThreads;
  }
  if (nthread > j->n) {
    nthread = j->n;
  }
  for (int t = 1; t < nthread; t++) {
    if (pthread_create(&threads[started], NULL, worker, j) == 0) {
      started++;
    } else {
      failed++;
    }
  }
  worker(j);
  for (int t = 0; t < started; t++) {
    pthread_join(threads[t], NULL);
  }
  return failed;
}

// The mujoco version of the headers this file was compiled with (checked against the library).
int tabs_header_version(void) { return mjVERSION_HEADER; }
