/* The bits of a double, through a union (C99 6.5.2.3: the bytes reinterpreted; no
 * memcpy, which a freestanding build would call instead of inlining). */
static inline unsigned long long ${P}_dbits(double x) {
  union { double d; unsigned long long u; } v;
  v.d = x;
  return v.u;
}
