/*
 * srv_metrics.c - Prometheus text metrics: requests by route and status class, latency
 * histograms by route, queue depth, cache hits and misses by kind, jobs by state, simulations
 * run.
 * Thread-safety: the metrics mutex guards the counters.
 */
#include "srv.h"
#include "version.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double lat_bounds[SRV_LAT_BUCKETS] = {0.001, 0.002, 0.005, 0.01, 0.02, 0.05,
                                                   0.1,   0.2,   0.5,   1.0,  2.0,  5.0};

void srv_metrics_observe(srv_metrics *m, int route, int status, double seconds)
{
    const int cls = status >= 100 && status < 600 ? status / 100 - 1 : 5;
    pthread_mutex_lock(&m->lock);
    if (route >= 0 && route <= SRV_ROUTES_MAX) /* every route fits (srv_routes.c) */
        m->requests[route][cls]++;
    int b = 0;
    while (b < SRV_LAT_BUCKETS && seconds > lat_bounds[b])
        b++;
    if (route >= 0 && route <= SRV_ROUTES_MAX) {
        m->lat_count[route][b]++;
        m->lat_sum_s[route] += seconds;
    }
    pthread_mutex_unlock(&m->lock);
}

/* Appends printf-style text to a growing buffer. */
typedef struct sbuf {
    char *p;
    size_t len, cap;
} sbuf;

static void put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#include <stdarg.h>
static void put(sbuf *b, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        const int n = vsnprintf(b->p ? b->p + b->len : NULL, b->p ? b->cap - b->len : 0, fmt, ap);
        va_end(ap);
        if (n < 0)
            return;
        if (b->p && b->len + (size_t)n < b->cap) {
            b->len += (size_t)n;
            return;
        }
        const size_t cap = (b->cap + (size_t)n + 1) * 2;
        char *np = realloc(b->p, cap);
        if (!np)
            return;
        b->p = np;
        b->cap = cap;
    }
}

char *srv_metrics_text(srv_server *s)
{
    static const char *const classes[] = {"1xx", "2xx", "3xx", "4xx", "5xx", "other"};
    sbuf b = {0};
    size_t n_routes;
    const srv_route *routes = srv_routes(&n_routes);
    long hits, misses, entries, db_hits;
    size_t model_bytes = 0;
    srv_cache_counts(s->cache, &hits, &misses, &entries, &db_hits, &model_bytes);
    long job_counts[SRV_JOB_STATES];
    const size_t n_states = srv_jobs_counts(s, job_counts) ? SRV_JOB_STATES : 0;
    srv_metrics *m = &s->metrics;
    pthread_mutex_lock(&m->lock);
    put(&b, "# HELP evtorque_requests_total HTTP requests by route and status class.\n"
            "# TYPE evtorque_requests_total counter\n");
    for (size_t r = 0; r <= n_routes; r++)
        for (int c = 0; c < 6; c++)
            if (m->requests[r][c])
                put(&b, "evtorque_requests_total{route=\"%s\",status=\"%s\"} %ld\n",
                    r < n_routes ? routes[r].name : "other", classes[c], m->requests[r][c]);
    put(&b, "# HELP evtorque_request_seconds Request latency by route.\n"
            "# TYPE evtorque_request_seconds histogram\n");
    for (size_t r = 0; r <= n_routes; r++) {
        const char *name = r < n_routes ? routes[r].name : "other";
        long cum = 0;
        for (int i = 0; i <= SRV_LAT_BUCKETS; i++)
            cum += m->lat_count[r][i];
        if (!cum)
            continue;
        cum = 0;
        for (int i = 0; i <= SRV_LAT_BUCKETS; i++) {
            cum += m->lat_count[r][i];
            if (i < SRV_LAT_BUCKETS)
                put(&b, "evtorque_request_seconds_bucket{route=\"%s\",le=\"%g\"} %ld\n", name,
                    lat_bounds[i], cum);
            else
                put(&b, "evtorque_request_seconds_bucket{route=\"%s\",le=\"+Inf\"} %ld\n", name,
                    cum);
        }
        put(&b,
            "evtorque_request_seconds_sum{route=\"%s\"} %.6f\n"
            "evtorque_request_seconds_count{route=\"%s\"} %ld\n",
            name, m->lat_sum_s[r], name, cum);
    }
    put(&b,
        "# HELP evtorque_simulations_total Cycle simulations run (one per strategy).\n"
        "# TYPE evtorque_simulations_total counter\nevtorque_simulations_total %ld\n",
        m->simulations);
    put(&b,
        "# HELP evtorque_budget_timeouts_total Requests answered 504 past --budget-s.\n"
        "# TYPE evtorque_budget_timeouts_total counter\nevtorque_budget_timeouts_total %ld\n",
        m->timeouts);
    put(&b,
        "# HELP evtorque_hung_up_total Queued requests dropped because the client had gone.\n"
        "# TYPE evtorque_hung_up_total counter\nevtorque_hung_up_total %ld\n",
        m->hung_up);
    pthread_mutex_unlock(&m->lock);
    put(&b,
        "# HELP evtorque_queue_depth Requests waiting for a worker.\n# TYPE evtorque_queue_depth "
        "gauge\n"
        "evtorque_queue_depth %zu\n",
        srv_pool_depth(&s->pool));
    put(&b,
        "# HELP evtorque_cache_hits_total Model cache hits by kind: memory (models and map "
        "held), database (the map read from SQLite, the models rebuilt).\n"
        "# TYPE evtorque_cache_hits_total counter\n"
        "evtorque_cache_hits_total{kind=\"memory\"} %ld\n"
        "evtorque_cache_hits_total{kind=\"database\"} %ld\n"
        "# HELP evtorque_cache_misses_total Model cache misses by kind: built (models and "
        "map computed).\n"
        "# TYPE evtorque_cache_misses_total counter\n"
        "evtorque_cache_misses_total{kind=\"built\"} %ld\n"
        "# HELP evtorque_cache_entries Models held in memory.\n# TYPE evtorque_cache_entries "
        "gauge\n"
        "evtorque_cache_entries %ld\n"
        "# HELP evtorque_cache_model_bytes Bytes of the drivetrain models held in memory.\n"
        "# TYPE evtorque_cache_model_bytes gauge\nevtorque_cache_model_bytes %zu\n"
        "# HELP evtorque_cache_persistent 1 if the SQLite cache is in use.\n"
        "# TYPE evtorque_cache_persistent gauge\nevtorque_cache_persistent %d\n",
        hits - db_hits, db_hits, misses, entries, model_bytes,
        srv_cache_persistent(s->cache) ? 1 : 0);
    put(&b, "# HELP evtorque_jobs Stored jobs by state.\n# TYPE evtorque_jobs gauge\n");
    for (size_t i = 0; i < n_states; i++)
        put(&b, "evtorque_jobs{state=\"%s\"} %ld\n", srv_job_states[i], job_counts[i]);
    long write_errors = 0;
    char why[160];
    const bool writable = srv_cache_writable(s->cache, &write_errors, why, sizeof why);
    put(&b,
        "# HELP evtorque_cache_writable 1 if the last map store in SQLite succeeded.\n"
        "# TYPE evtorque_cache_writable gauge\nevtorque_cache_writable %d\n"
        "# HELP evtorque_cache_write_errors_total Map stores the database refused.\n"
        "# TYPE evtorque_cache_write_errors_total counter\nevtorque_cache_write_errors_total %ld\n",
        writable ? 1 : 0, write_errors);
    return b.p;
}
