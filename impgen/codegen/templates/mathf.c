/* Single-precision sin, cos, tan, atan, atan2, tanh, exp and log: float arithmetic only
 * (no double, no C library, no errno), bounded time, no table but the bits of 2/pi for
 * huge sin/cos arguments. The file including them includes <stdint.h>.
 * Polynomials are minimax fits, coefficients rounded to float
 * (tests/support/mathf_fit.py derives every constant; their measured errors in ulp are in
 * docs/precision.md). */
//@ fbits
/* The bits of a float and back, through a union (C99 6.5.2.3: the bytes reinterpreted;
 * no memcpy, which a freestanding build would call). */
static inline uint32_t ${P}_fbits(float x) {
  union { float f; uint32_t u; } v;
  v.f = x;
  return v.u;
}

//@ bitsf
static inline float ${P}_bitsf(uint32_t u) {
  union { float f; uint32_t u; } v;
  v.u = u;
  return v.f;
}

//@ rem_pio2f: fbits bitsf
/* x = q*pi/2 + r, |r| <= pi/4 (a hair more), for |x| > ${SC_FAST}: Payne-Hanek reduction.
 * x = M*2^E; the 96 bits of 2/pi from weight 2^(1-E) on, times M, give x*2/pi mod 4
 * to 2^-70; r is the fraction times pi/2. Integer arithmetic, about a hundred
 * instructions; NaN for an infinite or NaN x. */
static int ${P}_rem_pio2f_large(float x, float *r) {
  static const uint32_t two_over_pi[8] = {
    0u, ${TWO_OVER_PI}};
  uint32_t ix = ${P}_fbits(x) & 0x7fffffffu, m, w0, w1, w2, h, mid, lo, p0, c;
  uint64_t p1, p2, t;
  int j, s, n = 0, neg;
  if (ix >= 0x7f800000u) {
    *r = x - x;
    return 0;
  }
  m = (ix & 0x007fffffu) | 0x00800000u;
  j = (int)(ix >> 23) - 120;
  s = j & 31;
  j >>= 5;
  w0 = (two_over_pi[j] << s) | ((two_over_pi[j + 1] >> 1) >> (31 - s));
  w1 = (two_over_pi[j + 1] << s) | ((two_over_pi[j + 2] >> 1) >> (31 - s));
  w2 = (two_over_pi[j + 2] << s) | ((two_over_pi[j + 3] >> 1) >> (31 - s));
  p2 = (uint64_t)m * w2;
  p1 = (uint64_t)m * w1;
  p0 = m * w0;
  lo = (uint32_t)p2;
  t = (p2 >> 32) + (uint32_t)p1;
  mid = (uint32_t)t;
  h = p0 + (uint32_t)(p1 >> 32) + (uint32_t)(t >> 32);
  c = (h + 0x20000000u) >> 30;
  h = (h << 2) | (mid >> 30);
  mid = (mid << 2) | (lo >> 30);
  lo <<= 2;
  neg = (int)(h >> 31);
  if (neg) {
    h = ~h;
    mid = ~mid;
    lo = ~lo;
    if (++lo == 0u && ++mid == 0u) ++h;
  }
  for (j = 0; j < 2 && h == 0u; ++j) {
    h = mid;
    mid = lo;
    lo = 0u;
    n += 32;
  }
  for (s = 16; s > 0; s >>= 1) {
    if (h >> (32 - s) == 0u) {
      h = (h << s) | (mid >> (32 - s));
      mid <<= s;
      n += s;
    }
  }
  *r = (float)(uint32_t)(((uint64_t)h * 0x${PIO2_Q31}u) >> 32)
       * ${P}_bitsf((uint32_t)(96 - n) << 23);
  if (neg != (int)(${P}_fbits(x) >> 31)) *r = -*r;
  if (${P}_fbits(x) >> 31) c = 0u - c;
  return (int)(c & 3u);
}

/* x = q*pi/2 + r, |r| <= pi/4: Cody-Waite for |x| <= ${SC_FAST}, pi/2 = P1 + ... + P5 with
 * k*P1, ..., k*P4 exact; x - k*P1 - k*P2 is exact too, the rounding of subtracting k*P3
 * is put back with the rest (Fast2Sum), so r is rounded once. Payne-Hanek beyond.
 * Returns q mod 4. */
static inline int ${P}_rem_pio2f(float x, float *r) {
  float k, a, hi;
  if ((${P}_fbits(x) & 0x7fffffffu) > 0x${SC_FAST_BITS}u) return ${P}_rem_pio2f_large(x, r);
  k = (x * ${TWO_OVER_PI_F} + 0x1.8p23f) - 0x1.8p23f;
  a = (x - k * ${PIO2_1}) - k * ${PIO2_2};
  hi = a - k * ${PIO2_3};
  *r = hi + ((((a - hi) - k * ${PIO2_3}) - k * ${PIO2_4}) - k * ${PIO2_5});
  return (int)((unsigned)(int)k & 3u);
}

//@ sincosf_poly
/* sin r and cos r for |r| <= pi/4 (cos as w + ((1 - w) - z/2 + ...), w = 1 - z/2 rounded,
 * so that the rounding of w is put back). */
static inline void ${P}_sincosf_poly(float r, float *s, float *c) {
  float z = r * r, w = 1.0f - 0.5f * z;
  *s = r + r * z * (${SIN});
  *c = w + (((1.0f - w) - 0.5f * z) + z * z * (${COS}));
}

//@ sincosf: rem_pio2f sincosf_poly
/* sin and cos of x (rad). NaN for NaN or infinite x; |s|, |c| <= 1 for every x. */
static inline void ${P}_sincosf(float x, float *s, float *c) {
  float r, sr, cr;
  int q = ${P}_rem_pio2f(x, &r);
  ${P}_sincosf_poly(r, &sr, &cr);
  *s = q == 0 ? sr : q == 1 ? cr : q == 2 ? -sr : -cr;
  *c = q == 0 ? cr : q == 1 ? -sr : q == 2 ? -cr : sr;
}

//@ tanf: rem_pio2f sincosf_poly
/* tan x (rad) as sin/cos of the reduced argument: NaN for NaN or infinite x. */
static inline float ${P}_tanf(float x) {
  float r, sr, cr;
  int q = ${P}_rem_pio2f(x, &r);
  ${P}_sincosf_poly(r, &sr, &cr);
  return q & 1 ? -cr / sr : sr / cr;
}

//@ atanf_poly
/* atan t for |t| <= tan(pi/8). */
static inline float ${P}_atanf_poly(float t) {
  float z = t * t;
  return t + t * z * (${ATAN});
}

//@ atanf: fbits bitsf atanf_poly
/* atan x (rad) in [-pi/2, pi/2]: atan|x| = k*pi/4 + atan t with |t| <= tan(pi/8), t one
 * of |x|, (|x| - 1)/(|x| + 1) and -1/|x|. NaN for NaN, +-pi/2 for +-inf. */
static inline float ${P}_atanf(float x) {
  uint32_t sign = ${P}_fbits(x) & 0x80000000u;
  float a = ${P}_bitsf(${P}_fbits(x) ^ sign), num = a - 1.0f, den = a + 1.0f, k = 1.0f, y;
  if (a <= ${TAN_PI8}) {
    num = a;
    den = 1.0f;
    k = 0.0f;
  }
  if (a > ${TAN_3PI8}) {
    num = -1.0f;
    den = a;
    k = 2.0f;
  }
  y = k * ${PIO4_HI} + (k * ${PIO4_LO} + ${P}_atanf_poly(num / den));
  return ${P}_bitsf(${P}_fbits(y) ^ sign);
}

//@ atan2f: fbits bitsf atanf_poly
/* atan2(y, x) (rad) in [-pi, pi], with the C library's conventions for zeros and
 * infinities (atan2(+-0, -0) = +-pi, atan2(+-inf, +-inf) = +-pi/4 or +-3pi/4); NaN if y
 * or x is NaN. The angle of (|x|, |y|) is k*pi/4 + atan t as in atanf, then mirrored. */
static inline float ${P}_atan2f(float y, float x) {
  uint32_t sy = ${P}_fbits(y) & 0x80000000u, sx = ${P}_fbits(x) & 0x80000000u;
  float a = ${P}_bitsf(${P}_fbits(y) ^ sy), b = ${P}_bitsf(${P}_fbits(x) ^ sx), sum = a + b;
  float num, den, k = 1.0f, angle;
  if (!(sum > 0x1p-100f && sum < 0x1p100f)) { /* zero, tiny, huge, infinite, NaN: rare */
    if (a != a || b != b) return x + y;
    if (a > 0x1.fffffep127f || b > 0x1.fffffep127f) { /* an infinity */
      a = a > 0x1.fffffep127f ? 1.0f : 0.0f;
      b = b > 0x1.fffffep127f ? 1.0f : 0.0f;
    } else if (sum == 0.0f) {
      b = 1.0f;
    } else {
      a *= sum < 1.0f ? 0x1p64f : 0x1p-64f;
      b *= sum < 1.0f ? 0x1p64f : 0x1p-64f;
    }
  }
  num = a - b;
  den = a + b;
  if (a <= b * ${TAN_PI8}) {
    num = a;
    den = b;
    k = 0.0f;
  }
  if (a > b * ${TAN_3PI8}) {
    num = -b;
    den = a;
    k = 2.0f;
  }
  if (sx) {
    num = -num;
    k = 4.0f - k;
  }
  angle = k * ${PIO4_HI} + (k * ${PIO4_LO} + ${P}_atanf_poly(num / den));
  return ${P}_bitsf(${P}_fbits(angle) ^ sy);
}

//@ expf: bitsf
/* e^x: x = k*ln2 + r, |r| <= ln2/2 (ln 2 in two parts), a polynomial for e^r, times 2^k
 * in two factors (so that results below FLT_MIN round once). +inf above ln FLT_MAX,
 * +0 below -104, NaN for NaN. */
static inline float ${P}_expf(float x) {
  float xc = x > -104.0f ? (x < 89.0f ? x : 89.0f) : -104.0f, k, r, y;
  int n, n1;
  k = (xc * ${LOG2E} + 0x1.8p23f) - 0x1.8p23f;
  r = (xc - k * ${LN2_HI}) - k * ${LN2_LO};
  y = 1.0f + (r + r * r * (${EXP}));
  n = (int)k;
  n1 = n / 2;
  y = y * ${P}_bitsf((uint32_t)(n1 + 127) << 23) * ${P}_bitsf((uint32_t)(n - n1 + 127) << 23);
  return x == x ? y : x;
}

//@ logf: fbits bitsf
/* Natural log: x = 2^e * (1 + f), sqrt(2)/2 <= 1 + f < sqrt(2), log(1 + f) = 2 atanh s
 * with s = f/(2 + f), written as f - (f^2/2 - s (f^2/2 + R(s^2))). -inf at +-0, NaN
 * below 0 and for NaN, +inf at +inf. */
static inline float ${P}_logf(float x) {
  uint32_t ix = ${P}_fbits(x);
  int e = 0;
  float f, s, z, hfsq, dk;
  if (ix - 0x00800000u >= 0x7f000000u) { /* zero, subnormal, negative, infinite, NaN: rare */
    if (ix << 1 == 0u) return ${P}_bitsf(0xff800000u);
    if (ix >> 31) return ${P}_bitsf(0x7fc00000u);
    if (ix >= 0x7f800000u) return x;
    ix = ${P}_fbits(x * 0x1p23f);
    e = -23;
  }
  ix += 0x3f800000u - 0x3f3504f3u;
  e += (int)(ix >> 23) - 127;
  ix = (ix & 0x007fffffu) + 0x3f3504f3u;
  f = ${P}_bitsf(ix) - 1.0f;
  s = f / (2.0f + f);
  z = s * s;
  hfsq = 0.5f * f * f;
  dk = (float)e;
  return dk * ${LN2_HI} + (f - (hfsq - (s * (hfsq + z * (${LOG})) + dk * ${LN2_LO})));
}

//@ tanhf: fbits bitsf expf
/* tanh x: an odd polynomial for |x| < atanh(1/2), 1 - 2/(e^2|x| + 1) beyond (|x| capped at
 * 9.125, where the result is 1 in float). NaN for NaN, +-1 for +-inf. */
static inline float ${P}_tanhf(float x) {
  uint32_t sign = ${P}_fbits(x) & 0x80000000u;
  float a = ${P}_bitsf(${P}_fbits(x) ^ sign), z, y;
  if (a < ${TANH_SMALL}) {
    z = a * a;
    y = a + a * z * (${TANH});
  } else {
    y = 1.0f - 2.0f / (${P}_expf(2.0f * (a > 9.125f ? 9.125f : a)) + 1.0f);
  }
  return ${P}_bitsf(${P}_fbits(y) ^ sign);
}
