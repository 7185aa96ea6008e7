/*
 * api_error.c - the error table, building and encoding api_error records, and the per-thread
 * count of failed cJSON allocations.
 * Thread-safety: reentrant; the counters are thread-local.
 */
#include "api_error.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#define API_ERROR_ROW(name, wire, http, desc) [name] = {wire, http, desc},
static const struct {
    const char *wire;
    int http;
    const char *description;
} codes[API_E_COUNT] = {API_ERROR_LIST(API_ERROR_ROW)};
#undef API_ERROR_ROW

static bool known(api_code c)
{
    return c > API_E_NONE && c < API_E_COUNT;
}

const char *api_code_name(api_code c)
{
    return known(c) ? codes[c].wire : codes[API_E_INTERNAL].wire;
}

int api_code_http(api_code c)
{
    return known(c) ? codes[c].http : 500;
}

const char *api_code_description(api_code c)
{
    return known(c) ? codes[c].description : codes[API_E_INTERNAL].description;
}

int api_fail(api_error *err, api_code code, const char *path, const char *fmt, ...)
{
    if (!err)
        return -1;
    err->code = known(code) ? code : API_E_INTERNAL;
    err->http = api_code_http(err->code);
    snprintf(err->path, sizeof err->path, "%s", path ? path : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    err->partner[0] = '\0';
    return -1;
}

int api_fail_partner(api_error *err, const char *partner)
{
    if (err)
        snprintf(err->partner, sizeof err->partner, "%s", partner);
    return -1;
}

int api_fail_core(api_error *err, const char *path, const ev_err *e)
{
    api_code c = API_E_INTERNAL;
    switch (e->code) {
    case EV_EINVAL:
        c = API_E_INVALID_VALUE;
        break;
    case EV_ERANGE:
        c = API_E_OUT_OF_RANGE;
        break;
    case EV_EINFEASIBLE:
        c = API_E_INFEASIBLE;
        break;
    case EV_ENOMEM:
        c = API_E_OUT_OF_MEMORY;
        break;
    case EV_ENOCONV:
        c = API_E_NOT_CONVERGED;
        break;
    case EV_OK:
    case EV_STATUS_COUNT:
        break;
    }
    return api_fail(err, c, path, "%s", e->message);
}

cJSON *api_error_to_json(const api_error *err)
{
    cJSON *root = cJSON_CreateObject();
    cJSON *e = cJSON_AddObjectToObject(root, "error");
    if (!e || !cJSON_AddStringToObject(e, "code", api_code_name(err->code)) ||
        !cJSON_AddStringToObject(e, "message", err->message) ||
        !cJSON_AddStringToObject(e, "path", err->path)) {
        cJSON_Delete(root);
        return NULL;
    }
    return root;
}

cJSON *api_error_schema(void)
{
    cJSON *s = cJSON_CreateObject();
    cJSON_AddStringToObject(s, "$schema", "https://json-schema.org/draft/2020-12/schema");
    cJSON_AddStringToObject(s, "$id", "evtorque/error.json");
    cJSON_AddStringToObject(s, "title", "error");
    cJSON_AddStringToObject(s, "type", "object");
    cJSON_AddFalseToObject(s, "additionalProperties");
    cJSON_AddItemToArray(cJSON_AddArrayToObject(s, "required"), cJSON_CreateString("error"));
    cJSON *e = cJSON_AddObjectToObject(cJSON_AddObjectToObject(s, "properties"), "error");
    cJSON_AddStringToObject(e, "type", "object");
    cJSON_AddFalseToObject(e, "additionalProperties");
    cJSON *req = cJSON_AddArrayToObject(e, "required");
    cJSON *props = cJSON_AddObjectToObject(e, "properties");
    static const char *const keys[] = {"code", "message", "path"};
    for (int k = 0; k < 3; k++) {
        cJSON_AddItemToArray(req, cJSON_CreateString(keys[k]));
        cJSON_AddStringToObject(cJSON_AddObjectToObject(props, keys[k]), "type", "string");
    }
    cJSON *code = cJSON_GetObjectItemCaseSensitive(props, "code");
    cJSON_AddStringToObject(code, "description",
                            "the error code; anyOf lists each with its HTTP status and meaning");
    cJSON *en = cJSON_AddArrayToObject(code, "enum"), *each = cJSON_AddArrayToObject(code, "anyOf");
    for (int c = API_E_NONE + 1; c < API_E_COUNT; c++) {
        api_push(en, cJSON_CreateString(codes[c].wire));
        cJSON *one = cJSON_CreateObject();
        cJSON_AddStringToObject(one, "const", codes[c].wire);
        cJSON_AddNumberToObject(one, "x-http-status", codes[c].http);
        cJSON_AddStringToObject(one, "description", codes[c].description);
        api_push(each, one);
    }
    cJSON_AddStringToObject(cJSON_GetObjectItemCaseSensitive(props, "path"), "description",
                            "JSON Pointer of the field at fault, \"\" for the whole document");
    return s;
}

int api_error_exit_code(const api_error *err)
{
    return (err->http >= 400 && err->http < 500) ? 2 : 1;
}

/* ---------- allocation check ---------- */

static _Thread_local unsigned long failures, fail_countdown;

static void *counting_malloc(size_t n)
{
    if (fail_countdown && --fail_countdown == 0) {
        failures++;
        return NULL;
    }
    void *p = malloc(n);
    if (!p)
        failures++;
    return p;
}

void api_json_hooks_install(void)
{
    cJSON_Hooks h = {counting_malloc, free};
    cJSON_InitHooks(&h);
}

bool api_json_intact(void)
{
    const bool ok = failures == 0;
    failures = 0;
    return ok;
}

bool api_put(cJSON *obj, const char *key, cJSON *item)
{
    if (obj && item && cJSON_AddItemToObject(obj, key, item))
        return true;
    cJSON_Delete(item);
    return false;
}

bool api_put_cs(cJSON *obj, const char *key, cJSON *item)
{
    if (obj && item && cJSON_AddItemToObjectCS(obj, key, item))
        return true;
    cJSON_Delete(item);
    return false;
}

static cJSON *put_cs(cJSON *obj, const char *key, cJSON *item)
{
    return api_put_cs(obj, key, item) ? item : NULL;
}

cJSON *api_add_number(cJSON *obj, const char *key, double x)
{
    return put_cs(obj, key, cJSON_CreateNumber(x));
}

cJSON *api_add_object(cJSON *obj, const char *key)
{
    return put_cs(obj, key, cJSON_CreateObject());
}

cJSON *api_add_array(cJSON *obj, const char *key)
{
    return put_cs(obj, key, cJSON_CreateArray());
}

cJSON *api_add_bool(cJSON *obj, const char *key, bool b)
{
    return put_cs(obj, key, cJSON_CreateBool(b));
}

cJSON *api_add_string(cJSON *obj, const char *key, const char *str)
{
    return put_cs(obj, key, cJSON_CreateString(str));
}

bool api_push(cJSON *arr, cJSON *item)
{
    if (arr && item && cJSON_AddItemToArray(arr, item))
        return true;
    cJSON_Delete(item);
    return false;
}

bool api_replace(cJSON *obj, const char *key, cJSON *item)
{
    if (obj && item && cJSON_ReplaceItemInObjectCaseSensitive(obj, key, item))
        return true;
    cJSON_Delete(item);
    return false;
}

cJSON *api_json_checked(cJSON *built, api_error *err)
{
    const bool intact = api_json_intact();
    if (intact && built)
        return built;
    cJSON_Delete(built);
    if (!intact || (err && err->code == API_E_NONE))
        api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory while building the answer");
    return NULL;
}

void api_json_fail_nth(unsigned long n)
{
    fail_countdown = n;
}

bool api_json_fail_pending(void)
{
    return fail_countdown != 0;
}
