/* control.c: the part of a firmware loop that calls the generated law. */
#include "control.h"

#include "planar2.h"

int control_step(const REAL q[2], const REAL qd[2], const REAL x0[2], REAL tau[2])
{
    const REAL v0[PLANAR2_M] = {0, 0};
    const REAL f_int[PLANAR2_M] = {0, 0};
    return planar2_impedance(q, qd, x0, v0, f_int, tau);
}
