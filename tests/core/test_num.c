/*
 * test_num.c - the shared numerical routines against closed forms.
 */
#include "check.h"
#include "ev_num.h"

#include <math.h>
#include <stdbool.h>

static double parabola(const void *ctx, double x)
{
    (void)ctx;
    return (x - 2.0) * (x - 2.0) + 1.0;
}

static double parabola_counted(const void *ctx, double x)
{
    int *calls = (int *)ctx; /* the test's own counter */
    (*calls)++;
    return (x - 2.0) * (x - 2.0) + 1.0;
}

/* smooth, asymmetric, minimum at x = 1 (x - ln x - 1 has f'(x) = 1 - 1/x) */
static double log_well(const void *ctx, double x)
{
    int *calls = (int *)ctx;
    (*calls)++;
    return x - log(x) - 1.0;
}

static double cubic(const void *ctx, double x)
{
    const double *k = ctx;
    return x * x * x - *k;
}

typedef struct counted {
    double k;
    int calls;
} counted;

static double cubic_counted(const void *ctx, double x)
{
    counted *c = (counted *)ctx; /* the test's own context: counting is its only state */
    c->calls++;
    return x * x * x - c->k;
}

/* x - 2 below 1.5 and infeasible (+inf) above: the answer is the edge of the feasible set */
/* |x - 1| + 1: a kink at its minimum, no parabola's */
static double kink_counted(const void *ctx, double x)
{
    int *calls = (int *)ctx;
    ++*calls;
    return fabs(x - 1.0) + 1.0;
}

/* -(x - 2)^2: a maximum, no minimum */
static double hill(const void *ctx, double x)
{
    (void)ctx;
    return -(x - 2.0) * (x - 2.0);
}

static double cliff(const void *ctx, double x)
{
    (void)ctx;
    return x > 1.5 ? HUGE_VAL : x - 2.0;
}

int main(void)
{
    /* a minimum is only located to about sqrt(machine epsilon) relative: f is flat there */
    CHECK_NEAR_ABS(ev_golden_min(parabola, NULL, 0.0, 5.0, 1e-10), 2.0, 3e-8);
    CHECK_NEAR_ABS(ev_golden_min(parabola, NULL, 3.0, 5.0, 1e-10), 3.0, 1e-9); /* at the edge */
    /* Brent: a parabola is found in one parabolic step; others need a few, far fewer than
     * golden section's ~50 for the same tolerance */
    int calls = 0;
    double fm = 0.0;
    CHECK_NEAR_ABS(ev_brent_min(parabola_counted, &calls, 0.0, 5.0, 1e-10, &fm), 2.0, 3e-8);
    CHECK_NEAR_ABS(fm, 1.0, 1e-15);
    CHECK(calls <= 12);
    calls = 0;
    CHECK_NEAR_ABS(ev_brent_min(log_well, &calls, 0.1, 4.0, 1e-9, &fm), 1.0, 1e-7);
    CHECK(fm >= 0.0 && fm < 1e-14 && calls <= 25);
    calls = 0; /* the minimum at the edge of the interval */
    CHECK_NEAR_ABS(ev_brent_min(parabola_counted, &calls, 3.0, 5.0, 1e-10, &fm), 3.0, 1e-7);
    CHECK(calls <= 100);
    /* successive parabolas from near the minimum: a parabola's vertex at once (three points
     * and the vertex, which the next parabola repeats), a smooth well's x - ln x - 1 (minimum 1,
     * f'' 1) to within the tolerance in a few more; a minimum on the interval's edge is that edge;
     * a kink, a maximum or a start too far are refused (the caller then brackets) */
    double xm = 0.0;
    calls = 0;
    CHECK(ev_min_near(parabola_counted, &calls, 2.3, 0.05, 0.4, 0.0, 5.0, 1e-9, &xm, &fm));
    CHECK_NEAR_ABS(xm, 2.0, 1e-12);
    CHECK_NEAR_ABS(fm, 1.0, 1e-15);
    CHECK(calls == 4);
    calls = 0;
    CHECK(ev_min_near(log_well, &calls, 1.02, 0.01, 0.04, 0.1, 4.0, 1e-7, &xm, &fm));
    CHECK_NEAR_ABS(xm, 1.0, 1e-6); /* as precise as f's rounding near its minimum lets it be */
    CHECK(fm < 1e-14 && calls <= 9);
    calls = 0;
    CHECK(ev_min_near(parabola_counted, &calls, 3.01, 0.01, 0.04, 3.0, 5.0, 1e-9, &xm, &fm));
    CHECK(xm == 3.0 && fm == 2.0 && calls == 3);
    calls = 0;
    CHECK(!ev_min_near(kink_counted, &calls, 1.003, 0.002, 0.008, 0.0, 2.0, 1e-9, &xm, &fm));
    CHECK(calls <= 12);
    CHECK(!ev_min_near(hill, NULL, 2.1, 0.05, 0.2, 0.0, 5.0, 1e-9, &xm, &fm));
    calls = 0;
    CHECK(!ev_min_near(parabola_counted, &calls, 4.0, 0.01, 0.04, 0.0, 5.0, 1e-9, &xm, &fm));
    CHECK(calls == 3);
    const double two = 2.0;
    CHECK_NEAR_REL(ev_bisect(cubic, &two, 0.0, 3.0, 1e-14), cbrt(2.0), 1e-13);
    CHECK_NEAR_REL(ev_bisect(cubic, &two, 3.0, 0.0, 1e-14), cbrt(2.0), 1e-13); /* either order */

    /* feasible maximum of x^3 - 2 on [0, 3]: cbrt(2) from below, f(3) = 25 given */
    counted c = {2.0, 0};
    const double x = ev_feasible_max(cubic_counted, &c, 0.0, 3.0, 25.0, 1e-14, 1e-12);
    CHECK(x <= cbrt(2.0));
    CHECK(x * x * x - 2.0 >= -1e-12 || cbrt(2.0) - x <= 1e-14);
    CHECK_NEAR_REL(x, cbrt(2.0), 1e-12);
    CHECK(c.calls <= 15); /* Illinois converges superlinearly; bisection would need ~48 */
    /* an infeasible b (+inf) falls back to bisection and still ends feasible */
    const double e = ev_feasible_max(cliff, NULL, 0.0, 3.0, HUGE_VAL, 1e-12, 0.0);
    CHECK(e <= 1.5);
    CHECK_NEAR_ABS(e, 1.5, 1e-12);
    /* f(a) > 0: nothing is feasible, a comes back */
    counted hi = {-1.0, 0};
    CHECK_NEAR_ABS(ev_feasible_max(cubic_counted, &hi, 0.0, 3.0, 28.0, 1e-12, 0.0), 0.0, 0.0);

    /* the inlined fmin and fmax: what C's fmin and fmax give, NaN arguments included; of equal
     * arguments (-0 and +0: C lets fmin give either, and the compiler folds it as it likes)
     * the second */
    const double vals[] = {-2.5, -0.0, 0.0, 1e-300, 3.0, HUGE_VAL, -HUGE_VAL, NAN};
    for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++)
        for (size_t j = 0; j < sizeof vals / sizeof vals[0]; j++) {
            const double a = vals[i], b = vals[j];
            const double lo = ev_fmin(a, b), hi_ = ev_fmax(a, b);
            const bool eq = a == b;
            CHECK((isnan(lo) && isnan(fmin(a, b))) ||
                  (lo == fmin(a, b) && !signbit(lo) == !signbit(eq ? b : fmin(a, b))));
            CHECK((isnan(hi_) && isnan(fmax(a, b))) ||
                  (hi_ == fmax(a, b) && !signbit(hi_) == !signbit(eq ? b : fmax(a, b))));
        }
    /* ev_min and ev_max of two numbers: C's fmin and fmax, signed zeros as ev_fmin gives them
     * (the second of equal arguments), and a NaN first argument still gives the second */
    for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++)
        for (size_t j = 0; j + 1 < sizeof vals / sizeof vals[0]; j++) {
            const double a = vals[i], b = vals[j];
            const double lo = ev_min(a, b), hi_ = ev_max(a, b);
            CHECK(lo == fmin(a, b) && !signbit(lo) == !signbit(ev_fmin(a, b)));
            CHECK(hi_ == fmax(a, b) && !signbit(hi_) == !signbit(ev_fmax(a, b)));
        }
    CHECK(ev_min(-0.0, 0.0) == 0.0 && !signbit(ev_min(-0.0, 0.0)) && signbit(ev_min(0.0, -0.0)));
    CHECK(ev_fmin(NAN, 1.0) == 1.0 && ev_fmin(1.0, NAN) == 1.0 && isnan(ev_fmin(NAN, NAN)));
    CHECK(ev_fmax(NAN, -1.0) == -1.0 && ev_fmax(-1.0, NAN) == -1.0 && isnan(ev_fmax(NAN, NAN)));
    CHECK(ev_norm(3e5, 4e5) == 5e5 && ev_norm(-3.0, 4.0) == 5.0);

    /* table cells: the largest k with x[k] <= at, 0 below and n - 1 from the last node on */
    const double xs[] = {0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0};
    CHECK(ev_table_cell(xs, 7, -0.5) == 0 && ev_table_cell(xs, 7, 0.0) == 0);
    CHECK(ev_table_cell(xs, 7, 0.1) == 1 && ev_table_cell(xs, 7, 0.3) == 2);
    CHECK(ev_table_cell(xs, 7, 0.89) == 4 && ev_table_cell(xs, 7, 0.95) == 5);
    CHECK(ev_table_cell(xs, 7, 1.0) == 6 && ev_table_cell(xs, 7, 2.0) == 6);
    CHECK(ev_table_cell(xs, 7, NAN) == 0);
    /* cell indices by truncation: floor capped at the last cell, NaN and +inf the last */
    const double fs[] = {0.0, 0.25, 0.999999, 1.0, 1.5, 2.0, 2.999, 3.0, 7.5, 1e300, HUGE_VAL, NAN};
    for (size_t k = 0; k < sizeof fs / sizeof fs[0]; k++) {
        const size_t want = isnan(fs[k]) ? 3 : (size_t)ev_fmin(floor(fs[k]), 3.0);
        CHECK(ev_cell_index(fs[k], 3) == want);
    }
    /* from a hint: the same cell whatever the hint, right or wrong, inside the table or past it */
    const double ats[] = {-0.5, 0.0, 0.05, 0.1, 0.3, 0.5, 0.89, 0.9, 0.95, 1.0, 2.0, NAN};
    for (size_t a = 0; a < sizeof ats / sizeof ats[0]; a++)
        for (size_t hint = 0; hint < 9; hint++)
            CHECK(ev_table_cell_from(xs, 7, ats[a], hint) == ev_table_cell(xs, 7, ats[a]));
    CHECK(ev_table_cell_from(xs, 7, 0.3, 2) == 2 && ev_table_cell_from(xs, 7, 0.3, 5) == 2);
    return CHECK_DONE();
}
