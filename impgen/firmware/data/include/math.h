/* math.h for impgen.firmware's freestanding builds: declarations only.
 *
 * A freestanding target has no C library, so zig's clang has no <math.h> for it. This
 * one declares what C99 code such as impgen's generated C may call; whether a call links
 * is decided at link time (impgen.firmware.toolchain refuses every libm symbol unless
 * the build allows libm).
 *
 * zig compiles for a freestanding target with -ffreestanding, which stops clang from
 * knowing these functions; the macros at the end give it back the ones an FPU may do in
 * one instruction, as a hosted compiler does: with -fno-math-errno, fabs and copysign
 * become instructions, and sqrt (fmin, fmax, fma, ... on an FPv5 core) too where the FPU
 * has the precision; elsewhere they stay calls, and so count as libm calls. */
#ifndef IMPGEN_FIRMWARE_MATH_H
#define IMPGEN_FIRMWARE_MATH_H

#define HUGE_VAL __builtin_huge_val()
#define HUGE_VALF __builtin_huge_valf()
#define INFINITY __builtin_inff()
#define NAN __builtin_nanf("")
#define isfinite(x) __builtin_isfinite(x)
#define isinf(x) __builtin_isinf(x)
#define isnan(x) __builtin_isnan(x)
#define signbit(x) __builtin_signbit(x)

#define IMPGEN_MATH1(name) double name(double); float name##f(float);
#define IMPGEN_MATH2(name) double name(double, double); float name##f(float, float);
IMPGEN_MATH1(sin) IMPGEN_MATH1(cos) IMPGEN_MATH1(tan)
IMPGEN_MATH1(asin) IMPGEN_MATH1(acos) IMPGEN_MATH1(atan) IMPGEN_MATH2(atan2)
IMPGEN_MATH1(sinh) IMPGEN_MATH1(cosh) IMPGEN_MATH1(tanh)
IMPGEN_MATH1(exp) IMPGEN_MATH1(log) IMPGEN_MATH1(log10) IMPGEN_MATH1(log2)
IMPGEN_MATH1(sqrt) IMPGEN_MATH1(cbrt) IMPGEN_MATH2(pow) IMPGEN_MATH2(hypot)
IMPGEN_MATH1(fabs) IMPGEN_MATH2(fmin) IMPGEN_MATH2(fmax) IMPGEN_MATH2(fmod)
IMPGEN_MATH2(copysign) IMPGEN_MATH1(floor) IMPGEN_MATH1(ceil) IMPGEN_MATH1(round)
IMPGEN_MATH1(trunc)
double fma(double, double, double);
float fmaf(float, float, float);
#undef IMPGEN_MATH1
#undef IMPGEN_MATH2

#define fabs(x) __builtin_fabs(x)
#define fabsf(x) __builtin_fabsf(x)
#define copysign(x, y) __builtin_copysign(x, y)
#define copysignf(x, y) __builtin_copysignf(x, y)
#define sqrt(x) __builtin_sqrt(x)
#define sqrtf(x) __builtin_sqrtf(x)
#define fmin(x, y) __builtin_fmin(x, y)
#define fminf(x, y) __builtin_fminf(x, y)
#define fmax(x, y) __builtin_fmax(x, y)
#define fmaxf(x, y) __builtin_fmaxf(x, y)
#define fma(x, y, z) __builtin_fma(x, y, z)
#define fmaf(x, y, z) __builtin_fmaf(x, y, z)
#define floor(x) __builtin_floor(x)
#define floorf(x) __builtin_floorf(x)
#define ceil(x) __builtin_ceil(x)
#define ceilf(x) __builtin_ceilf(x)
#define trunc(x) __builtin_trunc(x)
#define truncf(x) __builtin_truncf(x)
#define round(x) __builtin_round(x)
#define roundf(x) __builtin_roundf(x)

#endif
