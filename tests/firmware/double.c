/* double.c: double-precision fixtures for tests/test_firmware_emulator.py. */

double dot_f64(const double *a, const double *b, int n);
void axpy_f64(double *y, double alpha, const double *x, int n);
double args_vfp(double a0, float f0, double a1, double a2, double a3, double a4,
                double a5, double a6, int k, double a7, float f1);

/* Sequential dot product (built with -ffp-contract=off: a multiply then an add). */
double dot_f64(const double *a, const double *b, int n)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) {
        s += a[i] * b[i];
    }
    return s;
}

/* y <- y + alpha*x in place: an output array and a double in an FPU register. */
void axpy_f64(double *y, double alpha, const double *x, int n)
{
    for (int i = 0; i < n; i++) {
        y[i] += alpha * x[i];
    }
}

/* AAPCS-VFP: a0 in d0, f0 in s2, a1..a6 in d2..d7, k in r0, a7 on the stack and f1
 * after it (no FPU register is back-filled once an argument went to the stack). */
double args_vfp(double a0, float f0, double a1, double a2, double a3, double a4,
                double a5, double a6, int k, double a7, float f1)
{
    return a0 + 2.0 * f0 + 3.0 * a1 + 4.0 * a2 + 5.0 * a3 + 6.0 * a4 + 7.0 * a5
           + 8.0 * a6 + 9.0 * k + 10.0 * a7 + 11.0 * f1;
}
