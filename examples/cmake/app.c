/* app.c: control_step on the states of states.h, each printed as one line of exact
 * (hexadecimal) numbers: q, qd, x0, then the status and tau. */
#include <stdio.h>

#include "control.h"
#include "states.h"

int main(void)
{
    int i, j;
    for (i = 0; i < N_STATES; i++) {
        REAL in[6], tau[2];
        int status;
        for (j = 0; j < 6; j++) {
            in[j] = (REAL)STATES[i][j];
            printf("%a ", (double)in[j]);
        }
        status = control_step(in, in + 2, in + 4, tau);
        printf(": %d %a %a\n", status, (double)tau[0], (double)tau[1]);
    }
    return 0;
}
