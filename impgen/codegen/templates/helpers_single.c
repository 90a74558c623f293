//@ finite
/* 1 when every x[i] is finite. A float is infinite or NaN exactly when its 8
 * exponent bits are all ones; adding 1 to that field then carries into the top
 * bit. Integer operations only (no floating-point exception is raised), no
 * branch, two independent chains. */
static int ${P}_finite(const float *x, int n) {
  const uint32_t e = 0x7f800000UL, one = 0x00800000UL;
  uint32_t b0 = 0, b1 = 0;
  int i;
  for (i = 0; i + 1 < n; i += 2) {
    b0 |= (${P}_fbits(x[i]) & e) + one;
    b1 |= (${P}_fbits(x[i + 1]) & e) + one;
  }
  if (i < n) b0 |= (${P}_fbits(x[i]) & e) + one;
  return !((b0 | b1) >> 31);
}

static void ${P}_zero(float *x, int n) {
  int i;
  for (i = 0; i < n; ++i) x[i] = 0.f;
}

//@ sqrtf
/* sqrt and |x| as one FPU instruction each: compiler builtins, which with
 * -fno-math-errno (set by the .mk fragment) never call the C library. */
#if defined(__GNUC__) || defined(__clang__)
static inline float ${P}_sqrtf(float x) { return __builtin_sqrtf(x); }
#else
static inline float ${P}_sqrtf(float x) { return sqrtf(x); }
#endif

//@ fabsf
#if defined(__GNUC__) || defined(__clang__)
static inline float ${P}_fabsf(float x) { return __builtin_fabsf(x); }
#else
static inline float ${P}_fabsf(float x) { return fabsf(x); }
#endif

//@ copysignf
/* |a| with the sign of b, on the bits. */
static inline float ${P}_copysignf(float a, float b) {
  return ${P}_bitsf((${P}_fbits(a) & 0x7fffffffUL) | (${P}_fbits(b) & 0x80000000UL));
}

//@ fminf
/* min and max as comparisons: the inputs are finite wherever the result is used. */
static inline float ${P}_fminf(float a, float b) { return a < b ? a : b; }

//@ fmaxf
static inline float ${P}_fmaxf(float a, float b) { return a > b ? a : b; }
