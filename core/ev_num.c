/*
 * ev_num.c - golden-section and Brent minimisation, bisection and the Illinois method.
 * Thread-safety: pure.
 */
#include "ev_num.h"

#include <math.h>
#include <stdbool.h>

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

bool ev_min_near(ev_scalar_fn f, const void *ctx, double x0, double h, double reach, double lo,
                 double hi, double tol, double *x_out, double *f_out)
{
    if (!(h > 0.0) || !(hi - lo >= 2.0 * h) || !(reach >= h))
        return false;
    x0 = ev_fmin(ev_fmax(x0, lo + h), hi - h); /* three points within [lo, hi] */
    double x[3] = {x0 - h, x0, x0 + h}, fx[3];
    for (int k = 0; k < 3; k++)
        fx[k] = f(ctx, x[k]);
    for (int evals = 3; evals < 12; evals++) {
        int best = 0; /* the best point, and the parabola through the three */
        for (int k = 1; k < 3; k++)
            if (fx[k] < fx[best])
                best = k;
        const double d01 = (fx[1] - fx[0]) / (x[1] - x[0]), d12 = (fx[2] - fx[1]) / (x[2] - x[1]);
        const double curv = (d12 - d01) / (x[2] - x[0]); /* half the second derivative */
        if (!(curv > 0.0)) { /* f's rounding, where the three are close about the best */
            if (best != 1 || !(x[2] - x[0] <= 20.0 * tol))
                return false;
            *x_out = x[1];
            *f_out = fx[1];
            return true;
        }
        /* the vertex of fx[0] + d01 (t - x0) + curv (t - x0) (t - x1) */
        const double u = 0.5 * (x[0] + x[1]) - 0.5 * d01 / curv;
        const int edge = u <= lo && x[0] == lo ? 0 : u >= hi && x[2] == hi ? 2 : -1;
        if (edge >= 0 && best == edge) { /* convex, falling towards the edge: its minimum */
            *x_out = x[edge];
            *f_out = fx[edge];
            return true;
        }
        if (!(u >= lo && u <= hi && fabs(u - x[best]) <= reach))
            return false;
        if (fabs(u - x[best]) <= tol) {
            *x_out = x[best];
            *f_out = fx[best];
            return true;
        }
        const double fu = f(ctx, u);
        /* u in place of the worst of the three, kept in increasing order */
        int worst = 0;
        for (int k = 1; k < 3; k++)
            if (fx[k] > fx[worst])
                worst = k;
        if (fu >= fx[worst])
            return false; /* no better than any: not a parabola's minimum here */
        x[worst] = u;
        fx[worst] = fu;
        for (int a = 0; a < 2; a++) /* three elements: sorted by x */
            for (int b = 0; b < 2 - a; b++)
                if (x[b] > x[b + 1]) {
                    const double tx = x[b], tf = fx[b];
                    x[b] = x[b + 1];
                    fx[b] = fx[b + 1];
                    x[b + 1] = tx;
                    fx[b + 1] = tf;
                }
        if (x[1] - x[0] <= 0.0 || x[2] - x[1] <= 0.0)
            return false; /* two points the same: the vertex repeats one */
    }
    return false;
}

double ev_brent_min(ev_scalar_fn f, const void *ctx, double a, double b, double tol, double *f_out)
{
    const double c = 1.0 - GOLDEN; /* (3 - sqrt 5) / 2 */
    double x = a + c * (b - a), w = x, v = x;
    double fx = f(ctx, x), fw = fx, fv = fx;
    double d = 0.0, e = 0.0; /* this step and the one before the last */
    for (int it = 1; it < 100; it++) {
        const double m = 0.5 * (a + b);
        const double tol1 = 1.5e-8 * fabs(x) + tol / 3.0, tol2 = 2.0 * tol1;
        if (fabs(x - m) <= tol2 - 0.5 * (b - a))
            break;
        bool golden = true;
        if (fabs(e) > tol1) { /* a parabola through x, w and v */
            const double r = (x - w) * (fx - fv);
            double q = (x - v) * (fx - fw);
            double p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if (q > 0.0)
                p = -p;
            else
                q = -q;
            const double e_old = e;
            e = d;
            if (fabs(p) < fabs(0.5 * q * e_old) && p > q * (a - x) && p < q * (b - x)) {
                d = p / q; /* its minimum is inside and the step shrinks: take it */
                const double u = x + d;
                if (u - a < tol2 || b - u < tol2)
                    d = x < m ? tol1 : -tol1;
                golden = false;
            }
        }
        if (golden) {
            e = (x < m ? b : a) - x;
            d = c * e;
        }
        const double u = x + (fabs(d) >= tol1 ? d : (d > 0.0 ? tol1 : -tol1));
        const double fu = f(ctx, u);
        if (fu <= fx) {
            if (u < x)
                b = x;
            else
                a = x;
            v = w;
            fv = fw;
            w = x;
            fw = fx;
            x = u;
            fx = fu;
        } else {
            if (u < x)
                a = u;
            else
                b = u;
            if (fu <= fw || w == x) {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if (fu <= fv || v == x || v == w) {
                v = u;
                fv = fu;
            }
        }
    }
    if (f_out)
        *f_out = fx;
    return x;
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

double ev_feasible_max(ev_scalar_fn f, const void *ctx, double a, double b, double fb, double xtol,
                       double ftol)
{
    double fa = f(ctx, a);
    if (!(fa <= 0.0))
        return a;
    /* the values the secant uses: an end's is halved when that end stays twice in a row */
    double ga = fa, gb = fb > 0.0 ? fb : HUGE_VAL;
    int last = 0; /* which end moved last: -1 a, +1 b */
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

size_t ev_table_cell(const double *x, size_t n, double at)
{
    if (!(at >= x[0]))
        return 0;
    if (at >= x[n - 1])
        return n - 1;
    size_t lo = 0, hi = n - 1; /* x[lo] <= at < x[hi] */
    while (hi - lo > 1) {
        const size_t mid = (lo + hi) / 2;
        if (x[mid] <= at)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}
