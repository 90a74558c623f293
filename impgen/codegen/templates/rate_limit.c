/* Torque-rate limit (the spec's stages.torque_rate_limit, N*m/s or N/s per joint):
 * moves each tau[i] to within rate[i]*d of prev[i] (the state's last torque), d the
 * step's dt capped at max_dt (0 for a dt that is not finite and positive), in place;
 * returns ${RATE_LIMITED} when a component was moved and status is ${OK}, else
 * status. The step calls it only where prev is finite.
 * Comparisons and selects as in the torque limits: a bounded few instructions per
 * joint. */
static int ${P}_rate_limit(${REAL} *tau, const ${REAL} *prev, ${REAL} d, int status) {
  const ${REAL} rate[${N}] = {${RATES}};
  int i, limited = 0;
  for (i = 0; i < ${N}; ++i) {
    const ${REAL} t = tau[i], hi = prev[i] + rate[i] * d, lo = prev[i] - rate[i] * d;
    const ${REAL} below = t > hi ? hi : t;
    limited |= (t > hi) | (t < lo);
    tau[i] = below < lo ? lo : below;
  }
  return limited && status == ${OK} ? ${RATE_LIMITED} : status;
}
