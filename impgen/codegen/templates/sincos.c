/* sin and cos of x (rad) to within a few units in the last place: reduction by
 * pi/2 in three parts, Taylor polynomials on |r| <= pi/4; libm beyond 1e5 rad. */
static inline void ${P}_sincos(double x, double *s, double *c) {
  double k, r, r2, sr, cr;
  int quadrant;
  if (!(fabs(x) <= 1e5)) {
    *s = sin(x);
    *c = cos(x);
    return;
  }
  k = (x * 0.6366197723675814 + 6755399441055744.0) - 6755399441055744.0;
  r = ((x - k * ${PI1}) - k * ${PI2}) - k * ${PI3};
  r2 = r * r;
  sr = r + r * r2 * (${SIN});
  cr = 1.0 - 0.5 * r2 + r2 * r2 * (${COS});
  quadrant = (int)k & 3;
  *s = quadrant == 0 ? sr : quadrant == 1 ? cr : quadrant == 2 ? -sr : -cr;
  *c = quadrant == 0 ? cr : quadrant == 1 ? -sr : quadrant == 2 ? -cr : sr;
}
