/* The bits of a double, through a union (C99 6.5.2.3: the bytes reinterpreted; no
 * memcpy, which a freestanding build would call instead of inlining). */
static inline unsigned long long ${P}_dbits(double x) {
  union { double d; unsigned long long u; } v;
  v.d = x;
  return v.u;
}

/* 1 when every x[i] is finite. A double is infinite or NaN exactly when its 11
 * exponent bits are all ones; adding 1 to that field then carries into the top
 * bit. Integer operations only (no floating-point exception is raised), no
 * branch, two independent chains (which compilers vectorise at -O3). */
static int ${P}_finite(const double *x, int n) {
  const unsigned long long e = 0x7ff0000000000000ULL, one = 0x0010000000000000ULL;
  unsigned long long b0 = 0, b1 = 0;
  int i;
  for (i = 0; i + 1 < n; i += 2) {
    b0 |= (${P}_dbits(x[i]) & e) + one;
    b1 |= (${P}_dbits(x[i + 1]) & e) + one;
  }
  if (i < n) b0 |= (${P}_dbits(x[i]) & e) + one;
  return !((b0 | b1) >> 63);
}

static void ${P}_zero(double *x, int n) {
  int i;
  for (i = 0; i < n; ++i) x[i] = 0.;
}
