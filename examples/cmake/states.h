/* states.h: the states app.c and app.cpp run, q (rad), qd (rad/s), x0 (m) in a row. The
 * last two are an elbow held straight (the Jacobian is singular: SINGULAR) and a NaN
 * velocity (NONFINITE_INPUT). */
#ifndef STATES_H
#define STATES_H

#include <math.h>

#define N_STATES 5

static const double STATES[N_STATES][6] = {
    {0.3, 0.5, 0.1, -0.2, 0.5, 0.3},
    {-0.4, 1.2, 0.0, 0.7, 0.4, 0.1},
    {1.1, -0.9, -1.5, 0.25, 0.2, 0.45},
    {0.2, 0.0, 0.0, 0.0, 0.6, 0.0},
    {0.3, 0.5, NAN, 0.0, 0.5, 0.3},
};

#endif
