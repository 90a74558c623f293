/* deadlines.h: the example loops' account of their deadlines, for people reading it on a
 * desktop.
 *
 * A tick's deadline is the moment the next tick is due (one period after its own start):
 * a tick whose work ends later has missed it. On a desktop or a shared machine, Linux runs
 * other programs between the ticks and wakes the loop late now and then; those misses are
 * the scheduler's, not the law's: the report puts the law's own time per call, the tick's
 * work and the scheduler's wake-up delays side by side, all measured in this run.
 */
#ifndef IMPGEN_EXAMPLES_DEADLINES_H
#define IMPGEN_EXAMPLES_DEADLINES_H

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* Nanoseconds from a to b. */
static double deadline_ns_between(const struct timespec *a, const struct timespec *b) {
  return 1e9 * (double)(b->tv_sec - a->tv_sec) + (double)(b->tv_nsec - a->tv_nsec);
}

static int deadline_compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Print the account. law_ns[k]: the law's time in tick k; late_ns[k]: when tick k's work
 * ended, relative to its deadline (> 0: missed); wake_ns[k]: how long after its due time
 * tick k + 1 was woken. Sorts the three arrays in place. */
static void report_deadlines(int ticks, long period_ns, double *law_ns, double *late_ns,
                             double *wake_ns) {
  int k, missed = 0, law_over = 0;
  for (k = 0; k < ticks; ++k) {
    missed += late_ns[k] > 0;
    law_over += law_ns[k] > 0.1 * (double)period_ns;
  }
  qsort(law_ns, (size_t)ticks, sizeof law_ns[0], deadline_compare);
  qsort(late_ns, (size_t)ticks, sizeof late_ns[0], deadline_compare);
  qsort(wake_ns, (size_t)ticks, sizeof wake_ns[0], deadline_compare);
  printf("deadlines (each tick's work must end before the next tick is due, every %.0f us): "
         "%d of %d missed", 1e-3 * (double)period_ns, missed, ticks);
  if (missed > 0) printf(", the worst by %.0f us", 1e-3 * late_ns[ticks - 1]);
  printf("\n  the law's own time per call: median %.0f ns, max %.0f ns (%.2f %% of a period)\n",
         law_ns[ticks / 2], law_ns[ticks - 1], 100.0 * law_ns[ticks - 1] / (double)period_ns);
  printf("  the scheduler woke the loop after its due time by: median %.0f us, max %.0f us\n",
         1e-3 * wake_ns[ticks / 2], 1e-3 * wake_ns[ticks - 1]);
  if (missed > 0 && law_over == 0)
    printf("  so the misses are the operating system running other work (a shared desktop), "
           "not the law's cost;\n  a real-time kernel or a bare-metal loop does not have "
           "them\n");
  else if (law_over > 0)
    printf("  the law took more than a tenth of the period on %d ticks\n", law_over);
}

#endif
