/*
 * cyc.h - driving cycles: the standard speed-time traces built into the binary (generated at
 * build time from cycles/NAME.csv), user traces with optional grade, statistics and resampling.
 * Step convention (MODEL.md 5): step k spans [t_k, t_k+1]; distance = sum of mean speed * dt.
 * Units: SI (s, m/s, rad). Thread-safety: pure; built-in traces are immutable static data.
 */
#ifndef CYC_H
#define CYC_H

#include "ev.h"

#include <stddef.h>

/* A trace: n samples; arrays are borrowed (the built-ins point at static data). */
typedef struct cyc_trace {
    const char *name;        /* short name ("wltc_class3b"), or "user" */
    const char *title;       /* human title ("WLTC class 3b"), may be "" */
    size_t n;                /* number of samples, >= 2 */
    const double *time_s;    /* strictly increasing, starting at any time */
    const double *speed_m_s; /* >= 0 */
    const double *grade_rad; /* road grade angle per sample, or NULL for level road */
} cyc_trace;

typedef struct cyc_stats {
    double duration_s; /* last time - first time */
    double distance_m; /* trapezoid integral of speed */
    double max_speed_m_s;
    double mean_speed_m_s; /* distance / duration, stops included */
    double idle_s;         /* time in steps where both ends are at standstill */
    double max_accel_m_s2; /* largest step acceleration */
    double max_decel_m_s2; /* largest step deceleration, as a positive number */
} cyc_stats;

#define CYC_N_MAX     1000000u /* longest trace accepted, samples */
#define CYC_STILL_M_S 1e-6     /* below this a sample counts as standstill */

/* Number of built-in cycles. */
size_t cyc_builtin_count(void);
/* The i-th built-in cycle (i < cyc_builtin_count()), in a fixed order. */
const cyc_trace *cyc_builtin_at(size_t i);
/* The built-in cycle called name, or NULL. */
const cyc_trace *cyc_builtin_find(const char *name);

/* Check a user trace: n in [2, CYC_N_MAX], finite values, strictly increasing time, speed
 * >= 0 and below 500 km/h, |grade| below 45 degrees. EV_EINVAL names the array and index. */
ev_status cyc_trace_validate(const cyc_trace *c, ev_err *err);

/* Statistics of a valid trace. */
void cyc_stats_eval(const cyc_trace *c, cyc_stats *out);

/* Samples of the trace resampled at dt_s from its first time; the last sample falls on the
 * last time, so a step may be shorter than dt_s. 0 if dt_s is not positive or too small. */
size_t cyc_resample_count(const cyc_trace *c, double dt_s);

/* Linear resampling into caller arrays of cap >= cyc_resample_count() samples; grade_out
 * may be NULL (then out->grade_rad is NULL too). out borrows the arrays. */
ev_status cyc_resample(const cyc_trace *c, double dt_s, double *time_out, double *speed_out,
                       double *grade_out, size_t cap, cyc_trace *out, ev_err *err);

#endif
