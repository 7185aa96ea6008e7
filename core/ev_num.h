/*
 * ev_num.h - the few numerical routines the core shares: golden-section and Brent minimisation
 * of a unimodal function, bisection of a bracketed root, and the largest feasible point of a
 * monotone constraint.
 * Thread-safety: pure.
 */
#ifndef EV_NUM_H
#define EV_NUM_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

typedef double (*ev_scalar_fn)(const void *ctx, double x);

/* fmin and fmax as C defines them (a NaN argument gives the other one), inlined: the library's
 * are calls through the PLT, a few percent of a simulation step. Equal arguments give b, as
 * glibc's minsd/maxsd do. A NaN a needs no test of its own: a < b and a > b are false, so b
 * comes out (one comparison fewer, the same answers: tests/core/test_num.c). */
static inline double ev_fmin(double a, double b)
{
    return b != b ? a : (a < b ? a : b);
}

static inline double ev_fmax(double a, double b)
{
    return b != b ? a : (a > b ? a : b);
}

/* The smaller and the larger of two numbers, where neither can be a NaN (where one can, ev_fmin
 * and ev_fmax): the same answers as those then, equal arguments included, in one instruction
 * where ev_fmin and ev_fmax test their second argument for a NaN first (a simulation step's
 * bounds on r and the battery's limits). */
static inline double ev_min(double a, double b)
{
    return a < b ? a : b;
}

static inline double ev_max(double a, double b)
{
    return a > b ? a : b;
}

/* |(a, b)|: hypot without its guards against overflow and underflow, which cost a tenth of a
 * motor table's build; for physical magnitudes (currents, voltages, fluxes) far from the ends
 * of the double range. */
static inline double ev_norm(double a, double b)
{
    return sqrt(a * a + b * b);
}

/* The cell of a strictly increasing table x[0..n) that holds at: the largest k with
 * x[k] <= at, by bisection; 0 below x[0], n - 1 from x[n - 1] on (callers clamp to n - 2). */
size_t ev_table_cell(const double *x, size_t n, double at);

/* min(floor(f), last) for f >= 0 as a cell index (NaN and +inf: last), by truncation: floor
 * is a library call on the baseline x86-64 target, truncation one instruction. Through signed
 * integers (the same values for tables below 2^53 cells): the unsigned conversions take a
 * dozen instructions and two branches each way. */
static inline size_t ev_cell_index(double f, size_t last)
{
    const long long l = (long long)last;
    return f < (double)l ? (size_t)(long long)f : last;
}

/* The same cell, trying the cell `hint` first (a state that moves a little each step stays in
 * its cell most of the time): the same answer as ev_table_cell for any hint. */
static inline size_t ev_table_cell_from(const double *x, size_t n, double at, size_t hint)
{
    if (hint + 1 < n && x[hint] <= at && at < x[hint + 1])
        return hint;
    return ev_table_cell(x, n, at);
}

/* Minimum of f on [a, b], assumed unimodal there, by golden-section search until the bracket
 * is narrower than tol (at most 200 steps); returns its midpoint. */
double ev_golden_min(ev_scalar_fn f, const void *ctx, double a, double b, double tol);

/* Minimum of f on [a, b], assumed unimodal there, by Brent's method (parabolic steps through
 * the three best points, golden-section steps when a parabola is not trusted) until x is
 * known to within about tol + 1.5e-8 |x| (at most 100 evaluations). Returns the best x
 * evaluated; its value goes to *f_out when f_out is not NULL. */
double ev_brent_min(ev_scalar_fn f, const void *ctx, double a, double b, double tol, double *f_out);

/* Minimum of f near x0 by successive parabolic interpolation (for a smooth f whose minimum a
 * neighbouring problem's solution x0 is close to): f at x0 - h, x0 and x0 + h, then each
 * parabola's vertex through the best three points so far, until a vertex is within tol of the
 * best point (the three points moved within [lo, hi] first; where the best is lo or hi and the
 * parabola falls towards it, that edge is the minimum; where f's rounding bends the parabola
 * with the best in the middle of three within 20 tol, that best). Every parabola must be
 * convex, every
 * vertex within [lo, hi] and within reach (>= h) of the best point and better than the worst
 * of the three, at most 12 evaluations in all: false
 * where any of that fails (a kink, a poor start; the caller then takes a bracketing method),
 * else true with the best x evaluated in *x_out and its value in *f_out. */
bool ev_min_near(ev_scalar_fn f, const void *ctx, double x0, double h, double reach, double lo,
                 double hi, double tol, double *x_out, double *f_out);

/* Root of f on [a, b] where f(a) and f(b) differ in sign, by bisection to a bracket of tol
 * (at most 200 steps); returns its midpoint. */
double ev_bisect(ev_scalar_fn f, const void *ctx, double a, double b, double tol);

/* Largest x in [a, b] with f(x) <= 0, for f increasing with f(a) <= 0 < f(b) = fb (the
 * caller's value, may be +inf; f may also answer +inf or NaN where x is infeasible), by the
 * Illinois variant of regula falsi with bisection as fallback: stops when the bracket is narrower
 * than xtol or f(x) >= -ftol, at most 100 evaluations. Returns the last point found with f <= 0, so
 * the answer is always feasible; a if f(a) > 0. */
double ev_feasible_max(ev_scalar_fn f, const void *ctx, double a, double b, double fb, double xtol,
                       double ftol);

#endif
