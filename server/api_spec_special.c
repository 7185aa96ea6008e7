/*
 * api_spec_special.c - decoders of the spec's fields that are more than a number, a flag or a
 * name: polynomial terms, table axes, spin-loss pairs, SOC tables (with the default NMC cell
 * data of MODEL.md 3), the vehicle name, the strategy list, gradeability speeds, the cycle.
 * The field tables (api_spec_fields.c) name them.
 * Thread-safety: reentrant.
 */
#include "api_decode.h"
#include "api_spec_cycle.h"
#include "api_spec_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))

/* ---------- special fields ---------- */

static int fail_type(api_error *err, const char *path, const cJSON *item, const char *want)
{
    char v[64];
    return api_fail(err, API_E_WRONG_TYPE, path, "%s: got %s, expected %s", path,
                    api_value_repr(item, v, sizeof v), want);
}

/* An array of n_min..n_max finite numbers in [lo, hi]; strictly increasing if asked. */
int api_number_array(const cJSON *item, const char *path, size_t n_min, size_t n_max, double lo,
                     double hi, bool increasing, double *out, size_t *n_out, api_error *err)
{
    if (!cJSON_IsArray(item))
        return fail_type(err, path, item, "an array of numbers");
    const size_t n = (size_t)cJSON_GetArraySize(item);
    if (n < n_min || n > n_max)
        return api_fail(err, API_E_OUT_OF_RANGE, path, "%s: %zu values, expected %zu to %zu", path,
                        n, n_min, n_max);
    size_t k = 0;
    char ipath[256];
    for (const cJSON *c = item->child; c; c = c->next, k++) {
        api_path_index(ipath, sizeof ipath, path, k);
        if (api_get_number(c, ipath, lo, hi, &out[k], err))
            return -1;
        if (increasing && k > 0 && !(out[k] > out[k - 1]))
            return api_fail(err, API_E_NOT_INCREASING, ipath,
                            "%s: %.17g does not increase on %.17g; the axis must be strictly "
                            "increasing",
                            ipath, out[k], out[k - 1]);
    }
    *n_out = n;
    return 0;
}

static cJSON *numbers_json(const double *v, size_t n)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < n; i++)
        api_push(a, cJSON_CreateNumber(v[i]));
    return a;
}

/* terms: [[i, j, k], ...] (active) or idle_terms: [[i, k], ...]. */
static int poly_list(const cJSON *item, api_poly_list *l, const char *path, cJSON **norm,
                     api_error *err, bool idle)
{
    l->n = 0;
    if (!item) {
        if (!idle)
            return api_fail(err, API_E_MISSING, path, "%s is required", path);
        *norm = cJSON_CreateNull();
        return 0;
    }
    if (idle && cJSON_IsNull(item)) {
        *norm = cJSON_CreateNull();
        return 0;
    }
    const size_t width = idle ? 2 : 3;
    if (!cJSON_IsArray(item) || cJSON_GetArraySize(item) < 1 ||
        cJSON_GetArraySize(item) > API_POLY_TERMS_MAX)
        return fail_type(err, path, item,
                         idle ? "1 to 32 terms [i, k]" : "1 to 32 terms [i, j, k]");
    char ipath[256];
    for (const cJSON *c = item->child; c; c = c->next, l->n++) {
        api_path_index(ipath, sizeof ipath, path, l->n);
        double v[3];
        size_t n = 0;
        if (!cJSON_IsArray(c) || (size_t)cJSON_GetArraySize(c) != width)
            return fail_type(err, ipath, c, idle ? "[i, k]" : "[i, j, k]");
        if (api_number_array(c, ipath, width, width, -1e12, 1e12, false, v, &n, err))
            return -1;
        for (size_t p = 0; p + 1 < width; p++)
            if (v[p] != floor(v[p]) || v[p] < 0 || v[p] > 3)
                return api_fail(err, API_E_OUT_OF_RANGE, ipath,
                                "%s: power %.17g must be an integer 0..3", ipath, v[p]);
        l->t[l->n] = (api_poly_term){.i = (int)v[0], .j = idle ? 0 : (int)v[1], .k = v[width - 1]};
    }
    *norm = cJSON_Duplicate(item, 1);
    return 0;
}

int api_dec_terms(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return poly_list(item, m, path, norm, err, false);
}

int api_dec_idle_terms(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return poly_list(item, m, path, norm, err, true);
}

static int dec_axis(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err,
                    double lo, double hi)
{
    api_axis *a = m;
    if (!item)
        return api_fail(err, API_E_MISSING, path, "%s is required", path);
    if (!a->v && !(a->v = malloc(API_TABLE_AXIS_MAX * sizeof *a->v)))
        return api_fail(err, API_E_OUT_OF_MEMORY, path, "out of memory for %s", path);
    if (api_number_array(item, path, 2, API_TABLE_AXIS_MAX, lo, hi, true, a->v, &a->n, err))
        return -1;
    *norm = numbers_json(a->v, a->n);
    return 0;
}

int api_dec_speed_axis(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return dec_axis(item, m, path, norm, err, 0.0, 100000.0);
}

int api_dec_torque_axis(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return dec_axis(item, m, path, norm, err, -100000.0, 100000.0);
}

/* Table values are checked by the losses check, which knows the axes. */
int api_dec_borrow(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    (void)path;
    (void)err;
    memcpy(m, &item, sizeof item);
    *norm = item ? cJSON_Duplicate(item, 1) : NULL;
    return 0;
}

int api_dec_spin_loss(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    double *c = m;
    size_t n = 0;
    if (!item) {
        c[0] = 0.04;
        c[1] = 3.5e-5;
    } else if (api_number_array(item, path, 2, 2, 0.0, 100.0, false, c, &n, err)) {
        return -1;
    }
    *norm = numbers_json(c, 2);
    return 0;
}

static const double nmc_ocv_soc[] = {0, 0.1, 0.25, 0.5, 0.75, 0.9, 1};
static const double nmc_ocv_v[] = {3.50, 3.57, 3.63, 3.71, 3.93, 4.08, 4.19};
static const double nmc_r0_soc[] = {0, 0.2, 0.5, 0.8, 1};
static const double nmc_r0_ohm[] = {0.0020, 0.0014, 0.0012, 0.0012, 0.0013};

/* {"soc": [...], "value": [...]}: SOC strictly increasing over [0, 1], values in (lo, hi]. */
static int soc_table(const cJSON *item, api_soc_table *t, const char *path, cJSON **norm,
                     api_error *err, double lo, double hi)
{
    char sp[256], vp[256];
    if (!cJSON_IsObject(item))
        return fail_type(err, path, item, "an object {\"soc\": [...], \"value\": [...]}");
    for (const cJSON *c = item->child; c; c = c->next)
        if (strcmp(c->string, "soc") && strcmp(c->string, "value"))
            return api_fail(err, API_E_UNKNOWN_KEY, api_path_join(sp, sizeof sp, path, c->string),
                            "unknown key \"%s\" in %s; expected one of: soc, value", c->string,
                            path);
    const cJSON *soc = cJSON_GetObjectItemCaseSensitive(item, "soc");
    const cJSON *val = cJSON_GetObjectItemCaseSensitive(item, "value");
    api_path_join(sp, sizeof sp, path, "soc");
    api_path_join(vp, sizeof vp, path, "value");
    size_t n_val = 0;
    if (api_number_array(soc, sp, 2, API_SOC_TABLE_MAX, 0.0, 1.0, true, t->soc, &t->n, err) ||
        api_number_array(val, vp, 2, API_SOC_TABLE_MAX, lo, hi, false, t->value, &n_val, err))
        return -1;
    if (n_val != t->n)
        return api_fail(err, API_E_SHAPE, vp, "%s: %zu values for %zu SOC points", vp, n_val, t->n);
    if (t->soc[0] != 0.0 || t->soc[t->n - 1] != 1.0)
        return api_fail(err, API_E_OUT_OF_RANGE, sp, "%s must run from 0 to 1", sp);
    cJSON *o = cJSON_CreateObject();
    api_put(o, "soc", numbers_json(t->soc, t->n));
    api_put(o, "value", numbers_json(t->value, t->n));
    *norm = o;
    return 0;
}

static int soc_table_or_default(const cJSON *item, api_soc_table *t, const char *path, cJSON **norm,
                                api_error *err, const double *ds, const double *dv, size_t dn,
                                double lo, double hi)
{
    if (item)
        return soc_table(item, t, path, norm, err, lo, hi);
    t->n = dn;
    memcpy(t->soc, ds, dn * sizeof *ds);
    memcpy(t->value, dv, dn * sizeof *dv);
    cJSON *o = cJSON_CreateObject();
    api_put(o, "soc", numbers_json(t->soc, t->n));
    api_put(o, "value", numbers_json(t->value, t->n));
    *norm = o;
    return 0;
}

int api_dec_ocv(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return soc_table_or_default(item, m, path, norm, err, nmc_ocv_soc, nmc_ocv_v,
                                ARRAY_LEN(nmc_ocv_soc), 0.5, 6.0);
}

int api_dec_r0(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return soc_table_or_default(item, m, path, norm, err, nmc_r0_soc, nmc_r0_ohm,
                                ARRAY_LEN(nmc_r0_soc), 1e-6, 10.0);
}

int api_dec_name(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    if (item && (!cJSON_IsString(item) || !item->valuestring[0] || strlen(item->valuestring) > 63))
        return fail_type(err, path, item, "a name of 1 to 63 characters");
    snprintf(m, 64, "%s", item ? item->valuestring : "custom");
    *norm = cJSON_CreateString(m);
    return 0;
}

/* Quoted strategy names from the core's table (alloc.h), in enum order. */
#define STRATEGY_QUOTED(name, wire, desc, map) " \"" wire "\""
#define strategy_list                          ALLOC_STRATEGY_LIST(STRATEGY_QUOTED)

int api_dec_strategies(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    struct {
        size_t n;
        alloc_strategy v[ALLOC_STRATEGY_COUNT];
    } *s = m;
    s->n = 0;
    if (!item) {
        for (int i = 0; i < ALLOC_STRATEGY_COUNT; i++)
            s->v[s->n++] = (alloc_strategy)i;
    } else {
        if (!cJSON_IsArray(item) || cJSON_GetArraySize(item) < 1)
            return fail_type(err, path, item, "a non-empty array of the names" strategy_list);
        size_t k = 0;
        char ipath[256];
        for (const cJSON *c = item->child; c; c = c->next, k++) {
            api_path_index(ipath, sizeof ipath, path, k);
            alloc_strategy idx;
            if (!cJSON_IsString(c) || !alloc_strategy_from_name(c->valuestring, &idx))
                return fail_type(err, ipath, c, "one of" strategy_list);
            for (size_t j = 0; j < s->n; j++)
                if (s->v[j] == idx)
                    return api_fail(err, API_E_DUPLICATE, ipath, "%s: \"%s\" is listed twice",
                                    ipath, alloc_strategy_name(idx));
            s->v[s->n++] = idx;
        }
    }
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; i < s->n; i++)
        api_push(a, cJSON_CreateString(alloc_strategy_name(s->v[i])));
    *norm = a;
    return 0;
}

int api_dec_grade_speeds(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    struct {
        size_t n;
        double v[API_GRADE_SPEEDS_MAX];
    } *g = m;
    static const double def[] = {10, 30, 60, 100};
    if (!item) {
        g->n = ARRAY_LEN(def);
        memcpy(g->v, def, sizeof def);
    } else if (api_number_array(item, path, 1, API_GRADE_SPEEDS_MAX, 0.0, 500.0, true, g->v, &g->n,
                                err)) {
        return -1;
    }
    *norm = numbers_json(g->v, g->n);
    return 0;
}

int api_dec_cycle(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    return api_cycle_decode(item, m, path, norm, err);
}

/* The decoupler: "none", "motor_side" or "wheel_side"; true and false keep their meaning
 * (motor_side, none). Echoed as its name. */
int api_dec_decoupler(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    static const char *const names[] = {"none", "motor_side", "wheel_side"};
    int *out = m;
    int k = 0;
    if (cJSON_IsBool(item))
        k = cJSON_IsTrue(item) ? 1 : 0;
    else if (cJSON_IsString(item))
        k = ev_name_index(item->valuestring, names, 3);
    else if (item)
        k = -1;
    if (k < 0)
        return fail_type(
            err, path, item,
            "\"none\", \"motor_side\" or \"wheel_side\" (true: motor_side, false: none)");
    *out = k;
    *norm = cJSON_CreateString(names[k]);
    return 0;
}

/* A field that api_powertrain_expand replaces before decoding: present only in the schema. */
int api_dec_expanded(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    (void)m;
    *norm = NULL;
    return item ? api_fail(err, API_E_INTERNAL, path, "%s was not expanded", path) : 0;
}
