/*
 * api_error.c - building and encoding api_error records.
 * Thread-safety: reentrant.
 */
#include "api_error.h"

#include <stdarg.h>
#include <stdio.h>

int api_fail(api_error *err, int http, const char *code, const char *path, const char *fmt, ...)
{
    if (!err)
        return -1;
    err->http = http;
    snprintf(err->code, sizeof err->code, "%s", code);
    snprintf(err->path, sizeof err->path, "%s", path ? path : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    return -1;
}

int api_fail_core(api_error *err, const char *path, const ev_err *e)
{
    const int http =
        (e->code == EV_EINVAL || e->code == EV_ERANGE || e->code == EV_EINFEASIBLE) ? 422 : 500;
    return api_fail(err, http, ev_status_code(e->code), path, "%s", e->message);
}

cJSON *api_error_to_json(const api_error *err)
{
    cJSON *root = cJSON_CreateObject();
    cJSON *e = cJSON_AddObjectToObject(root, "error");
    if (!e || !cJSON_AddStringToObject(e, "code", err->code) ||
        !cJSON_AddStringToObject(e, "message", err->message) ||
        !cJSON_AddStringToObject(e, "path", err->path)) {
        cJSON_Delete(root);
        return NULL;
    }
    return root;
}

int api_error_exit_code(const api_error *err)
{
    return (err->http >= 400 && err->http < 500) ? 2 : 1;
}
