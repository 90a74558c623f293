
/* The safe hold: tau = hold (S(q) - D.qd) where every hold[i] is finite, else
 * zero (the hold overflowed); returns status. */
static int ${P}_hold(${REAL} *tau, const ${REAL} *hold, int n, int status) {
  int i, ok = ${P}_finite(hold, n);
  for (i = 0; i < n; ++i) tau[i] = ok ? hold[i] : ${ZERO};
  return status;
}
