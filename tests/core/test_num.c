/*
 * test_num.c - the shared numerical routines against closed forms.
 */
#include "check.h"
#include "ev_num.h"

static double parabola(const void *ctx, double x)
{
    (void)ctx;
    return (x - 2.0) * (x - 2.0) + 1.0;
}

static double cubic(const void *ctx, double x)
{
    const double *k = ctx;
    return x * x * x - *k;
}

int main(void)
{
    /* a minimum is only located to about sqrt(machine epsilon) relative: f is flat there */
    CHECK_NEAR_ABS(ev_golden_min(parabola, NULL, 0.0, 5.0, 1e-10), 2.0, 3e-8);
    CHECK_NEAR_ABS(ev_golden_min(parabola, NULL, 3.0, 5.0, 1e-10), 3.0, 1e-9); /* at the edge */
    const double two = 2.0;
    CHECK_NEAR_REL(ev_bisect(cubic, &two, 0.0, 3.0, 1e-14), cbrt(2.0), 1e-13);
    CHECK_NEAR_REL(ev_bisect(cubic, &two, 3.0, 0.0, 1e-14), cbrt(2.0), 1e-13); /* either order */
    return CHECK_DONE();
}
