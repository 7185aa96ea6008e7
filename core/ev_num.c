/*
 * ev_num.c - golden-section minimisation and bisection.
 * Thread-safety: pure.
 */
#include "ev_num.h"

#include <math.h>

#define GOLDEN 0.6180339887498949

double ev_golden_min(ev_scalar_fn f, const void *ctx, double a, double b, double tol)
{
    double c = b - GOLDEN * (b - a), d = a + GOLDEN * (b - a);
    double fc = f(ctx, c), fd = f(ctx, d);
    for (int it = 0; it < 200 && fabs(b - a) > tol; it++) {
        if (fc < fd) {
            b = d;
            d = c;
            fd = fc;
            c = b - GOLDEN * (b - a);
            fc = f(ctx, c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + GOLDEN * (b - a);
            fd = f(ctx, d);
        }
    }
    return 0.5 * (a + b);
}

double ev_bisect(ev_scalar_fn f, const void *ctx, double a, double b, double tol)
{
    double fa = f(ctx, a);
    for (int it = 0; it < 200 && fabs(b - a) > tol; it++) {
        const double m = 0.5 * (a + b), fm = f(ctx, m);
        if ((fm < 0.0) == (fa < 0.0)) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    return 0.5 * (a + b);
}
