/* demo_planar2.c: call the generated planar2 impedance law in a fixed-rate loop.
 *
 * A scripted joint trajectory (q, qd) runs for 0.5 s at 1 kHz with absolute deadlines
 * (clock_nanosleep); a 10 N downward force pulse acts on the end-point from 0.2 s to
 * 0.3 s. Every 50 ticks it prints the torques; at the end, the missed deadlines beside
 * the law's own time per call and the scheduler's wake-up delays (deadlines.h). Then it
 * times the law over many calls and prints the median time per call. Build: see the
 * Makefile's `demo` target.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "deadlines.h"
#include "planar2.h"

#define RATE_HZ 1000
#define TICKS 500
#define TIMING_BATCHES 101
#define CALLS_PER_BATCH 20000

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}

static void script(double t, double *q, double *qd, double *f_int) {
  const double w = 2.0 * 3.14159265358979323846 * 2.0; /* 2 Hz */
  q[0] = 0.3 + 0.2 * sin(w * t);
  q[1] = 1.2 + 0.3 * sin(0.5 * w * t);
  qd[0] = 0.2 * w * cos(w * t);
  qd[1] = 0.15 * w * cos(0.5 * w * t);
  f_int[0] = 0.0;
  f_int[1] = (t >= 0.2 && t < 0.3) ? -10.0 : 0.0;
}

int main(void) {
  const double x0[PLANAR2_NX0] = {0.55, 0.45}; /* m, base frame */
  const double v0[PLANAR2_M] = {0.0, 0.0};
  double q[PLANAR2_N], qd[PLANAR2_N], f_int[PLANAR2_M], tau[PLANAR2_N];
  static double law_ns[TICKS], late_ns[TICKS], wake_ns[TICKS];
  double batches[TIMING_BATCHES], sink = 0.0;
  struct timespec next;
  int k, b, status;
  const long period_ns = 1000000000L / RATE_HZ;

  printf("planar2 impedance law (eq. 15) at %d Hz, %d ticks\n", RATE_HZ, TICKS);
  printf("%8s %9s %9s %8s %10s %10s %6s\n", "t [s]", "q1 [rad]", "q2 [rad]", "fy [N]",
         "tau1[N*m]", "tau2[N*m]", "status");
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (k = 0; k < TICKS; ++k) {
    double t = (double)k / RATE_HZ;
    struct timespec t0, t1;
    script(t, q, qd, f_int);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    status = planar2_impedance(q, qd, x0, v0, f_int, tau);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    law_ns[k] = deadline_ns_between(&t0, &t1);
    if (status != PLANAR2_OK) {
      fprintf(stderr, "tick %d: status %d\n", k, status);
      return 1;
    }
    if (k % 50 == 0)
      printf("%8.3f %9.4f %9.4f %8.2f %10.4f %10.4f %6d\n", t, q[0], q[1], f_int[1], tau[0],
             tau[1], status);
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
  report_deadlines(TICKS, period_ns, law_ns, late_ns, wake_ns);

  for (b = 0; b < TIMING_BATCHES; ++b) {
    double start = now_ns();
    for (k = 0; k < CALLS_PER_BATCH; ++k) {
      q[0] = 0.3 + 1e-6 * k;
      planar2_impedance(q, qd, x0, v0, f_int, tau);
      sink += tau[0];
    }
    batches[b] = (now_ns() - start) / CALLS_PER_BATCH;
  }
  qsort(batches, TIMING_BATCHES, sizeof batches[0], deadline_compare);
  printf("time per planar2_impedance call: median %.1f ns, min %.1f ns "
         "(%d batches of %d calls)\n", batches[TIMING_BATCHES / 2], batches[0],
         TIMING_BATCHES, CALLS_PER_BATCH);
  return sink == 12345.678 ? 2 : 0; /* keeps the timed calls from being optimised away */
}
