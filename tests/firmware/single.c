/* single.c: single-precision and integer fixtures for tests/test_firmware_emulator.py. */

float dot_f32(const float *a, const float *b, int n);
unsigned int hash_loop(int n);
float local_array(const float *x, int n);
int weighted_sum6(int a, int b, int c, int d, int e, int f);
int read_int(const int *p);
int recurse(int n);

/* Sequential dot product (built with -ffp-contract=off: a multiply then an add). */
float dot_f32(const float *a, const float *b, int n)
{
    float s = 0.0f;
    for (int i = 0; i < n; i++) {
        s += a[i] * b[i];
    }
    return s;
}

/* A loop of n identical iterations: its instruction count is a + b*n. */
unsigned int hash_loop(int n)
{
    unsigned int h = 2166136261u;
#pragma clang loop unroll(disable) vectorize(disable)
    for (int i = 0; i < n; i++) {
        h = (h ^ (unsigned int)i) * 16777619u;
    }
    return h;
}

/* Fills and sums a 256-float (1 KiB) local array: at least 1 KiB of stack. */
float local_array(const float *x, int n)
{
    volatile float buf[256];
    float s = 0.0f;
    for (int i = 0; i < 256; i++) {
        buf[i] = x[i % n];
    }
    for (int i = 0; i < 256; i++) {
        s += buf[i];
    }
    return s;
}

/* Six int arguments: four in r0-r3, two on the stack. */
int weighted_sum6(int a, int b, int c, int d, int e, int f)
{
    return a + 2 * b + 3 * c + 4 * d + 5 * e + 6 * f;
}

int read_int(const int *p)
{
    return *p;
}

/* Recursion with a 4 KiB frame: recurse(100) needs more than the 64 KiB stack. */
int recurse(int n)
{
    volatile int pad[1024];
    int below;
    for (int i = 0; i < 1024; i++) {
        pad[i] = n;
    }
    below = n <= 0 ? 0 : recurse(n - 1);
    return below + pad[n & 1023]; /* read after the call: no tail call */
}
