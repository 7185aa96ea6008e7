/*
 * api_error.h - the error record of the JSON layer and its one table of codes: each code's
 * wire name, HTTP status and description. The HTTP status of an error comes from its code
 * here and nowhere else; the JSON Schema of errors and docs/api.md list the codes from this
 * table. Encoded as {"error": {"code", "message", "path"}} by CLI and daemon alike (the CLI
 * exits 2 for a 4xx code, 1 otherwise).
 * Also the check that an answer was built whole: cJSON's allocations are counted per thread.
 * Thread-safety: plain data; each request owns its own record; the allocation check is per
 * thread.
 */
#ifndef API_ERROR_H
#define API_ERROR_H

#include "ev.h"

#include <cjson/cJSON.h>
#include <stdbool.h>

/* X(enum, wire code, HTTP status, description). Appended only; never renumbered. */
#define API_ERROR_LIST(X)                                                                          \
    X(API_E_BAD_JSON, "bad_json", 400,                                                             \
      "the body or file is not valid JSON (line and column given)")                                \
    X(API_E_USAGE, "usage", 400, "a command-line argument is wrong (CLI only)")                    \
    X(API_E_IO, "io", 400, "an input file cannot be read (CLI only)")                              \
    X(API_E_UNAUTHORIZED, "unauthorized", 401, "the route needs the bearer token")                 \
    X(API_E_NOT_FOUND, "not_found", 404, "no such route, file, preset, cycle or job")              \
    X(API_E_METHOD_NOT_ALLOWED, "method_not_allowed", 405, "the route does not take this method")  \
    X(API_E_TOO_LARGE, "too_large", 413, "the body or input file is larger than the limit")        \
    X(API_E_UNSUPPORTED_MEDIA_TYPE, "unsupported_media_type", 415,                                 \
      "the body is not application/json")                                                          \
    X(API_E_WRONG_TYPE, "wrong_type", 422, "a field has the wrong JSON type or shape")             \
    X(API_E_MISSING, "missing", 422, "a required field is absent")                                 \
    X(API_E_OUT_OF_RANGE, "out_of_range", 422, "a number outside the field's bounds")              \
    X(API_E_INVALID_VALUE, "invalid_value", 422, "a value the field does not take")                \
    X(API_E_NOT_FINITE, "not_finite", 422, "a number that is not finite")                          \
    X(API_E_UNKNOWN_KEY, "unknown_key", 422, "a key the object does not have")                     \
    X(API_E_DUPLICATE_KEY, "duplicate_key", 422, "a key given twice in one object")                \
    X(API_E_DUPLICATE, "duplicate", 422, "an item listed twice")                                   \
    X(API_E_INCONSISTENT, "inconsistent", 422, "fields that contradict each other")                \
    X(API_E_CONFLICT, "conflict", 422, "two fields that cannot be given together")                 \
    X(API_E_SHAPE, "shape", 422, "arrays whose lengths do not match")                              \
    X(API_E_NOT_INCREASING, "not_increasing", 422, "an axis or time that does not increase")       \
    X(API_E_HOLE, "hole", 422, "a table with a missing cell")                                      \
    X(API_E_BAD_CSV, "bad_csv", 422, "a cycle's CSV text that cannot be read")                     \
    X(API_E_UNKNOWN_CYCLE, "unknown_cycle", 422, "no built-in cycle of that name")                 \
    X(API_E_UNKNOWN_PRESET, "unknown_preset", 422, "no preset of that name and kind")              \
    X(API_E_PRESET_LOOP, "preset_loop", 422, "presets that refer to each other")                   \
    X(API_E_NO_DRIVETRAIN, "no_drivetrain", 422, "the vehicle has no drivetrain")                  \
    X(API_E_TOO_MANY_STEPS, "too_many_steps", 422, "a simulation longer than the step limit")      \
    X(API_E_TOO_MANY, "too_many", 422, "more items than the request may have")                     \
    X(API_E_INFEASIBLE, "infeasible", 422, "no design or operating point meets the requirement")   \
    X(API_E_INVALID_JOB, "invalid_job", 422, "a job request that is not {\"specs\": [...]}")       \
    X(API_E_OUT_OF_MEMORY, "out_of_memory", 500, "the answer could not be built: out of memory")   \
    X(API_E_NOT_CONVERGED, "not_converged", 500, "a numerical method did not converge")            \
    X(API_E_INTERNAL, "internal", 500, "an internal error")                                        \
    X(API_E_BUSY, "busy", 503, "every worker is busy and the queue is full (Retry-After given)")   \
    X(API_E_NO_DATABASE, "no_database", 503, "jobs need the database, which is not available")     \
    X(API_E_TIMEOUT, "timeout", 504, "the request took longer than the daemon's time budget")      \
    X(API_E_TOO_MANY_JOBS, "too_many_jobs", 429, "the job queue is at its cap; retry later")       \
    X(API_E_STORAGE_FULL, "storage_full", 507,                                                     \
      "the stored jobs are at their byte cap; delete finished jobs")

typedef enum api_code {
    API_E_NONE = 0, /* no error recorded */
#define API_ERROR_ENUM(name, wire, http, desc) name,
    API_ERROR_LIST(API_ERROR_ENUM)
#undef API_ERROR_ENUM
        API_E_COUNT
} api_code;

typedef struct api_error {
    api_code code;
    int http;          /* api_code_http(code), kept for the reply */
    char path[256];    /* JSON Pointer, "" for the whole document */
    char message[512]; /* what was wrong, the value, what was expected */
    char partner[64];  /* the other field of a contradicting pair (a sibling of path), or "" */
} api_error;

/* The table's columns for a code ("internal" for codes outside it). */
const char *api_code_name(api_code c);
int api_code_http(api_code c);
const char *api_code_description(api_code c);

/* Fill err (may be NULL) and return -1, so callers can `return api_fail(...)`. */
int api_fail(api_error *err, api_code code, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Name the other field of a contradicting pair, so the error can be laid on the field the
 * user wrote (api_spec_decode). Returns -1. */
int api_fail_partner(api_error *err, const char *partner);

/* Turn a core error into an api_error at JSON Pointer path: EV_EINVAL invalid_value,
 * EV_ERANGE out_of_range, EV_EINFEASIBLE infeasible (422); EV_ENOMEM out_of_memory,
 * EV_ENOCONV not_converged (500). Returns -1. */
int api_fail_core(api_error *err, const char *path, const ev_err *e);

/* {"error": {...}}. Ownership: returns a new cJSON the caller deletes; NULL on no memory. */
cJSON *api_error_to_json(const api_error *err);

/* JSON Schema of the error answer, its code an enum of every code. Ownership: new cJSON. */
cJSON *api_error_schema(void);

/* Exit code of the CLI for an error: 2 for bad input (4xx), 1 otherwise. */
int api_error_exit_code(const api_error *err);

/* Install cJSON allocation hooks that count failures per thread (once, at program start). */
void api_json_hooks_install(void);
/* True if no cJSON allocation failed on this thread since the last call; resets the count.
 * An answer is checked with it once, after it is built and before it is sent. */
bool api_json_intact(void);
/* Attach item to object obj under key, to array arr, or in place of obj's key; on failure (no
 * memory, or obj NULL because its own creation failed) the item is deleted, so a builder never
 * leaks. Returns false then; the answer's check (api_json_intact) reports the failure. */
bool api_put(cJSON *obj, const char *key, cJSON *item);
bool api_push(cJSON *arr, cJSON *item);
bool api_replace(cJSON *obj, const char *key, cJSON *item);
/* api_put with a key that outlives obj (a literal, a static table's name), kept as it is, not
 * copied (cJSON_AddItemToObjectCS: an answer's hundreds of keys are no allocations); and the
 * number, object, array, bool and string items so put, the item returned (NULL on failure). */
bool api_put_cs(cJSON *obj, const char *key, cJSON *item);
cJSON *api_add_number(cJSON *obj, const char *key, double x);
cJSON *api_add_object(cJSON *obj, const char *key);
cJSON *api_add_array(cJSON *obj, const char *key);
cJSON *api_add_bool(cJSON *obj, const char *key, bool b);
cJSON *api_add_string(cJSON *obj, const char *key, const char *str);

/* The answer `built` checked once: an answer built while an allocation failed is deleted and
 * err says out_of_memory; NULL keeps the builder's error (out_of_memory if it set none).
 * Ownership: returns built or NULL. */
cJSON *api_json_checked(cJSON *built, api_error *err);
/* The unformatted JSON text of item, every number in its shortest round-trip form
 * (api_json.c); NULL for NULL, no memory or an item cJSON cannot print. Ownership: malloc'd,
 * freed with free() or cJSON_free(). */
char *api_json_print(const cJSON *item);
/* The same with with's value printed in place of the node target (a member or element of
 * item, its key kept), the tree itself untouched: a copy with one node changed, printed without
 * being built. */
char *api_json_print_with(const cJSON *item, const cJSON *target, const cJSON *with);
/* A double's shortest round-trip text ("null" if not finite); returns its length. */
size_t api_json_number(double d, char out[32]);
/* An array of n numbers v (api_json_number each), or with cols > 0 an array of n / cols rows of
 * cols numbers, as one raw node already printed: the same text api_json_print gives the nested
 * arrays, for the answers' large tables (a histogram's 256 bins) without a node per number.
 * NULL on no memory. */
cJSON *api_json_numbers(const double *v, size_t n, size_t cols);
/* Tests: make the n-th cJSON allocation from now on this thread fail (0: none). */
void api_json_fail_nth(unsigned long n);
/* Tests: true while that failure has not happened yet. */
bool api_json_fail_pending(void);

#endif
