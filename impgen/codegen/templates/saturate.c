/* Torque limits (the spec's torque_limits, N*m or N per joint): clips each tau[i]
 * to [-limit[i], limit[i]] in place; returns ${SATURATED} when a component was
 * clipped and status is ${OK}, else status. Comparisons, not fmin/fmax: those
 * return the other operand when one is NaN (C99 7.12.12), which would turn a NaN
 * into a valid-looking limit; a NaN fails both comparisons here and passes
 * unchanged (the callers check tau finite first). Selects, no control flow that
 * depends on the data in the source: a compiler makes them min/max, conditional
 * moves or short forward jumps (gcc -O2: maxsd and a jump on x86-64, compares
 * and IT blocks on a Cortex-M4), a bounded few instructions per joint. */
static int ${P}_saturate(${REAL} *tau, int status) {
  const ${REAL} limit[${N}] = {${LIMITS}};
  int i, clipped = 0;
  for (i = 0; i < ${N}; ++i) {
    const ${REAL} t = tau[i], hi = limit[i], lo = -limit[i];
    const ${REAL} below = t > hi ? hi : t; /* a NaN t stays NaN */
    clipped |= (t > hi) | (t < lo);
    tau[i] = below < lo ? lo : below;
  }
  return clipped && status == ${OK} ? ${SATURATED} : status;
}
