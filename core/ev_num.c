/*
 * ev_num.c - golden-section minimisation, bisection and the Illinois method.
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

double ev_feasible_max(ev_scalar_fn f, const void *ctx, double a, double b, double fb,
                       double xtol, double ftol)
{
    double fa = f(ctx, a);
    if (!(fa <= 0.0))
        return a;
    double ga = fa, gb = fb > 0.0 ? fb : HUGE_VAL; /* the values the secant uses: halved when an end sticks */
    int last = 0;            /* which end moved last: -1 a, +1 b */
    for (int it = 0; it < 99 && b - a > xtol && fa < -ftol; it++) {
        double m = isfinite(gb) ? a - ga * (b - a) / (gb - ga) : 0.5 * (a + b);
        if (!(m > a && m < b))
            m = 0.5 * (a + b);
        const double fm = f(ctx, m);
        if (fm <= 0.0) {
            a = m;
            fa = ga = fm;
            if (last == -1)
                gb *= 0.5;
            last = -1;
        } else {
            b = m;
            gb = fm; /* +inf or NaN (infeasible) bisects next */
            if (isnan(gb))
                gb = HUGE_VAL;
            if (last == 1)
                ga *= 0.5;
            last = 1;
        }
    }
    return a;
}
