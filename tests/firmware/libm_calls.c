/* libm_calls.c: calls libm, which a firmware build refuses unless it allows libm. */
#include <math.h>

double polar_angle(double y, double x);
float sine_f32(float x);

double polar_angle(double y, double x)
{
    return atan2(y, x) + sqrt(x * x + y * y) + sin(x);
}

float sine_f32(float x)
{
    return sinf(x);
}
