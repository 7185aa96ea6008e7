/*
 * api_error.h - the error record of the JSON layer: an HTTP status, a machine code, a JSON
 * Pointer to the field at fault and a message naming the bad value and what was expected.
 * Encoded as {"error": {"code", "message", "path"}} by CLI and daemon alike.
 * Thread-safety: plain data; each request owns its own.
 */
#ifndef API_ERROR_H
#define API_ERROR_H

#include "ev.h"

#include <cjson/cJSON.h>

typedef struct api_error {
    int http;          /* 400 bad JSON, 422 invalid spec, 500 internal, ... */
    char code[32];     /* "bad_json", "invalid_spec", "unknown_key", ... */
    char path[256];    /* JSON Pointer, "" for the whole document */
    char message[512]; /* what was wrong, the value, what was expected */
} api_error;

/* Fill err (may be NULL) and return -1, so callers can `return api_fail(...)`. */
int api_fail(api_error *err, int http, const char *code, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/* Turn a core error into an api_error at JSON Pointer path (422 for EV_EINVAL/EV_ERANGE,
 * 500 otherwise); returns -1. */
int api_fail_core(api_error *err, const char *path, const ev_err *e);

/* {"error": {...}}. Ownership: returns a new cJSON the caller deletes; NULL on no memory. */
cJSON *api_error_to_json(const api_error *err);

/* Exit code of the CLI for an error: 2 for bad input (4xx), 1 otherwise. */
int api_error_exit_code(const api_error *err);

#endif
