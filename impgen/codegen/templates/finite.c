/* 1 when every x[i] is finite. A ${T} is infinite or NaN exactly when its ${NEXP}
 * exponent bits are all ones; adding 1 to that field then carries into the top
 * bit. Integer operations only (no floating-point exception is raised), no
 * branch, two independent chains (which compilers vectorise at -O3). */
static int ${P}_finite(const ${T} *x, int n) {
  const ${U} e = ${EXP}, one = ${ONE};
  ${U} b0 = 0, b1 = 0;
  int i;
  for (i = 0; i + 1 < n; i += 2) {
    b0 |= (${P}_${BITS}(x[i]) & e) + one;
    b1 |= (${P}_${BITS}(x[i + 1]) & e) + one;
  }
  if (i < n) b0 |= (${P}_${BITS}(x[i]) & e) + one;
  return !((b0 | b1) >> ${TOP});
}

static void ${P}_zero(${T} *x, int n) {
  int i;
  for (i = 0; i < n; ++i) x[i] = ${ZERO};
}
