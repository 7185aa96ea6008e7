/*
 * srv_jobs.c - batch jobs: POST /api/v1/jobs {"specs": [...]} -> 202 {"id"}; a runner thread
 * simulates them in order and stores the results in SQLite; GET /api/v1/jobs/ID gives status,
 * progress and results; GET /api/v1/jobs lists them newest first, paged; DELETE
 * /api/v1/jobs/ID cancels a queued or running job and deletes a finished one. Jobs survive a
 * restart: one that was running is queued again. Ids are 128 random bits (32 hex digits).
 * Bounds: SRV_JOBS_ACTIVE_MAX queued or running (429 beyond), --jobs-max-mb stored
 * (507 beyond), SRV_JOB_RESULTS_MAX of results per job (a spec's result past it is replaced
 * by its error, in place), finished jobs kept SRV_JOBS_RETENTION_S.
 * Thread-safety: the database through the cache's lock; jobs_lock guards the wake-up.
 */
#define _GNU_SOURCE /* getrandom */
#include "api_sim.h"
#include "api_size.h"
#include "srv.h"

#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>

static void fail(srv_reply *out, api_code code, const char *msg)
{
    api_error e;
    api_fail(&e, code, "", "%s", msg);
    srv_reply_error(out, &e);
}

/* A new job id: 128 bits from the kernel's random source, as 32 lowercase hex digits. */
static bool new_id(char out[SRV_JOB_ID_LEN + 1])
{
    unsigned char b[SRV_JOB_ID_LEN / 2];
    if (getrandom(b, sizeof b, 0) != (ssize_t)sizeof b)
        return false;
    for (size_t i = 0; i < sizeof b; i++)
        snprintf(out + 2 * i, 3, "%02x", b[i]);
    return true;
}

static bool valid_id(const char *p)
{
    if (!p || strlen(p) != SRV_JOB_ID_LEN)
        return false;
    for (; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f')))
            return false;
    return true;
}

/* Finished jobs past the retention time (--jobs-keep-days), and beyond the newest
 * --jobs-keep finished ones, are deleted. Called with the database lock held. */
static void expire(const srv_server *s, sqlite3 *db)
{
    if (!db)
        return;
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db,
                           "DELETE FROM jobs WHERE status IN ('done', 'failed', 'cancelled') AND "
                           "(created < CAST(strftime('%s','now') AS INTEGER) - ?1 OR id NOT IN "
                           "(SELECT id FROM jobs WHERE status IN ('done', 'failed', "
                           "'cancelled') ORDER BY id DESC LIMIT ?2))",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_int64(st, 1, s->jobs_keep_s > 0 ? s->jobs_keep_s : SRV_JOBS_RETENTION_S) ==
            SQLITE_OK &&
        sqlite3_bind_int64(st, 2, s->jobs_keep > 0 ? s->jobs_keep : SRV_JOBS_KEEP) == SQLITE_OK)
        sqlite3_step(st);
    sqlite3_finalize(st);
}

/* Jobs queued or running, and the bytes all stored jobs take; false when it cannot be read. */
static bool usage(sqlite3 *db, long long *active, long long *bytes)
{
    sqlite3_stmt *st = NULL;
    const bool ok =
        sqlite3_prepare_v2(db,
                           "SELECT (SELECT count(*) FROM jobs WHERE status IN ('queued', "
                           "'running')), (SELECT COALESCE(SUM(length(request) + "
                           "COALESCE(length(results), 0)), 0) FROM jobs)",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW;
    if (ok) {
        *active = sqlite3_column_int64(st, 0);
        *bytes = sqlite3_column_int64(st, 1);
    }
    sqlite3_finalize(st);
    return ok;
}

void srv_jobs_post(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out)
{
    (void)param;
    api_error e = {0};
    cJSON *doc = api_json_parse(body, len, &e);
    if (!doc) {
        srv_reply_error(out, &e);
        return;
    }
    const cJSON *specs = cJSON_GetObjectItemCaseSensitive(doc, "specs");
    const cJSON *sweep = cJSON_GetObjectItemCaseSensitive(doc, "sweep");
    const int n = sweep ? 1 : cJSON_GetArraySize(specs);
    if (!cJSON_IsObject(doc) || (sweep ? !cJSON_IsObject(sweep) || specs
                                       : !cJSON_IsArray(specs) || n < 1 || n > SRV_SPECS_MAX)) {
        cJSON_Delete(doc);
        api_fail(&e, API_E_INVALID_JOB, sweep ? "/sweep" : "/specs",
                 sweep ? "/sweep: expected a sizing request with a \"sweep\" (and no specs)"
                       : "/specs: expected an array of 1 to %d specs, or {\"sweep\": REQUEST}",
                 SRV_SPECS_MAX);
        srv_reply_error(out, &e);
        return;
    }
    sqlite3 *db = srv_cache_db(s->cache);
    if (!db) {
        cJSON_Delete(doc);
        fail(out, API_E_NO_DATABASE, "jobs need the database, which is not available");
        return;
    }
    /* Stored as {"specs": [...]} or {"sweep": {...}}: the runner tells them apart. */
    char *text = api_json_print(doc);
    cJSON_Delete(doc);
    char id[SRV_JOB_ID_LEN + 1];
    if (!text || !new_id(id)) {
        cJSON_free(text);
        fail(out, API_E_INTERNAL, "the job could not be given an id");
        return;
    }
    api_code refused = API_E_NONE;
    long long active = 0, bytes = 0;
    const size_t text_len = strlen(text);
    bool stored = false;
    srv_cache_db_lock(s->cache);
    expire(s, db);
    if (!usage(db, &active, &bytes))
        refused = API_E_NO_DATABASE;
    else if (active >= SRV_JOBS_ACTIVE_MAX)
        refused = API_E_TOO_MANY_JOBS;
    else if (bytes + (long long)text_len > s->jobs_bytes_max)
        refused = API_E_STORAGE_FULL;
    sqlite3_stmt *st = NULL;
    if (!refused &&
        sqlite3_prepare_v2(db,
                           "INSERT INTO jobs (status, request, total, public_id) "
                           "VALUES ('queued', ?1, ?2, ?3)",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, text, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_bind_int(st, 2, n) == SQLITE_OK &&
        sqlite3_bind_text(st, 3, id, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_DONE)
        stored = true;
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    cJSON_free(text);
    if (refused == API_E_TOO_MANY_JOBS) {
        api_fail(&e, refused, "", "%lld jobs are queued or running; at most %d: retry later",
                 active, SRV_JOBS_ACTIVE_MAX);
        srv_reply_error(out, &e);
        return;
    }
    if (refused == API_E_STORAGE_FULL) {
        api_fail(&e, refused, "",
                 "the stored jobs take %lld bytes and this one %zu; at most %lld "
                 "(--jobs-max-mb): delete finished jobs (DELETE /api/v1/jobs/ID) or wait for "
                 "them to expire",
                 bytes, text_len, s->jobs_bytes_max);
        srv_reply_error(out, &e);
        return;
    }
    if (!stored) {
        fail(out, API_E_NO_DATABASE, "the job could not be stored");
        return;
    }
    srv_jobs_wake(s);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "id", id);
    cJSON_AddStringToObject(o, "status", "queued");
    cJSON_AddNumberToObject(o, "total", n);
    srv_reply_json(out, 202, o);
}

#define SRV_JOB_STATE_NAME(s) s,
const char *const srv_job_states[SRV_JOB_STATES] = {SRV_JOB_STATE_LIST(SRV_JOB_STATE_NAME)};

bool srv_jobs_counts(srv_server *s, long counts[SRV_JOB_STATES])
{
    for (size_t i = 0; i < SRV_JOB_STATES; i++)
        counts[i] = 0;
    sqlite3 *db = srv_cache_db(s->cache);
    if (!db)
        return false;
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "SELECT status, count(*) FROM jobs GROUP BY status", -1, &st,
                           NULL) == SQLITE_OK)
        while (sqlite3_step(st) == SQLITE_ROW)
            for (size_t i = 0; i < SRV_JOB_STATES; i++)
                if (!strcmp((const char *)sqlite3_column_text(st, 0), srv_job_states[i]))
                    counts[i] = sqlite3_column_int64(st, 1);
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    return true;
}

/* The job's fields with its stored results text spliced in as is: the results (up to
 * SRV_JOB_RESULTS_MAX) are never parsed into a tree on the HTTP thread. */
void srv_jobs_get(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out)
{
    (void)body, (void)len;
    sqlite3 *db = srv_cache_db(s->cache);
    if (!valid_id(param) || !db) {
        fail(out, API_E_NOT_FOUND, "no such job");
        return;
    }
    cJSON *o = NULL;
    char *results = NULL;
    size_t results_len = 0;
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db,
                           "SELECT status, done, total, results, created FROM jobs "
                           "WHERE public_id = ?1",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, param, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
        o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "id", param);
        cJSON_AddStringToObject(o, "status", (const char *)sqlite3_column_text(st, 0));
        const int done = sqlite3_column_int(st, 1), total = sqlite3_column_int(st, 2);
        cJSON_AddNumberToObject(o, "done", done);
        cJSON_AddNumberToObject(o, "total", total);
        cJSON_AddNumberToObject(o, "progress", total ? (double)done / total : 0.0);
        cJSON_AddNumberToObject(o, "created", (double)sqlite3_column_int64(st, 4));
        const char *res = (const char *)sqlite3_column_text(st, 3);
        if (res) { /* written by the runner: a JSON array, checked when it was built */
            results_len = (size_t)sqlite3_column_bytes(st, 3);
            results = malloc(results_len);
            if (results)
                memcpy(results, res, results_len);
        }
    }
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    if (!o) {
        fail(out, API_E_NOT_FOUND, "no such job");
        return;
    }
    srv_reply_json(out, 200, o);
    if (results && out->status == 200) { /* {...} -> {...,"results":[...]} */
        static const char key[] = ",\"results\":";
        const size_t head = out->len - 1, n = head + sizeof key - 1 + results_len + 2;
        char *b = realloc(out->body, n);
        if (b) {
            memcpy(b + head, key, sizeof key - 1);
            memcpy(b + head + sizeof key - 1, results, results_len);
            b[n - 2] = '}';
            b[n - 1] = '\0';
            out->body = b;
            out->len = n - 1;
        } else {
            free(out->body);
            fail(out, API_E_OUT_OF_MEMORY, "the job's results do not fit in memory");
        }
    }
    free(results);
}

/* param: "offset=N&limit=M" from the query (srv_http.c); limit 1..100, default 20. */
void srv_jobs_list(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out)
{
    (void)body, (void)len;
    long offset = 0, limit = 20;
    if (param && sscanf(param, "offset=%ld&limit=%ld", &offset, &limit) != 2) {
        offset = 0;
        limit = 20;
    }
    if (offset < 0 || limit < 1 || limit > 100) {
        api_error e;
        api_fail(&e, API_E_OUT_OF_RANGE, "limit",
                 "offset must be >= 0 and limit 1 to 100 (got offset %ld, limit %ld)", offset,
                 limit);
        srv_reply_error(out, &e);
        return;
    }
    sqlite3 *db = srv_cache_db(s->cache);
    if (!db) {
        fail(out, API_E_NO_DATABASE, "jobs need the database, which is not available");
        return;
    }
    cJSON *o = cJSON_CreateObject(), *jobs = cJSON_AddArrayToObject(o, "jobs");
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db,
                           "SELECT public_id, status, done, total, created FROM jobs "
                           "ORDER BY id DESC LIMIT ?1 OFFSET ?2",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_int64(st, 1, limit) == SQLITE_OK &&
        sqlite3_bind_int64(st, 2, offset) == SQLITE_OK) {
        while (sqlite3_step(st) == SQLITE_ROW) {
            cJSON *j = cJSON_CreateObject();
            cJSON_AddStringToObject(j, "id", (const char *)sqlite3_column_text(st, 0));
            cJSON_AddStringToObject(j, "status", (const char *)sqlite3_column_text(st, 1));
            cJSON_AddNumberToObject(j, "done", sqlite3_column_int(st, 2));
            cJSON_AddNumberToObject(j, "total", sqlite3_column_int(st, 3));
            cJSON_AddNumberToObject(j, "created", (double)sqlite3_column_int64(st, 4));
            api_push(jobs, j);
        }
    }
    sqlite3_finalize(st);
    long long count = 0;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM jobs", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        count = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    cJSON_AddNumberToObject(o, "total", (double)count);
    cJSON_AddNumberToObject(o, "offset", (double)offset);
    cJSON_AddNumberToObject(o, "limit", (double)limit);
    srv_reply_json(out, 200, o);
}

/* A queued or running job is cancelled (the runner stops before its next spec and keeps the
 * results so far); a finished one is deleted. */
void srv_jobs_delete(srv_server *s, const char *param, const char *body, size_t len, srv_reply *out)
{
    (void)body, (void)len;
    sqlite3 *db = srv_cache_db(s->cache);
    if (!valid_id(param) || !db) {
        fail(out, API_E_NOT_FOUND, "no such job");
        return;
    }
    const char *now = NULL;
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db,
                           "UPDATE jobs SET status = 'cancelled' WHERE public_id = ?1 AND "
                           "status IN ('queued', 'running')",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, param, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_DONE && sqlite3_changes(db) > 0)
        now = "cancelled";
    sqlite3_finalize(st);
    st = NULL;
    if (!now &&
        sqlite3_prepare_v2(db, "DELETE FROM jobs WHERE public_id = ?1", -1, &st, NULL) ==
            SQLITE_OK &&
        sqlite3_bind_text(st, 1, param, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_DONE && sqlite3_changes(db) > 0)
        now = "deleted";
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    if (!now) {
        fail(out, API_E_NOT_FOUND, "no such job");
        return;
    }
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "id", param);
    cJSON_AddStringToObject(o, "status", now);
    srv_reply_json(out, 200, o);
}

/* The specs of a job taken at once (between them a job's progress is stored and a DELETE seen),
 * stepped together where they can be. */
#define JOB_SPECS_AT_ONCE 2

/* Up to JOB_SPECS_AT_ONCE consecutive specs of a job from sp on (n of them): each one's
 * simulate result, or its error object, into r[]; stepped together where they can be
 * (api_simulate_some). */
static void run_specs(srv_server *s, const cJSON *sp, size_t n, cJSON **r)
{
    api_spec decoded[JOB_SPECS_AT_ONCE];
    api_models m[JOB_SPECS_AT_ONCE];
    const api_spec *ds[JOB_SPECS_AT_ONCE] = {0};
    const api_models *ms[JOB_SPECS_AT_ONCE] = {0};
    api_error e[JOB_SPECS_AT_ONCE];
    bool parsed[JOB_SPECS_AT_ONCE];
    for (size_t i = 0; i < n; i++, sp = sp->next) {
        e[i] = (api_error){0};
        bool hit = false;
        parsed[i] = api_spec_decode(sp, &decoded[i], &e[i]) == 0;
        ds[i] = parsed[i] && srv_cache_get(s->cache, &decoded[i], api_spec_needs_map(&decoded[i]),
                                           &m[i], &hit, &e[i]) == 0
                    ? &decoded[i]
                    : NULL;
        ms[i] = &m[i];
    }
    api_simulate_some(ds, ms, n, r, e);
    for (size_t i = 0; i < n; i++) {
        if (ds[i])
            srv_cache_release(s->cache, &m[i]);
        if (parsed[i])
            api_spec_free(&decoded[i]);
        if (!r[i])
            r[i] = api_error_to_json(&e[i]);
    }
}

static bool exec_update(srv_server *s, const char *sql, long long id, int done, const char *text)
{
    sqlite3 *db = srv_cache_db(s->cache);
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    bool ok = sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK &&
              sqlite3_bind_int64(st, 1, id) == SQLITE_OK &&
              sqlite3_bind_int(st, 2, done) == SQLITE_OK &&
              (!text || sqlite3_bind_text(st, 3, text, -1, SQLITE_STATIC) == SQLITE_OK) &&
              sqlite3_step(st) == SQLITE_DONE;
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    return ok;
}

/* The oldest queued job, marked running; its request text (malloc'd) or NULL. */
static char *next_job(srv_server *s, long long *id)
{
    sqlite3 *db = srv_cache_db(s->cache);
    char *req = NULL;
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(
            db, "SELECT id, request FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1", -1, &st,
            NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
        *id = sqlite3_column_int64(st, 0);
        req = strdup((const char *)sqlite3_column_text(st, 1));
    }
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    if (req)
        exec_update(s, "UPDATE jobs SET status = 'running', done = ?2 WHERE id = ?1", *id, 0, NULL);
    return req;
}

void srv_jobs_wake(srv_server *s)
{
    pthread_mutex_lock(&s->jobs_lock);
    s->jobs_pending = true;
    pthread_cond_signal(&s->jobs_wake);
    pthread_mutex_unlock(&s->jobs_lock);
}

/* The flag, not the signal, says a job came: a job queued after next_job looked and before this
 * wait began set it, and the runner looks again at once. It is cleared before that look, which
 * sees the job that set it. */
bool srv_jobs_await(srv_server *s)
{
    pthread_mutex_lock(&s->jobs_lock);
    while (!s->jobs_pending && !s->stopping)
        pthread_cond_wait(&s->jobs_wake, &s->jobs_lock);
    s->jobs_pending = false;
    const bool go_on = !s->stopping;
    pthread_mutex_unlock(&s->jobs_lock);
    return go_on;
}

static bool stopping(srv_server *s)
{
    pthread_mutex_lock(&s->jobs_lock);
    const bool stop = s->stopping;
    pthread_mutex_unlock(&s->jobs_lock);
    return stop;
}

/* Whether a DELETE has cancelled the job since it started. */
static bool cancelled(srv_server *s, long long id)
{
    sqlite3 *db = srv_cache_db(s->cache);
    bool yes = false;
    srv_cache_db_lock(s->cache);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "SELECT status FROM jobs WHERE id = ?1", -1, &st, NULL) ==
            SQLITE_OK &&
        sqlite3_bind_int64(st, 1, id) == SQLITE_OK) {
        const int rc = sqlite3_step(st);
        yes = rc == SQLITE_DONE || /* deleted meanwhile */
              (rc == SQLITE_ROW && strcmp((const char *)sqlite3_column_text(st, 0), "running"));
    }
    sqlite3_finalize(st);
    srv_cache_db_unlock(s->cache);
    return yes;
}

/* The results array's text, grown one result at a time up to SRV_JOB_RESULTS_MAX. */
typedef struct results_text {
    char *buf;
    size_t len, cap;
    bool broken; /* out of memory: the job fails */
} results_text;

static void text_add(results_text *t, const char *piece)
{
    const size_t n = strlen(piece);
    if (t->broken)
        return;
    if (t->len + n + 3 > t->cap) {
        const size_t cap = (t->len + n + 3) * 2;
        char *b = realloc(t->buf, cap);
        if (!b) {
            t->broken = true;
            return;
        }
        t->buf = b;
        t->cap = cap;
    }
    const char sep = t->len ? ',' : '[';
    t->buf[t->len++] = sep;
    memcpy(t->buf + t->len, piece, n);
    t->len += n;
    t->buf[t->len] = '\0';
}

/* One result, in place: its text when it fits the job's results cap, else its error. */
static void add_result(results_text *t, cJSON *r, int index)
{
    char *text = r ? api_json_print(r) : NULL;
    cJSON_Delete(r);
    api_error e = {0};
    if (!text)
        api_fail(&e, API_E_OUT_OF_MEMORY, "", "spec %d: its result could not be printed", index);
    else if (t->len + strlen(text) > SRV_JOB_RESULTS_MAX)
        api_fail(&e, API_E_TOO_LARGE, "",
                 "spec %d: its result (%zu bytes) would take the job's results past %d bytes "
                 "(turn traces off or thin them with trace_interval_s)",
                 index, strlen(text), SRV_JOB_RESULTS_MAX);
    if (e.code) {
        cJSON_free(text);
        cJSON *ej = api_error_to_json(&e);
        text = ej ? api_json_print(ej) : NULL;
        cJSON_Delete(ej);
    }
    text_add(t, text ? text : "null");
    t->broken = t->broken || !text;
    cJSON_free(text);
}

static void finish(srv_server *s, long long id, int done, results_text *t, bool stopped)
{
    const char *text = NULL; /* text_add keeps room for the closing bracket */
    if (!t->broken && t->buf) {
        t->buf[t->len] = ']';
        t->buf[t->len + 1] = '\0';
        text = t->buf;
    } else if (!t->broken) {
        text = "[]";
    }
    const char *sql = stopped ? "UPDATE jobs SET done = ?2, results = ?3 WHERE id = ?1"
                              : "UPDATE jobs SET status = 'done', done = ?2, results = ?3 "
                                "WHERE id = ?1 AND status = 'running'";
    if (!text || !exec_update(s, sql, id, done, text))
        exec_update(s, "UPDATE jobs SET status = 'failed', done = ?2, results = ?3 WHERE id = ?1",
                    id, done,
                    "[{\"error\":{\"code\":\"out_of_memory\",\"message\":\"the job's "
                    "results could not be built or stored\",\"path\":\"\"}}]");
    free(t->buf);
    srv_cache_db_lock(s->cache);
    expire(s, srv_cache_db(s->cache));
    srv_cache_db_unlock(s->cache);
}

/* A sweep job's progress: its points done of all, stored as the job's done / total. */
typedef struct sweep_progress {
    srv_server *s;
    long long id;
    int done;
} sweep_progress;

static void on_sweep_point(void *ctx, size_t done, size_t total)
{
    sweep_progress *p = ctx;
    char t[32];
    snprintf(t, sizeof t, "%zu", total);
    p->done = (int)done;
    exec_update(p->s, "UPDATE jobs SET done = ?2, total = CAST(?3 AS INTEGER) WHERE id = ?1", p->id,
                p->done, t);
}

static void *runner(void *arg)
{
    srv_server *s = arg;
    while (!stopping(s)) {
        long long id = 0;
        char *req = next_job(s, &id);
        if (!req) {
            if (!srv_jobs_await(s))
                break; /* stopping */
            continue;
        }
        cJSON *job = cJSON_Parse(req);
        free(req);
        const cJSON *specs = cJSON_GetObjectItemCaseSensitive(job, "specs");
        const cJSON *sweep = cJSON_GetObjectItemCaseSensitive(job, "sweep");
        results_text results = {0};
        int done = 0;
        bool interrupted = false, stopped = false;
        if (sweep) { /* one sizing sweep: its result is the job's only result */
            char *text = api_json_print(sweep);
            api_error e = {0};
            sweep_progress prog = {s, id, 0};
            cJSON *r =
                text ? api_size_sweep(text, strlen(text), 1, on_sweep_point, &prog, &e) : NULL;
            cJSON_free(text);
            add_result(&results, r ? r : api_error_to_json(&e), 0);
            done = prog.done > 0 ? prog.done : 1; /* the points done; 1 for a sweep refused */
        }
        for (const cJSON *sp = specs ? specs->child : NULL; sp;) {
            if (stopping(s)) { /* left running: the next start queues it again */
                interrupted = true;
                break;
            }
            if (cancelled(s, id)) { /* DELETE: keep what is done */
                stopped = true;
                break;
            }
            size_t n = 0;
            const cJSON *first = sp;
            for (; sp && n < JOB_SPECS_AT_ONCE; sp = sp->next)
                n++;
            cJSON *r[JOB_SPECS_AT_ONCE] = {0};
            run_specs(s, first, n, r);
            for (size_t i = 0; i < n; i++) {
                add_result(&results, r[i], done);
                exec_update(s, "UPDATE jobs SET done = ?2 WHERE id = ?1", id, ++done, NULL);
            }
        }
        if (!interrupted)
            finish(s, id, done, &results, stopped || cancelled(s, id));
        else
            free(results.buf);
        cJSON_Delete(job);
    }
    pthread_mutex_lock(&s->jobs_lock);
    s->jobs_exited = true;
    pthread_mutex_unlock(&s->jobs_lock);
    return NULL;
}

int srv_jobs_start(srv_server *s)
{
    pthread_mutex_init(&s->jobs_lock, NULL);
    pthread_cond_init(&s->jobs_wake, NULL);
    s->jobs_pending = false; /* the first look finds the jobs queued before the start */
    s->stopping = false;
    s->jobs_exited = false;
    sqlite3 *db = srv_cache_db(s->cache);
    if (!db)
        return 0;
    srv_cache_db_lock(s->cache); /* a job cut short by a stop or a crash runs again */
    sqlite3_exec(db, "UPDATE jobs SET status = 'queued', done = 0 WHERE status = 'running'", NULL,
                 NULL, NULL);
    srv_cache_db_unlock(s->cache);
    s->jobs_running = pthread_create(&s->jobs_thread, NULL, runner, s) == 0;
    return s->jobs_running ? 0 : -1;
}

static double monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

bool srv_jobs_stop(srv_server *s, double deadline)
{
    pthread_mutex_lock(&s->jobs_lock);
    s->stopping = true;
    pthread_cond_broadcast(&s->jobs_wake);
    pthread_mutex_unlock(&s->jobs_lock);
    if (!s->jobs_running)
        return true;
    if (deadline < 0.0) /* only told */
        return false;
    for (;;) { /* the runner says when it has returned; then the join is immediate */
        pthread_mutex_lock(&s->jobs_lock);
        const bool exited = s->jobs_exited;
        pthread_mutex_unlock(&s->jobs_lock);
        if (exited || deadline == 0.0)
            break;
        if (monotonic_s() >= deadline)
            return false;
        nanosleep(&(struct timespec){0, 10 * 1000 * 1000}, NULL);
    }
    pthread_join(s->jobs_thread, NULL);
    s->jobs_running = false;
    return true;
}
