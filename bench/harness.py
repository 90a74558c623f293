"""C timing harness for one generated function, written from Python (bench/run.py builds
and runs it).

Every harness reads the same binary file of random states (doubles, one record per state,
the function's inputs concatenated in manifest order), calls the function over all states
for many batches, and prints JSON: median and minimum ns per call over the batches.
"""

from pathlib import Path

TEMPLATE = r"""
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
%(include)s

#define NIN %(nin)d
#define REC %(rec)d
static const int sizes[NIN] = {%(sizes)s};

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}
static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}
int main(int argc, char **argv) {
  FILE *fh = fopen(argv[1], "rb");
  long states, b, s, batches = atol(argv[2]), reps = atol(argv[3]);
  double *data, *times, out[%(nout)d], sink = 0.0;
  const double *args[NIN];
  int i, status_sum = 0;
  if (!fh || argc < 4) return 2;
  fseek(fh, 0, SEEK_END);
  states = ftell(fh) / (long)(sizeof(double) * REC);
  rewind(fh);
  data = malloc(sizeof(double) * REC * (size_t)states);
  times = malloc(sizeof(double) * (size_t)batches);
  if (fread(data, sizeof(double) * REC, (size_t)states, fh) != (size_t)states) return 2;
  fclose(fh);
  for (b = -batches / 10; b < batches; ++b) {  /* the first tenth warms up */
    double t0 = now();
    long r;
    for (r = 0; r < reps; ++r) {
      for (s = 0; s < states; ++s) {
        const double *rec = data + s * REC;
        for (i = 0; i < NIN; ++i) { args[i] = rec; rec += sizes[i]; }
        status_sum += %(call)s;
        sink += out[0];
      }
    }
    if (b >= 0) times[b] = (now() - t0) / (double)(reps * states);
  }
  qsort(times, (size_t)batches, sizeof(double), cmp);
  printf("{\"median_ns\": %%.2f, \"min_ns\": %%.2f, \"states\": %%ld, \"status_sum\": %%d, \"sink\": %%g}\n",
         times[batches / 2], times[0], states, status_sum, sink);
  return 0;
}
"""


def write_harness(path, header, symbol, in_sizes, out_size, extra_decl=""):
    """Write a harness calling ``symbol(args[0], ..., out)``; returns the path."""
    args = ", ".join(f"args[{i}]" for i in range(len(in_sizes)))
    src = TEMPLATE % {
        "include": f'#include "{header}"\n{extra_decl}' if header else extra_decl,
        "nin": len(in_sizes), "rec": sum(in_sizes), "sizes": ", ".join(map(str, in_sizes)),
        "nout": max(out_size, 1), "call": f"{symbol}({args}, out)",
    }
    Path(path).write_text(src)
    return Path(path)
