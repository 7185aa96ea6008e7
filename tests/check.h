/*
 * check.h - the test harness: CHECK, CHECK_NEAR_REL, CHECK_NEAR_ABS print file:line, both
 * values and the difference on failure; CHECK_DONE() prints "N passed, N failed" and gives
 * the exit status.
 */
#ifndef CHECK_H
#define CHECK_H

#include <math.h>
#include <stdio.h>
#include <string.h>

static int check_passed, check_failed;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (cond) {                                                                                \
            check_passed++;                                                                        \
        } else {                                                                                   \
            check_failed++;                                                                        \
            printf("%s:%d: FAILED: %s\n", __FILE__, __LINE__, #cond);                              \
        }                                                                                          \
    } while (0)

#define CHECK_NEAR_REL(got, want, rtol)                                                            \
    do {                                                                                           \
        const double g_ = (got), w_ = (want);                                                      \
        if (fabs(g_ - w_) <= (rtol)*fabs(w_)) {                                                    \
            check_passed++;                                                                        \
        } else {                                                                                   \
            check_failed++;                                                                        \
            printf("%s:%d: FAILED: %s = %.12g, want %.12g (rel diff %.3g > %.3g)\n", __FILE__,     \
                   __LINE__, #got, g_, w_, fabs(g_ - w_) / fabs(w_), (double)(rtol));              \
        }                                                                                          \
    } while (0)

#define CHECK_NEAR_ABS(got, want, atol)                                                            \
    do {                                                                                           \
        const double g_ = (got), w_ = (want);                                                      \
        if (fabs(g_ - w_) <= (atol)) {                                                             \
            check_passed++;                                                                        \
        } else {                                                                                   \
            check_failed++;                                                                        \
            printf("%s:%d: FAILED: %s = %.12g, want %.12g (diff %.3g > %.3g)\n", __FILE__,         \
                   __LINE__, #got, g_, w_, fabs(g_ - w_), (double)(atol));                         \
        }                                                                                          \
    } while (0)

#define CHECK_DONE()                                                                               \
    (printf("%d passed, %d failed\n", check_passed, check_failed), check_failed ? 1 : 0)

#endif
