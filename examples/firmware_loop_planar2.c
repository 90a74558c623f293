/* firmware_loop_planar2.c: what a firmware loop around the generated law looks like.
 *
 * A 1 kHz loop with absolute deadlines (clock_nanosleep, CLOCK_MONOTONIC) reads the
 * state of a simulated plant, calls planar2_impedance, and applies the torque with a
 * zero-order hold until the next tick. The plant is the arm's own dynamics from the
 * generated planar2_forward_dynamics, integrated by RK4 at 0.1 ms. Beside it, the target
 * behaviour M.dV/dt = K.(X0 - X) + B.(V0 - V) + F_int is integrated the same way, and at
 * the end the program prints the end-point error against it, the per-tick compute time
 * of the law (p50, p99, max) and the missed deadlines beside the law's time and the
 * scheduler's wake-up delays (deadlines.h).
 *
 * Scenario: start at rest at q = (0.3, 1.2) rad; at 0.1 s X0 steps by (+50, -30) mm;
 * from 0.5 s to 0.6 s the environment pushes the end-point with 10 N along -y.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "deadlines.h"
#include "planar2.h"

#define RATE_HZ 1000
#define TICKS 1500
#define SUBSTEPS 10 /* RK4 steps of the plant per tick */
#define N PLANAR2_N
#define M PLANAR2_M

/* target impedance of specs/planar2.yaml */
static const double M_KG = 1.5, B_NS = 20.0, K_NM = 400.0;

typedef struct {
  double x0[M], v0[M], f_int[M];
} command;

static void scenario(double t, const double *x_start, command *c) {
  int i;
  for (i = 0; i < M; ++i) {
    c->x0[i] = x_start[i];
    c->v0[i] = 0.0;
    c->f_int[i] = 0.0;
  }
  if (t >= 0.1) {
    c->x0[0] += 0.05;
    c->x0[1] -= 0.03;
  }
  if (t >= 0.5 && t < 0.6) c->f_int[1] = -10.0;
}

/* plant state derivative: s = (q, qd) */
static int plant_rate(const double *s, const double *tau, const double *f_int, double *ds) {
  memcpy(ds, s + N, N * sizeof(double));
  return planar2_forward_dynamics(s, s + N, tau, f_int, ds + N);
}

/* target state derivative: s = (x, v) */
static void target_rate(const double *s, const command *c, double *ds) {
  int i;
  for (i = 0; i < M; ++i) {
    ds[i] = s[M + i];
    ds[M + i] = (K_NM * (c->x0[i] - s[i]) + B_NS * (c->v0[i] - s[M + i]) + c->f_int[i]) / M_KG;
  }
}

static int rk4_plant(double *s, const double *tau, const double *f, double h) {
  double k1[2 * N], k2[2 * N], k3[2 * N], k4[2 * N], tmp[2 * N];
  int i, st = 0;
  st |= plant_rate(s, tau, f, k1);
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
  st |= plant_rate(tmp, tau, f, k2);
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
  st |= plant_rate(tmp, tau, f, k3);
  for (i = 0; i < 2 * N; ++i) tmp[i] = s[i] + h * k3[i];
  st |= plant_rate(tmp, tau, f, k4);
  for (i = 0; i < 2 * N; ++i) s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  return st;
}

static void rk4_target(double *s, const command *c, double h) {
  double k1[2 * M], k2[2 * M], k3[2 * M], k4[2 * M], tmp[2 * M];
  int i;
  target_rate(s, c, k1);
  for (i = 0; i < 2 * M; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
  target_rate(tmp, c, k2);
  for (i = 0; i < 2 * M; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
  target_rate(tmp, c, k3);
  for (i = 0; i < 2 * M; ++i) tmp[i] = s[i] + h * k3[i];
  target_rate(tmp, c, k4);
  for (i = 0; i < 2 * M; ++i) s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

int main(void) {
  static double compute_ns[TICKS], late_ns[TICKS], wake_ns[TICKS];
  double plant[2 * N] = {0.3, 1.2, 0.0, 0.0}, target[2 * M], x_start[M], x[M], v[M];
  double tau[N], err_max = 0.0, err_sq = 0.0;
  const double h = 1.0 / (RATE_HZ * SUBSTEPS);
  const long period_ns = 1000000000L / RATE_HZ;
  struct timespec next;
  command c;
  int k, j, status;

  planar2_endpoint(plant, plant + N, x_start, v);
  memcpy(target, x_start, sizeof x_start);
  memcpy(target + M, v, sizeof v);
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (k = 0; k < TICKS; ++k) {
    struct timespec t0, t1;
    double t = (double)k / RATE_HZ, e;
    scenario(t, x_start, &c);
    /* the controller: read the state, compute, apply (held until the next tick) */
    clock_gettime(CLOCK_MONOTONIC, &t0);
    status = planar2_impedance(plant, plant + N, c.x0, c.v0, c.f_int, tau);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    compute_ns[k] = deadline_ns_between(&t0, &t1);
    if (status != PLANAR2_OK) {
      fprintf(stderr, "tick %d: planar2_impedance returned %d\n", k, status);
      return 1;
    }
    /* the simulated world advances one period */
    for (j = 0; j < SUBSTEPS; ++j) {
      scenario(t + j * h, x_start, &c);
      if (rk4_plant(plant, tau, c.f_int, h) != PLANAR2_OK) {
        fprintf(stderr, "tick %d: plant diverged\n", k);
        return 1;
      }
      rk4_target(target, &c, h);
    }
    planar2_endpoint(plant, plant + N, x, v);
    e = hypot(x[0] - target[0], x[1] - target[1]);
    err_max = e > err_max ? e : err_max;
    err_sq += e * e;
    /* wait for the next absolute deadline */
    next.tv_nsec += period_ns;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      next.tv_sec += 1;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    late_ns[k] = deadline_ns_between(&next, &t1);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    wake_ns[k] = deadline_ns_between(&next, &t1);
  }
  qsort(compute_ns, TICKS, sizeof compute_ns[0], deadline_compare);
  printf("closed loop, %d ticks at %d Hz (plant: RK4 at %.1f us, law held per tick)\n", TICKS,
         RATE_HZ, 1e6 * h);
  printf("end-point error against the target impedance: max %.3f mm, RMS %.3f mm\n",
         1e3 * err_max, 1e3 * sqrt(err_sq / TICKS));
  printf("final end-point (%.4f, %.4f) m, target (%.4f, %.4f) m\n", x[0], x[1], target[0],
         target[1]);
  printf("law compute time per tick: p50 %.0f ns, p99 %.0f ns, max %.0f ns\n",
         compute_ns[TICKS / 2], compute_ns[(int)(0.99 * TICKS)], compute_ns[TICKS - 1]);
  report_deadlines(TICKS, period_ns, compute_ns, late_ns, wake_ns);
  return 0;
}
