/* Error in ulp of the single-precision math functions (impgen/codegen/templates/mathf.c,
 * rendered with prefix t into mathf_t.h) against the C library in double rounded to
 * float. Usage: mathf_ulp STEP GRID [NAME]: every STEP-th float bit pattern (all 2^32 for
 * STEP 1) plus special values and the floats around every boundary for the one-argument
 * functions, a GRID x GRID net of bit patterns (and the specials) for atan2. Prints one
 * line per function: name, max ulp, the input where it occurs, inputs tested, the number
 * of wrong special results (NaN, infinity, sign of zero, |sin| > 1) and the first one. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "mathf_t.h"

typedef struct {
  const char *name;
  double worst, wx, wy;
  unsigned long long count, bad;
  double bx, by;
} stat_t;

static float from_bits(uint32_t u) {
  float x;
  memcpy(&x, &u, sizeof x);
  return x;
}

/* |y - ref| in units of the last place of ref as a float (2^-149 below FLT_MIN). */
static double ulps(float y, double ref) {
  int e;
  if (ref == 0.0) return y == 0.0f ? 0.0 : HUGE_VAL;
  frexp(ref, &e);
  if (e < -125) e = -125;
  return fabs((double)y - ref) / ldexp(1.0, e - 24);
}

/* flags: 1 the result is bounded by 1, 2 the sign of a zero result is not kept. */
static void record(stat_t *st, float y, double ref, float x1, float x2, int flags) {
  float rf = (float)ref;
  double u = 0.0;
  int bad = 0;
  st->count++;
  if (isnan(ref) || isnan(y)) {
    bad = !(isnan(ref) && isnan(y));
  } else if (isinf(rf) || isinf(y)) {
    bad = y != rf;
  } else if (ref == 0.0 && y == 0.0f) {
    bad = !(flags & 2) && !signbit(ref) != !signbit(y);
  } else {
    u = ulps(y, ref);
  }
  if ((flags & 1) && !(fabsf(y) <= 1.0f) && !isnan(ref)) bad = 1;
  if (bad) {
    if (getenv("MATHF_VERBOSE") && st->bad < 20)
      printf("  %s(%a, %a) = %a, want %a\n", st->name, (double)x1, (double)x2, (double)y, ref);
    if (!st->bad) {
      st->bx = (double)x1;
      st->by = (double)x2;
    }
    st->bad++;
  } else if (u > st->worst) {
    st->worst = u;
    st->wx = (double)x1;
    st->wy = (double)x2;
  }
}

enum { SIN, COS, SIN_FAST, COS_FAST, TAN, ATAN, TANH, EXP, LOG, ATAN2, NSTAT };

static stat_t stats[NSTAT] = {
  {"sin", 0, 0, 0, 0, 0, 0, 0}, {"cos", 0, 0, 0, 0, 0, 0, 0},
  {"sin_fast", 0, 0, 0, 0, 0, 0, 0}, {"cos_fast", 0, 0, 0, 0, 0, 0, 0},
  {"tan", 0, 0, 0, 0, 0, 0, 0}, {"atan", 0, 0, 0, 0, 0, 0, 0}, {"tanh", 0, 0, 0, 0, 0, 0, 0},
  {"exp", 0, 0, 0, 0, 0, 0, 0}, {"log", 0, 0, 0, 0, 0, 0, 0}, {"atan2", 0, 0, 0, 0, 0, 0, 0}};

static const char *only;

static int want(const char *name) { return only == NULL || strcmp(only, name) == 0; }

static void one(float x) {
  float s, c;
  if (want("sincos")) {
    t_sincosf(x, &s, &c);
    record(&stats[SIN], s, sin((double)x), x, 0.0f, 3);
    record(&stats[COS], c, cos((double)x), x, 0.0f, 1);
    if (fabsf(x) <= T_SC_FAST) {
      record(&stats[SIN_FAST], s, sin((double)x), x, 0.0f, 3);
      record(&stats[COS_FAST], c, cos((double)x), x, 0.0f, 1);
    }
  }
  if (want("tan")) record(&stats[TAN], t_tanf(x), tan((double)x), x, 0.0f, 2);
  if (want("atan")) record(&stats[ATAN], t_atanf(x), atan((double)x), x, 0.0f, 0);
  if (want("tanh")) record(&stats[TANH], t_tanhf(x), tanh((double)x), x, 0.0f, 1);
  if (want("exp")) record(&stats[EXP], t_expf(x), exp((double)x), x, 0.0f, 0);
  if (want("log")) record(&stats[LOG], t_logf(x), log((double)x), x, 0.0f, 0);
}

static void two(float y, float x) {
  if (want("atan2")) record(&stats[ATAN2], t_atan2f(y, x), atan2((double)y, (double)x), y, x, 0);
}

/* Special values and the boundaries of the reductions and of the branches. */
static const float edges[] = {
  0.0f, FLT_MIN, FLT_MAX, 0x1p-149f, 1.0f, 0.5f, 2.0f, 1.41421356f, 0.70710678f,
  T_SC_FAST, 0.78539816f, 1.57079633f, 2.35619449f, 3.14159265f, 4.71238898f, 6.28318531f,
  100.530965f, 1000.0f, 12867.9635f, 16384.0f, 1e5f, 1e6f, 1e7f, 1.6e7f, 1e10f, 1e20f, 1e38f,
  0.41421356f, 2.41421356f, 0.54930614f, 9.0f, 9.1f, 88.7228391f, 88.0f, 89.0f, 87.3365448f,
  103.972076f, 104.0f, 0.34657359f, 0.17157288f};

/* the branch points of atan2: y/x = tan(pi/8), 1, tan(3pi/8) */
static const float ratios[] = {0.41421356f, 1.0f, 2.41421356f};

int main(int argc, char **argv) {
  unsigned long long step, grid, i, j, n;
  uint32_t u;
  size_t e;
  float nan = from_bits(0x7fc00000u), inf = from_bits(0x7f800000u);
  int sgn, d;
  if (argc < 3) return 2;
  step = strtoull(argv[1], NULL, 10);
  grid = strtoull(argv[2], NULL, 10);
  only = argc > 3 ? argv[3] : NULL;
  for (i = 0; i < (1ULL << 32); i += step) one(from_bits((uint32_t)i));
  for (e = 0; e < sizeof edges / sizeof edges[0]; ++e)
    for (sgn = 0; sgn < 2; ++sgn) {
      float x = sgn ? -edges[e] : edges[e];
      uint32_t b;
      memcpy(&b, &x, sizeof b);
      for (d = -4096; d <= 4096; ++d) one(from_bits(b + (uint32_t)d));
    }
  one(nan);
  one(inf);
  one(-inf);
  /* the multiples of pi/4 up to 2^15 and the floats next to them */
  for (n = 1; n < 41722; ++n) {
    float x = (float)((double)n * 0.78539816339744831);
    for (sgn = 0; sgn < 2; ++sgn) {
      uint32_t b;
      memcpy(&b, &x, sizeof b);
      for (d = -2; d <= 2; ++d) one(from_bits(b + (uint32_t)d) * (sgn ? -1.0f : 1.0f));
    }
  }
  if (want("atan2")) {
    for (i = 0; i < grid; ++i)
      for (j = 0; j < grid; ++j)
        two(from_bits((uint32_t)(i * (0x100000000ULL / grid) + i % 977)),
            from_bits((uint32_t)(j * (0x100000000ULL / grid) + j % 991)));
    for (e = 0; e < sizeof edges / sizeof edges[0]; ++e)
      for (u = 0; u < sizeof edges / sizeof edges[0]; ++u)
        for (sgn = 0; sgn < 4; ++sgn) {
          two(sgn & 1 ? -edges[e] : edges[e], sgn & 2 ? -edges[u] : edges[u]);
          two(sgn & 1 ? -inf : inf, sgn & 2 ? -edges[u] : edges[u]);
          two(sgn & 1 ? -edges[e] : edges[e], sgn & 2 ? -inf : inf);
        }
    for (sgn = 0; sgn < 4; ++sgn) two(sgn & 1 ? -inf : inf, sgn & 2 ? -inf : inf);
    two(nan, 1.0f);
    two(1.0f, nan);
    /* every float ratio near the region edges tan(pi/8), 1, tan(3pi/8) */
    for (e = 0; e < 3; ++e)
      for (d = -20000; d <= 20000; ++d) {
        float r = ratios[e];
        uint32_t b;
        memcpy(&b, &r, sizeof b);
        two(from_bits(b + (uint32_t)d), 1.0f);
        two(3.7f, 3.7f / from_bits(b + (uint32_t)d));
      }
  }
  for (e = 0; e < NSTAT; ++e)
    if (stats[e].count)
      printf("%s %.4f %.9g %.9g %llu %llu %.9g %.9g\n", stats[e].name, stats[e].worst,
             stats[e].wx, stats[e].wy, stats[e].count, stats[e].bad, stats[e].bx, stats[e].by);
  return 0;
}
