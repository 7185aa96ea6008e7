/*
 * api_decode.c - the table-driven object decoder and schema builder of api_decode.h.
 * Thread-safety: reentrant.
 */
#include "api_decode.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

const char *api_path_join(char *buf, size_t cap, const char *path, const char *key)
{
    size_t n = strlen(path);
    if (n + 2 > cap)
        n = cap - 2;
    memcpy(buf, path, n);
    buf[n++] = '/';
    /* the key's first run without '~' or '/' as it is (most keys are all of it), then the rest
     * escaped character by character, each while n + 3 < cap */
    const size_t run = strcspn(key, "~/"), room = n + 3 < cap ? cap - 3 - n : 0;
    const size_t plain = run < room ? run : room;
    memcpy(buf + n, key, plain);
    n += plain;
    for (const char *k = key + plain; *k && n + 3 < cap; k++) {
        if (*k == '~' || *k == '/') {
            buf[n++] = '~';
            buf[n++] = *k == '~' ? '0' : '1';
        } else {
            buf[n++] = *k;
        }
    }
    buf[n < cap ? n : cap - 1] = '\0';
    return buf;
}

const char *api_path_index(char *buf, size_t cap, const char *path, size_t index)
{
    snprintf(buf, cap, "%s/%zu", path, index);
    return buf;
}

const char *api_value_repr(const cJSON *item, char *buf, size_t cap)
{
    char *s = item ? api_json_print(item) : NULL;
    if (!s) {
        snprintf(buf, cap, "%s", item ? "(unprintable)" : "(missing)");
        return buf;
    }
    if (strlen(s) > 48)
        snprintf(buf, cap, "%.45s...", s);
    else
        snprintf(buf, cap, "%s", s);
    cJSON_free(s);
    return buf;
}

int api_get_number(const cJSON *item, const char *path, double lo, double hi, double *out,
                   api_error *err)
{
    char v[64];
    if (!cJSON_IsNumber(item))
        return api_fail(err, API_E_WRONG_TYPE, path, "%s: got %s, expected a number", path,
                        api_value_repr(item, v, sizeof v));
    const double x = item->valuedouble;
    if (!isfinite(x))
        return api_fail(err, API_E_NOT_FINITE, path,
                        "%s: number is not finite, expected a "
                        "finite number",
                        path);
    if (x < lo || x > hi) {
        char a[32], l[32], h[32];
        api_json_number(x, a), api_json_number(lo, l), api_json_number(hi, h);
        return api_fail(err, API_E_OUT_OF_RANGE, path, "%s: %s is outside [%s, %s]", path, a, l, h);
    }
    *out = x;
    return 0;
}

static int check_bounds(const api_fdesc *f, double x, const char *path, api_error *err)
{
    const bool below = f->lo_open ? !(x > f->lo) : !(x >= f->lo);
    const bool above = f->hi_open ? !(x < f->hi) : !(x <= f->hi);
    if (below || above) { /* the bounds exactly as the schema states them */
        char a[32], l[32], h[32];
        api_json_number(x, a), api_json_number(f->lo, l), api_json_number(f->hi, h);
        return api_fail(err, API_E_OUT_OF_RANGE, path, "%s: %s is outside %c%s, %s%c", path, a,
                        f->lo_open ? '(' : '[', l, h, f->hi_open ? ')' : ']');
    }
    return 0;
}

static int decode_scalar(const api_fdesc *f, const cJSON *item, char *m, const char *path,
                         cJSON **norm, api_error *err)
{
    char v[64];
    switch (f->type) {
    case API_F_NUM: {
        double x;
        if (api_get_number(item, path, -HUGE_VAL, HUGE_VAL, &x, err) ||
            check_bounds(f, x, path, err))
            return -1;
        memcpy(m, &x, sizeof x);
        *norm = cJSON_CreateNumber(x);
        return 0;
    }
    case API_F_INT: {
        double x;
        if (api_get_number(item, path, -HUGE_VAL, HUGE_VAL, &x, err))
            return -1;
        if (x != floor(x)) {
            char a[32];
            api_json_number(x, a);
            return api_fail(err, API_E_WRONG_TYPE, path, "%s: %s, expected an integer", path, a);
        }
        if (check_bounds(f, x, path, err))
            return -1;
        const int i = (int)x;
        memcpy(m, &i, sizeof i);
        *norm = cJSON_CreateNumber(x);
        return 0;
    }
    case API_F_BOOL: {
        if (!cJSON_IsBool(item))
            return api_fail(err, API_E_WRONG_TYPE, path, "%s: got %s, expected true or false", path,
                            api_value_repr(item, v, sizeof v));
        const bool b = cJSON_IsTrue(item);
        memcpy(m, &b, sizeof b);
        *norm = cJSON_CreateBool(b);
        return 0;
    }
    case API_F_ENUM: {
        if (cJSON_IsString(item))
            for (int i = 0; f->enums[i]; i++)
                if (strcmp(f->enums[i], item->valuestring) == 0) {
                    memcpy(m, &i, sizeof i);
                    *norm = cJSON_CreateString(f->enums[i]);
                    return 0;
                }
        char list[160] = "";
        for (int i = 0; f->enums[i]; i++)
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s\"%s\"", i ? ", " : "",
                     f->enums[i]);
        return api_fail(err, cJSON_IsString(item) ? API_E_INVALID_VALUE : API_E_WRONG_TYPE, path,
                        "%s: got %s, expected one of %s", path, api_value_repr(item, v, sizeof v),
                        list);
    }
    case API_F_STR: {
        if (!cJSON_IsString(item) || strlen(item->valuestring) > 63 || item->valuestring[0] == '\0')
            return api_fail(err, API_E_WRONG_TYPE, path,
                            "%s: got %s, expected a string of 1 to 63 characters", path,
                            api_value_repr(item, v, sizeof v));
        snprintf(m, 64, "%s", item->valuestring);
        *norm = cJSON_CreateString(item->valuestring);
        return 0;
    }
    default:
        return api_fail(err, API_E_INTERNAL, path, "%s: bad field table", path);
    }
}

/* An absent field, or null on a nullable one: null (NaN), its default, or "required". */
static int apply_default(const api_fdesc *f, const cJSON *item, char *m, const char *path,
                         cJSON **norm, api_error *err)
{
    if (cJSON_IsNull(item) || (f->nullable && (f->required || isnan(f->def)))) {
        if (f->type == API_F_NUM) {
            const double nan = NAN;
            memcpy(m, &nan, sizeof nan);
        }
        *norm = cJSON_CreateNull();
        return 0;
    }
    if (f->required)
        return api_fail(err, API_E_MISSING, path, "%s is required", path);
    cJSON *d = f->type == API_F_ENUM   ? cJSON_CreateString(f->enums[(int)f->def])
               : f->type == API_F_BOOL ? cJSON_CreateBool(f->def != 0.0)
                                       : cJSON_CreateNumber(f->def);
    const int rc = decode_scalar(f, d, m, path, norm, err);
    cJSON_Delete(d);
    return rc;
}

/* Field f of an object from its item (NULL: absent). */
static int decode_field(const api_fdesc *f, const cJSON *item, char *dst, const char *path,
                        cJSON *norm_obj, api_error *err)
{
    char fpath[256];
    api_path_join(fpath, sizeof fpath, path, f->name);
    char *m = dst + f->off;
    cJSON *norm = NULL;
    int rc;
    if (f->type == API_F_SPECIAL) {
        rc = f->special(item, m, fpath, &norm, err);
    } else if (f->type == API_F_OBJ) {
        if (!item && f->required)
            return api_fail(err, API_E_MISSING, fpath, "%s is required", fpath);
        bool present = !(f->nullable && (cJSON_IsNull(item) || !item));
        if (f->nullable)
            memcpy(dst + f->flag_off, &present, sizeof present);
        rc = present ? api_decode_object(item, f->sub, m, fpath, &norm, err)
                     : ((norm = cJSON_CreateNull()) ? 0 : -1);
    } else if (!item || (cJSON_IsNull(item) && f->nullable)) {
        rc = apply_default(f, item, m, fpath, &norm, err);
    } else {
        rc = decode_scalar(f, item, m, fpath, &norm, err);
    }
    if (rc)
        return rc;
    if (norm && !api_put_cs(norm_obj, f->name, norm)) {
        return api_fail(err, API_E_OUT_OF_MEMORY, path, "out of memory");
    }
    return 0;
}

static int unknown_key(const api_fdesc *fields, size_t n, const char *tag, const char *path,
                       const char *key, api_error *err)
{
    char list[300] = "", kpath[256];
    if (tag)
        snprintf(list, sizeof list, "%s", tag);
    for (size_t i = 0; i < n; i++)
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? ", " : "",
                 fields[i].name);
    api_path_join(kpath, sizeof kpath, path, key);
    return api_fail(err, API_E_UNKNOWN_KEY, kpath, "unknown key \"%s\" in %s; expected one of: %s",
                    key, path[0] ? path : "the spec", list);
}

/* The keys of obj matched to fields[0..n) (n <= API_FIELDS_MAX) in one pass: item[i] field i's
 * key, NULL where absent. Every key known (the tag's too), none twice: the error is the first
 * key, in order, that is unknown or appears again later. */
static int match_keys(const cJSON *obj, const api_fdesc *fields, size_t n, const char *tag,
                      const char *path, const cJSON **item, api_error *err)
{
    const cJSON *tag_item = NULL;
    size_t first[API_FIELDS_MAX + 1] = {0}; /* each field's (and the tag's, [n]) first key */
    size_t pos = 0, bad_pos = SIZE_MAX;
    const cJSON *bad = NULL;
    bool bad_unknown = false;
    for (size_t i = 0; i < n; i++)
        item[i] = NULL;
    size_t next = 0; /* where the search starts: after the last key's field (documents, as
                        the presets expand them, mostly follow the fields' order) */
    for (const cJSON *c = obj ? obj->child : NULL; c; c = c->next, pos++) {
        size_t k = tag && strcmp(c->string, tag) == 0 ? n : n + 1;
        for (size_t s = 0; k > n && s < n; s++) { /* the names differ: any order finds it */
            const size_t i = next + s < n ? next + s : next + s - n;
            if (fields[i].name[0] == c->string[0] && strcmp(fields[i].name, c->string) == 0)
                k = i;
        }
        if (k < n)
            next = k + 1 < n ? k + 1 : 0;
        if (k > n) { /* unknown */
            if (pos < bad_pos) {
                bad_pos = pos;
                bad = c;
                bad_unknown = true;
            }
            continue;
        }
        const cJSON **slot = k == n ? &tag_item : &item[k];
        if (!*slot) {
            *slot = c;
            first[k] = pos;
        } else if (first[k] < bad_pos) { /* again: its first key is the one named */
            bad_pos = first[k];
            bad = *slot;
            bad_unknown = false;
        }
    }
    if (!bad)
        return 0;
    if (bad_unknown)
        return unknown_key(fields, n, tag, path, bad->string, err);
    char kpath[256];
    return api_fail(err, API_E_DUPLICATE_KEY, api_path_join(kpath, sizeof kpath, path, bad->string),
                    "key \"%s\" appears twice in %s", bad->string, path[0] ? path : "the spec");
}

/* The variant named by the tag key, or the default; writes the index at tag_off. */
static const api_variant *pick_variant(const cJSON *obj, const api_odesc *d, char *dst,
                                       const char *path, cJSON *norm, api_error *err)
{
    const cJSON *t = obj ? cJSON_GetObjectItemCaseSensitive(obj, d->tag) : NULL;
    int idx = -1;
    char tpath[256], v[64], list[160] = "";
    api_path_join(tpath, sizeof tpath, path, d->tag);
    if (!t || cJSON_IsNull(t)) {
        idx = d->default_variant;
        if (idx < 0) {
            api_fail(err, API_E_MISSING, tpath, "%s is required", tpath);
            return NULL;
        }
    } else {
        for (size_t i = 0; cJSON_IsString(t) && i < d->n_variants; i++)
            if (strcmp(d->variants[i].tag, t->valuestring) == 0)
                idx = (int)i;
    }
    if (idx < 0) {
        for (size_t i = 0; i < d->n_variants; i++)
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s\"%s\"", i ? ", " : "",
                     d->variants[i].tag);
        api_fail(err, API_E_INVALID_VALUE, tpath, "%s: got %s, expected one of %s", tpath,
                 api_value_repr(t, v, sizeof v), list);
        return NULL;
    }
    memcpy(dst + d->tag_off, &idx, sizeof idx);
    api_put_cs(norm, d->tag, cJSON_CreateString(d->variants[idx].tag));
    return &d->variants[idx];
}

int api_decode_object(const cJSON *obj, const api_odesc *d, void *dst, const char *path,
                      cJSON **norm_out, api_error *err)
{
    char v[64];
    *norm_out = NULL;
    if (obj && !cJSON_IsObject(obj))
        return api_fail(err, API_E_WRONG_TYPE, path, "%s: got %s, expected an object (%s)",
                        path[0] ? path : "the spec", api_value_repr(obj, v, sizeof v), d->name);
    cJSON *norm = cJSON_CreateObject();
    if (!norm)
        return api_fail(err, API_E_OUT_OF_MEMORY, path, "out of memory");
    const api_fdesc *fields = d->fields;
    size_t n = d->n_fields;
    if (d->variants) {
        const api_variant *var = pick_variant(obj, d, dst, path, norm, err);
        if (!var) {
            cJSON_Delete(norm);
            return -1;
        }
        fields = var->fields;
        n = var->n_fields;
    }
    const cJSON *item[API_FIELDS_MAX];
    int rc = n <= API_FIELDS_MAX ? match_keys(obj, fields, n, d->tag, path, item, err)
                                 : api_fail(err, API_E_INTERNAL, path, "%s: %zu fields, at most %d",
                                            d->name, n, API_FIELDS_MAX);
    for (size_t i = 0; rc == 0 && i < n; i++)
        rc = decode_field(&fields[i], item[i], dst, path, norm, err);
    if (rc == 0 && d->check)
        rc = d->check(dst, path, norm, err);
    if (rc) {
        cJSON_Delete(norm);
        return -1;
    }
    *norm_out = norm;
    return 0;
}

static void enum_array_schema(cJSON *s, const char *const *names)
{
    cJSON *items = cJSON_GetObjectItemCaseSensitive(s, "items");
    if (!items)
        items = cJSON_AddObjectToObject(s, "items");
    cJSON *e = cJSON_AddArrayToObject(items, "enum"), *d = cJSON_AddArrayToObject(s, "default");
    for (int i = 0; names[i]; i++) {
        api_push(e, cJSON_CreateString(names[i]));
        api_push(d, cJSON_CreateString(names[i]));
    }
}

static cJSON *field_schema(const api_fdesc *f)
{
    if (f->type == API_F_SPECIAL) {
        cJSON *s = cJSON_Parse(f->schema);
        if (s && f->desc)
            cJSON_AddStringToObject(s, "description", f->desc);
        if (s && f->enums) /* an array of names: the items' enum, and all of them by default */
            enum_array_schema(s, f->enums);
        return s;
    }
    if (f->type == API_F_OBJ) {
        cJSON *s = api_odesc_schema(f->sub);
        if (f->nullable) {
            cJSON *any = cJSON_CreateObject(), *one = cJSON_AddArrayToObject(any, "oneOf");
            cJSON *null = cJSON_CreateObject();
            cJSON_AddStringToObject(null, "type", "null");
            api_push(one, s);
            api_push(one, null);
            s = any;
        }
        return s;
    }
    static const char *const types[] = {"number", "integer", "boolean", "string", "string"};
    cJSON *s = cJSON_CreateObject();
    if (f->nullable) {
        cJSON *t = cJSON_AddArrayToObject(s, "type");
        api_push(t, cJSON_CreateString(types[f->type]));
        api_push(t, cJSON_CreateString("null"));
    } else {
        cJSON_AddStringToObject(s, "type", types[f->type]);
    }
    if (f->desc)
        cJSON_AddStringToObject(s, "description", f->desc);
    if (f->type == API_F_NUM || f->type == API_F_INT) {
        cJSON_AddNumberToObject(s, f->lo_open ? "exclusiveMinimum" : "minimum", f->lo);
        cJSON_AddNumberToObject(s, f->hi_open ? "exclusiveMaximum" : "maximum", f->hi);
        if (!f->required && !isnan(f->def))
            cJSON_AddNumberToObject(s, "default", f->def);
    } else if (f->type == API_F_BOOL && !f->required) {
        cJSON_AddBoolToObject(s, "default", f->def != 0.0);
    } else if (f->type == API_F_ENUM) {
        cJSON *e = cJSON_AddArrayToObject(s, "enum");
        for (int i = 0; f->enums[i]; i++)
            api_push(e, cJSON_CreateString(f->enums[i]));
        if (!f->required)
            cJSON_AddStringToObject(s, "default", f->enums[(int)f->def]);
    }
    return s;
}

static cJSON *fields_schema(const char *title, const api_fdesc *fields, size_t n, const char *tag,
                            const char *tag_value)
{
    cJSON *s = cJSON_CreateObject();
    cJSON_AddStringToObject(s, "title", title);
    cJSON_AddStringToObject(s, "type", "object");
    cJSON_AddBoolToObject(s, "additionalProperties", 0);
    cJSON *props = cJSON_AddObjectToObject(s, "properties");
    cJSON *req = cJSON_CreateArray();
    if (tag) {
        cJSON *t = cJSON_AddObjectToObject(props, tag);
        cJSON_AddStringToObject(t, "const", tag_value);
    }
    for (size_t i = 0; i < n; i++) {
        api_put(props, fields[i].name, field_schema(&fields[i]));
        if (fields[i].required && !fields[i].nullable)
            api_push(req, cJSON_CreateString(fields[i].name));
    }
    if (cJSON_GetArraySize(req) > 0)
        api_put(s, "required", req);
    else
        cJSON_Delete(req);
    return s;
}

cJSON *api_odesc_schema(const api_odesc *d)
{
    if (!d->variants) {
        cJSON *s = fields_schema(d->name, d->fields, d->n_fields, NULL, NULL);
        if (d->desc)
            cJSON_AddStringToObject(s, "description", d->desc);
        return s;
    }
    cJSON *s = cJSON_CreateObject();
    cJSON_AddStringToObject(s, "title", d->name);
    if (d->desc)
        cJSON_AddStringToObject(s, "description", d->desc);
    cJSON *one = cJSON_AddArrayToObject(s, "oneOf");
    for (size_t i = 0; i < d->n_variants; i++)
        api_push(one, fields_schema(d->variants[i].tag, d->variants[i].fields,
                                    d->variants[i].n_fields, d->tag, d->variants[i].tag));
    return s;
}
