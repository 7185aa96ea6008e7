/*
 * ev_num.h - the few numerical routines the core shares: golden-section minimisation of a
 * unimodal function and bisection of a bracketed root.
 * Thread-safety: pure.
 */
#ifndef EV_NUM_H
#define EV_NUM_H

typedef double (*ev_scalar_fn)(const void *ctx, double x);

/* Minimum of f on [a, b], assumed unimodal there, by golden-section search until the bracket
 * is narrower than tol (at most 200 steps); returns its midpoint. */
double ev_golden_min(ev_scalar_fn f, const void *ctx, double a, double b, double tol);

/* Root of f on [a, b] where f(a) and f(b) differ in sign, by bisection to a bracket of tol
 * (at most 200 steps); returns its midpoint. */
double ev_bisect(ev_scalar_fn f, const void *ctx, double a, double b, double tol);

#endif
