/* control.h: one step of a controller, in the number type REAL of the generated build
 * (double or float: CMakeLists.txt defines it from planar2.cmake's impgen_planar2_REAL). */
#ifndef CONTROL_H
#define CONTROL_H

/* The impedance law (eq. 15) holding the tool at x0 [m, base frame] at rest (v0 = 0), with
 * no force sensor (f_int = 0): tau [N*m] from q [rad] and qd [rad/s]. Returns the law's
 * status (planar2.h); tau is defined for every status. */
int control_step(const REAL q[2], const REAL qd[2], const REAL x0[2], REAL tau[2]);

#endif
