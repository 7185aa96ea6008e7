/*
 * srv.h - the daemon's shared types: the server state, replies, the route table, the worker
 * pool, jobs and metrics. Only srv_http.c sees libmicrohttpd.
 * Thread-safety: each shared structure keeps its lock beside what it guards.
 */
#ifndef SRV_H
#define SRV_H

#include "api_work.h"
#include "srv_cache.h"

#include <pthread.h>
#include <stdbool.h>
#include <stddef.h>

#define SRV_BODY_MAX        (1u << 20) /* largest request body, bytes (413 beyond) */
#define SRV_CONNECTIONS_MAX 512        /* connections the daemon accepts at once */
/* Requests the worker pool queues (503 beyond): as many as there can be connections, so a
 * request that got a connection waits its turn instead of being refused. */
#define SRV_QUEUE_MAX        SRV_CONNECTIONS_MAX
#define SRV_DRAIN_S          30          /* default --drain-s: in-flight work's time on SIGTERM */
#define SRV_SPECS_MAX        1000        /* specs in one job */
#define SRV_JOB_ID_LEN       32          /* hex digits of a job id: 128 random bits */
#define SRV_JOBS_ACTIVE_MAX  64          /* jobs queued or running (429 beyond) */
#define SRV_JOBS_BYTES_MAX   (256 << 20) /* requests and results of all stored jobs (507) */
#define SRV_JOB_RESULTS_MAX  (64 << 20)  /* one job's results; a result past it: its error */
#define SRV_JOBS_RETENTION_S (7 * 86400) /* finished jobs are deleted this long after */
#define SRV_JOBS_KEEP        1000        /* finished jobs kept at most (the oldest go first) */

typedef struct srv_reply {
    int status;
    char *body; /* malloc'd */
    size_t len;
    const char *content_type; /* static string */
    int cache;                /* -1 unknown, 0 miss, 1 hit (for the log) */
} srv_reply;

typedef struct srv_server srv_server;

/* A route handler: method and path matched, param is what follows a prefix route. */
typedef void (*srv_handler)(srv_server *s, const char *param, const char *body, size_t len,
                            srv_reply *out);

typedef struct srv_route {
    const char *method;
    const char *path;  /* exact, or a prefix ending in '/' when prefix is true */
    bool prefix;       /* path is a prefix; what follows is the handler's param */
    bool heavy;        /* runs in the worker pool */
    bool json_body;    /* needs Content-Type: application/json */
    bool private_data; /* answers with a user's data: behind the token for every method */
    bool query;        /* param is the query's offset and limit: "offset=N&limit=M" */
    bool stores;       /* stores a job: 429 and 507 besides the usual answers */
    srv_handler handler;
    const char *name; /* for metrics, and the OpenAPI operationId */
    /* The OpenAPI document's view of the route (srv_openapi.c): */
    const char *param;       /* a prefix route's path parameter, e.g. "name" */
    const char *summary;     /* one line */
    const char *request;     /* component schema of the JSON body */
    const char *answer;      /* component schema of the success answer */
    const char *answer_type; /* its media type; NULL: application/json */
    int status;              /* the success status; 0: 200 */
} srv_route;

/* The worker pool: a bounded queue of tasks run by N threads. */
typedef struct srv_task {
    void (*run)(void *arg);
    void *arg;
    struct srv_task *next;
} srv_task;

typedef struct srv_pool {
    pthread_mutex_t lock; /* guards every field below */
    pthread_cond_t work;
    srv_task *head, *tail;
    size_t n_tasks, max_tasks; /* submit refuses when n_tasks == max_tasks */
    size_t running;            /* tasks a worker is running */
    bool stopping;
    api_work workers; /* one long-running item per worker thread */
    size_t n_threads;
} srv_pool;

int srv_pool_start(srv_pool *p, size_t n_threads, size_t max_tasks);
/* false when the queue is full (the caller answers 503). */
bool srv_pool_submit(srv_pool *p, void (*run)(void *), void *arg);
size_t srv_pool_depth(srv_pool *p);
size_t srv_pool_busy(srv_pool *p); /* queued plus running */
void srv_pool_stop(srv_pool *p);   /* runs what is queued, then joins */

#define SRV_LAT_BUCKETS 12
#define SRV_ROUTES_MAX  32 /* routes the metrics count; srv_routes.c asserts the table fits */

typedef struct srv_metrics {
    pthread_mutex_t lock;                 /* guards every field below */
    long requests[SRV_ROUTES_MAX + 1][6]; /* route index (last: no route) x status class */
    long lat_count[SRV_ROUTES_MAX + 1][SRV_LAT_BUCKETS + 1]; /* per route, as requests */
    double lat_sum_s[SRV_ROUTES_MAX + 1];
    long simulations;
    long timeouts; /* pooled requests answered 504 past the budget */
    long hung_up;  /* queued requests dropped: the client had closed its connection */
} srv_metrics;

/* The HTTP layer's own state (srv_http.c). */
struct srv_request;
typedef struct srv_http_state {
    pthread_mutex_t wait_lock;   /* guards every request's holders and expiry, and pooled */
    struct srv_request *pooled;  /* requests handed to workers, for the watchdog */
    pthread_mutex_t flight_lock; /* guards in_flight */
    long in_flight;              /* requests between arrival and completion */
    pthread_mutex_t watch_lock;  /* guards watch_stop */
    pthread_cond_t watch_cond;
    bool watch_stop;
} srv_http_state;

struct srv_server {
    const char *static_dir; /* realpath of the static directory, or NULL */
    srv_cache *cache;
    srv_pool pool;
    srv_metrics metrics;
    pthread_mutex_t jobs_lock; /* guards jobs_wake, jobs_pending, stopping and jobs_exited */
    pthread_cond_t jobs_wake;
    bool jobs_pending; /* a job was queued since the runner last looked for one */
    bool stopping;
    bool jobs_exited; /* the runner has returned */
    pthread_t jobs_thread;
    bool jobs_running;
    char db_note[256];        /* why the database is not in use, if it is not */
    const char *token;        /* bearer token the POST routes require, or NULL */
    const char *cors_origin;  /* Access-Control-Allow-Origin, or NULL: no CORS */
    double budget_s;          /* a pooled request unanswered this long gets 504; 0: no budget */
    srv_http_state http;      /* set up and torn down by srv_http_serve */
    double drain_s;           /* SIGTERM: in-flight work gets this long, then 503 */
    long long jobs_bytes_max; /* requests and results of all stored jobs (507 beyond) */
    long jobs_keep;           /* finished jobs kept, newest first (--jobs-keep) */
    long jobs_keep_s;         /* a finished job is deleted this long after it was created */
    char *openapi_json;       /* the OpenAPI document, built once at start (srv_openapi) */
    bool abandoned;           /* work was still running at the drain deadline: exit at once */
};

const srv_route *srv_routes(size_t *n);
/* The route for a method and path, or NULL; *index its place in srv_routes(); *path_known
 * whether some route has this path (with another method: 405 rather than 404). */
const srv_route *srv_route_find(const char *method, const char *path, int *index, bool *path_known);
void srv_reply_json(srv_reply *r, int status, cJSON *body); /* takes ownership */
void srv_reply_error(srv_reply *r, const api_error *e);
void srv_metrics_observe(srv_metrics *m, int route, int status, double seconds);
char *srv_metrics_text(srv_server *s); /* malloc'd */
/* The OpenAPI 3.1 document of the routes (srv_openapi.c). Ownership: new cJSON. */
cJSON *srv_openapi(void);

int srv_jobs_start(srv_server *s);
/* A job was queued: the runner looks for it, now or as soon as it is done looking. */
void srv_jobs_wake(srv_server *s);
/* The runner's wait for work: returns at once when srv_jobs_wake was called since it last
 * returned (even before it was called), else when srv_jobs_wake or srv_jobs_stop is; false once
 * the server is stopping. */
bool srv_jobs_await(srv_server *s);
/* Stop the runner: it stops before its next spec (the job stays queued for the next start).
 * Waits until deadline (CLOCK_MONOTONIC seconds; 0: no limit; negative: does not wait); false
 * if it is still running then (a long spec or sweep): the thread is left to the process's
 * exit. */
bool srv_jobs_stop(srv_server *s, double deadline);
/* A stored job's states, as the jobs table holds them and the job routes answer them (a
 * finished job that DELETE removes answers "deleted" once). */
#define SRV_JOB_STATE_LIST(X)  X("queued") X("running") X("done") X("failed") X("cancelled")
#define SRV_JOB_STATE_COUNT(s) +1
#define SRV_JOB_STATES         (0 SRV_JOB_STATE_LIST(SRV_JOB_STATE_COUNT))
extern const char *const srv_job_states[SRV_JOB_STATES]; /* srv_jobs.c */

/* Stored jobs by state: counts[i] for srv_job_states[i]; false without a database. */
bool srv_jobs_counts(srv_server *s, long counts[SRV_JOB_STATES]);
void srv_jobs_post(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out);
void srv_jobs_get(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out);
void srv_jobs_list(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out);
void srv_jobs_delete(srv_server *s, const char *param, const char *body, size_t len,
                     srv_reply *out);

/* Serve the daemon until SIGTERM or SIGINT; returns the exit code. */
int srv_http_serve(srv_server *s, const char *bind_addr, int port, size_t workers,
                   bool allow_remote);

#endif
