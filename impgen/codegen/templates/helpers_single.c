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
