/*
 * api_spec_fields.c - the spec's field tables (name, type, bounds, default, description per
 * field), the cross-field checks run after an object is decoded, and the JSON Schema built
 * from the same tables (DESIGN.md "The spec"). Every bound here is a plausibility bound for a
 * road vehicle; the core re-checks what its models need.
 * Thread-safety: reentrant; the tables are immutable.
 */
#include "api_decode.h"
#include "api_model.h"
#include "api_spec_impl.h"

#include <assert.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static_assert(sizeof(mot_tech) == sizeof(int), "enums are decoded as int");
static_assert(sizeof(alloc_strategy) == sizeof(int), "enums are decoded as int");
static_assert(sizeof(alloc_braking_rule) == sizeof(int), "enums are decoded as int");

#define ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))
#define NUM(n, st, m, d, l, h, ds)                                                                 \
    {                                                                                              \
        .name = n, .type = API_F_NUM, .off = offsetof(st, m), .def = d, .lo = l, .hi = h,          \
        .desc = ds                                                                                 \
    }
#define NUM_POS(n, st, m, d, h, ds)                                                                \
    {                                                                                              \
        .name = n, .type = API_F_NUM, .off = offsetof(st, m), .def = d, .lo = 0.0,                 \
        .lo_open = true, .hi = h, .desc = ds                                                       \
    }
#define NUM_REQ(n, st, m, l, h, ds)                                                                \
    {                                                                                              \
        .name = n, .type = API_F_NUM, .off = offsetof(st, m), .required = true, .lo = l,           \
        .lo_open = true, .hi = h, .desc = ds                                                       \
    }
#define NUM_NULL(n, st, m, l, h, ds)                                                               \
    {                                                                                              \
        .name = n, .type = API_F_NUM, .off = offsetof(st, m), .nullable = true, .def = NAN,        \
        .lo = l, .hi = h, .desc = ds                                                               \
    }
#define INT(n, st, m, d, l, h, ds)                                                                 \
    {                                                                                              \
        .name = n, .type = API_F_INT, .off = offsetof(st, m), .def = d, .lo = l, .hi = h,          \
        .desc = ds                                                                                 \
    }
#define BOOL(n, st, m, d, ds)                                                                      \
    {                                                                                              \
        .name = n, .type = API_F_BOOL, .off = offsetof(st, m), .def = d, .desc = ds                \
    }
#define ENUM(n, st, m, d, e, ds)                                                                   \
    {                                                                                              \
        .name = n, .type = API_F_ENUM, .off = offsetof(st, m), .def = d, .enums = e, .desc = ds    \
    }
#define SPECIAL(n, st, m, fn, sch, ds)                                                             \
    {                                                                                              \
        .name = n, .type = API_F_SPECIAL, .off = offsetof(st, m), .special = fn, .schema = sch,    \
        .desc = ds                                                                                 \
    }

/* Names, quoted names and descriptions from the core's table (alloc.h), in enum order. */
#define STRATEGY_WIRE(name, wire, desc, map) wire,
#define STRATEGY_DESC(name, wire, desc, map) " " wire " (" desc ")"
static const char *const strategy_names[] = {ALLOC_STRATEGY_LIST(STRATEGY_WIRE) NULL};
#define STRATEGY_DESCS ALLOC_STRATEGY_LIST(STRATEGY_DESC)

/* ---------- checks after decoding ---------- */

static int replace_number(cJSON *norm, const char *key, double v)
{
    return api_replace(norm, key, cJSON_CreateNumber(v)) ? 0 : -1;
}

/* Rows of n_cols finite numbers in [lo, hi] or null (NaN: a cell a measured map leaves out),
 * n_rows of them, into a new array; at least one number. */
static int table_values(const cJSON *item, const char *path, size_t n_rows, size_t n_cols,
                        double lo, bool lo_open, double hi, double **out, api_error *err)
{
    char rpath[256], cpath[256];
    if (!cJSON_IsArray(item) || (size_t)cJSON_GetArraySize(item) != n_rows)
        return api_fail(err, API_E_SHAPE, path, "%s: expected %zu rows (one per speed)", path,
                        n_rows);
    double *v = calloc(n_rows * n_cols, sizeof *v);
    if (!v)
        return api_fail(err, API_E_OUT_OF_MEMORY, path, "out of memory");
    size_t i = 0, n_null = 0;
    for (const cJSON *row = item->child; row; row = row->next, i++) {
        api_path_index(rpath, sizeof rpath, path, i);
        if (!cJSON_IsArray(row) || (size_t)cJSON_GetArraySize(row) != n_cols) {
            free(v);
            return api_fail(err, API_E_SHAPE, rpath, "%s: expected %zu values (one per torque)",
                            rpath, n_cols);
        }
        size_t j = 0;
        for (const cJSON *c = row->child; c; c = c->next, j++) {
            api_path_index(cpath, sizeof cpath, rpath, j);
            double x = 0.0;
            if (cJSON_IsNull(c)) { /* not measured: filled from the nearest cells (mot.c) */
                v[i * n_cols + j] = NAN;
                n_null++;
                continue;
            }
            if (api_get_number(c, cpath, lo, hi, &x, err)) {
                free(v);
                return -1;
            }
            if (lo_open && !(x > lo)) {
                free(v);
                char a[32], l[32], h[32];
                api_json_number(x, a), api_json_number(lo, l), api_json_number(hi, h);
                return api_fail(err, API_E_OUT_OF_RANGE, cpath, "%s: %s is outside (%s, %s]", cpath,
                                a, l, h);
            }
            v[i * n_cols + j] = x;
        }
    }
    if (n_null == n_rows * n_cols) {
        free(v);
        return api_fail(err, API_E_HOLE, path, "%s: every cell is null; the table needs values",
                        path);
    }
    *out = v;
    return 0;
}

static int check_losses(void *dst, const char *path, cJSON *norm, api_error *err)
{
    (void)norm;
    api_losses *l = dst;
    if (l->model != API_LOSS_TABLE && l->model != API_LOSS_EFFICIENCY_TABLE)
        return 0;
    char vpath[256], ipath[256];
    const bool eff = l->model == API_LOSS_EFFICIENCY_TABLE;
    api_path_join(vpath, sizeof vpath, path, eff ? "efficiency" : "loss_w");
    if (!l->values_json)
        return api_fail(err, API_E_MISSING, vpath, "%s is required", vpath);
    if (table_values(l->values_json, vpath, l->speed_rpm.n, l->torque_nm.n, 0.0, eff,
                     eff ? 1.0 : 1e7, &l->values, err))
        return -1;
    l->has_idle = l->idle_json != NULL;
    size_t n = 0;
    api_path_join(ipath, sizeof ipath, path, "idle_loss_w");
    if (l->has_idle && !l->idle_loss_w &&
        !(l->idle_loss_w = malloc((l->speed_rpm.n ? l->speed_rpm.n : 1) * sizeof *l->idle_loss_w)))
        return api_fail(err, API_E_OUT_OF_MEMORY, ipath, "out of memory for %s", ipath);
    if (l->has_idle && api_number_array(l->idle_json, ipath, l->speed_rpm.n, l->speed_rpm.n, 0.0,
                                        1e7, false, l->idle_loss_w, &n, err))
        return -1;
    l->values_json = l->idle_json = NULL;
    return 0;
}

/* losses.parameters against the technology's own list (mot_tech_param_name): each a number, the
 * required ones given and > 0, the optional ones >= 0; pole_pairs an integer in 1..32. */
static int given_parameters(api_motor *m, const char *path, api_error *err)
{
    api_losses *l = &m->losses;
    const cJSON *o = l->params_json;
    l->params_json = NULL;
    l->params.set = false;
    if (!o || cJSON_IsNull(o))
        return 0;
    char base[256], p[320];
    snprintf(base, sizeof base, "%s/losses/parameters", path);
    if (!cJSON_IsObject(o))
        return api_fail(err, API_E_WRONG_TYPE, base, "%s: expected an object of numbers or null",
                        base);
    if (!mot_tech_param_name(m->technology, 0, NULL))
        return api_fail(err, API_E_INVALID_VALUE, base,
                        "%s: technology \"%s\" takes no physical parameters (its losses are "
                        "scaled from a reference map)",
                        base, mot_tech_name(m->technology));
    for (size_t k = 0; k < MOT_GIVEN_MAX; k++)
        l->params.values[k] = NAN;
    l->params.pole_pairs = 0;
    l->params.current_max_a = NAN;
    for (const cJSON *c = o->child; c; c = c->next) {
        snprintf(p, sizeof p, "%s/%s", base, c->string);
        if (!cJSON_IsNumber(c) || !isfinite(c->valuedouble))
            return api_fail(err, API_E_WRONG_TYPE, p, "%s: expected a finite number", p);
        const double v = c->valuedouble;
        char a[32];
        api_json_number(v, a);
        if (!strcmp(c->string, "pole_pairs")) {
            if (!(v >= 1 && v <= 32 && v == floor(v)))
                return api_fail(err, API_E_OUT_OF_RANGE, p, "%s: %s is not an integer in [1, 32]",
                                p, a);
            l->params.pole_pairs = (int)v;
            continue;
        }
        if (!strcmp(c->string, "current_max_a")) {
            if (!(v > 0 && v <= 1e5))
                return api_fail(err, API_E_OUT_OF_RANGE, p, "%s: %s is outside (0, 100000]", p, a);
            l->params.current_max_a = v;
            continue;
        }
        size_t k = 0;
        bool required = false;
        const char *name;
        while ((name = mot_tech_param_name(m->technology, k, &required)) && strcmp(name, c->string))
            k++;
        if (!name) {
            char names[512] = "pole_pairs, current_max_a";
            for (size_t j = 0; (name = mot_tech_param_name(m->technology, j, NULL)); j++)
                snprintf(names + strlen(names), sizeof names - strlen(names), ", %s", name);
            return api_fail(err, API_E_UNKNOWN_KEY, p,
                            "unknown parameter \"%s\" for %s; expected %s", c->string,
                            mot_tech_name(m->technology), names);
        }
        if (!(required ? v > 0 : v >= 0))
            return api_fail(err, API_E_OUT_OF_RANGE, p, "%s: %s must be %s", p, a,
                            required ? "> 0" : ">= 0");
        l->params.values[k] = v;
    }
    bool required = false;
    const char *name;
    if (!l->params.pole_pairs)
        return api_fail(err, API_E_MISSING, base, "%s/pole_pairs is required with the parameters",
                        base);
    if (isnan(l->params.current_max_a))
        return api_fail(err, API_E_MISSING, base,
                        "%s/current_max_a is required with the parameters", base);
    for (size_t k = 0; (name = mot_tech_param_name(m->technology, k, &required)); k++)
        if (required && isnan(l->params.values[k]))
            return api_fail(err, API_E_MISSING, base, "%s/%s is required for %s", base, name,
                            mot_tech_name(m->technology));
    l->params.set = true;
    return 0;
}

static int check_motor(void *dst, const char *path, cJSON *norm, api_error *err)
{
    api_motor *m = dst;
    char p[256];
    if (given_parameters(m, path, err))
        return -1;
    if (isnan(m->continuous_torque_nm)) {
        m->continuous_torque_nm = 0.5 * m->peak_torque_nm;
        replace_number(norm, "continuous_torque_nm", m->continuous_torque_nm);
    }
    if (isnan(m->continuous_power_w)) {
        m->continuous_power_w = 0.5 * m->peak_power_w;
        replace_number(norm, "continuous_power_w", m->continuous_power_w);
    }
    if (m->continuous_torque_nm > m->peak_torque_nm)
        return api_fail(err, API_E_INCONSISTENT,
                        api_path_join(p, sizeof p, path, "continuous_torque_nm"),
                        "%s: %g N m exceeds peak_torque_nm %g", p, m->continuous_torque_nm,
                        m->peak_torque_nm),
               api_fail_partner(err, "peak_torque_nm");
    if (m->continuous_power_w > m->peak_power_w)
        return api_fail(
                   err, API_E_INCONSISTENT, api_path_join(p, sizeof p, path, "continuous_power_w"),
                   "%s: %g W exceeds peak_power_w %g", p, m->continuous_power_w, m->peak_power_w),
               api_fail_partner(err, "peak_power_w");
    return 0;
}

static int check_axle(void *dst, const char *path, cJSON *norm, api_error *err)
{
    api_axle *a = dst;
    char p[256];
    if (a->layout == API_LAYOUT_NONE) {
        a->has_drivetrain = false;
        cJSON_DeleteItemFromObjectCaseSensitive(norm, "drivetrain");
        return 0;
    }
    if (!a->has_drivetrain)
        return api_fail(err, API_E_MISSING, api_path_join(p, sizeof p, path, "drivetrain"),
                        "%s is required when layout is not \"none\"", p);
    return 0;
}

/* JSON names of the core's vehicle fields, for errors from veh_params_validate(). */
static const char *vehicle_json_name(const char *core_field)
{
    static const char *const map[][2] = {
        {"rolling_f0", "rolling_resistance"},
        {"rolling_f2_s2_m2", "rolling_resistance_speed_s2_m2"},
        {"coast_a_n", "road_load/a_n"},
        {"coast_b_n_s_m", "road_load/b_n_per_mps"},
        {"coast_c_n_s2_m2", "road_load/c_n_per_mps2"},
        {"wind_speed_m_s", "wind_speed_kmh"},
    };
    for (size_t i = 0; i < ARRAY_LEN(map); i++)
        if (strcmp(map[i][0], core_field) == 0)
            return map[i][1];
    return core_field;
}

static int check_vehicle(void *dst, const char *path, cJSON *norm, api_error *err)
{
    (void)norm;
    const api_vehicle *v = dst;
    char p[256];
    if (!v->has_road_load) {
        static const char *const need[] = {"drag_coefficient", "frontal_area_m2",
                                           "rolling_resistance"};
        const double have[] = {v->drag_coefficient, v->frontal_area_m2, v->rolling_resistance};
        for (size_t i = 0; i < ARRAY_LEN(need); i++)
            if (isnan(have[i]))
                return api_fail(err, API_E_MISSING, api_path_join(p, sizeof p, path, need[i]),
                                "%s is required unless road_load gives coast-down coefficients", p);
    }
    if (v->has_road_load) { /* the coast-down already holds rolling and aero drag */
        static const char *const phys[] = {"drag_coefficient", "frontal_area_m2",
                                           "rolling_resistance"};
        const double have[] = {v->drag_coefficient, v->frontal_area_m2, v->rolling_resistance};
        for (size_t i = 0; i < ARRAY_LEN(phys); i++)
            if (!isnan(have[i]))
                return api_fail(err, API_E_CONFLICT, api_path_join(p, sizeof p, path, phys[i]),
                                "%s and %s/road_load both give the road load: give the coast-down "
                                "coefficients or the physical ones (set the others to null)",
                                p, path);
    }
    if (v->cg_to_front_m >= v->wheelbase_m)
        return api_fail(err, API_E_INCONSISTENT, api_path_join(p, sizeof p, path, "cg_to_front_m"),
                        "%s: %g m must be less than wheelbase_m %g m", p, v->cg_to_front_m,
                        v->wheelbase_m),
               api_fail_partner(err, "wheelbase_m");
    veh_params vp;
    api_vehicle_core_params(v, &vp);
    ev_err e;
    if (veh_params_validate(&vp, &e) != EV_OK)
        return api_fail(err, API_E_INVALID_VALUE,
                        api_path_join(p, sizeof p, path, vehicle_json_name(e.field)), "%s: %s", p,
                        e.message);
    return 0;
}

static int check_battery(void *dst, const char *path, cJSON *norm, api_error *err)
{
    (void)norm;
    const api_battery *b = dst;
    char p[256];
    if (!(b->soc_min < b->soc_max))
        return api_fail(err, API_E_INCONSISTENT, api_path_join(p, sizeof p, path, "soc_min"),
                        "%s: %g must be below soc_max %g", p, b->soc_min, b->soc_max),
               api_fail_partner(err, "soc_max");
    if (b->soc_initial < b->soc_min || b->soc_initial > b->soc_max)
        return api_fail(err, API_E_INCONSISTENT, api_path_join(p, sizeof p, path, "soc_initial"),
                        "%s: %g is outside [soc_min %g, soc_max %g]", p, b->soc_initial, b->soc_min,
                        b->soc_max);
    if (!(b->cell_voltage_min_v < b->cell_voltage_max_v))
        return api_fail(err, API_E_INCONSISTENT,
                        api_path_join(p, sizeof p, path, "cell_voltage_min_v"),
                        "%s: %g V must be below cell_voltage_max_v %g V", p, b->cell_voltage_min_v,
                        b->cell_voltage_max_v),
               api_fail_partner(err, "cell_voltage_max_v");
    for (size_t i = 1; i < b->ocv_v.n; i++)
        if (b->ocv_v.value[i] < b->ocv_v.value[i - 1]) {
            char q[256];
            snprintf(q, sizeof q, "%s/ocv_v/value", path);
            return api_fail(err, API_E_NOT_INCREASING, api_path_index(p, sizeof p, q, i),
                            "%s: open-circuit voltage %g V falls below %g V as SOC rises", p,
                            b->ocv_v.value[i], b->ocv_v.value[i - 1]);
        }
    return 0;
}

static int check_options(void *dst, const char *path, cJSON *norm, api_error *err)
{
    (void)norm;
    const api_options *o = dst;
    char p[256];
    if (!(o->regen_min_kmh < o->regen_full_kmh))
        return api_fail(err, API_E_INCONSISTENT, api_path_join(p, sizeof p, path, "regen_min_kmh"),
                        "%s: %g km/h must be below regen_full_kmh %g km/h", p, o->regen_min_kmh,
                        o->regen_full_kmh),
               api_fail_partner(err, "regen_full_kmh");
    if (!(o->front_ratio_min <= o->front_ratio_max))
        return api_fail(err, API_E_INCONSISTENT,
                        api_path_join(p, sizeof p, path, "front_ratio_max"),
                        "%s: %g must not be below front_ratio_min %g", p, o->front_ratio_max,
                        o->front_ratio_min),
               api_fail_partner(err, "front_ratio_min");
    return 0;
}

/* ---------- field tables ---------- */

#define AXIS_SCHEMA                                                                                \
    "{\"type\": \"array\", \"items\": {\"type\": \"number\"}, \"minItems\": 2, \"maxItems\": 256}"
#define GRID_SCHEMA                                                                                \
    "{\"type\": \"array\", \"items\": {\"type\": \"array\", \"items\": {\"type\": "                \
    "[\"number\", \"null\"]}}}"
#define SOC_SCHEMA                                                                                 \
    "{\"type\": \"object\", \"additionalProperties\": false, \"required\": [\"soc\", \"value\"], " \
    "\"properties\": {\"soc\": " AXIS_SCHEMA ", \"value\": " AXIS_SCHEMA "}}"

static const api_fdesc poly_fields[] = {
    SPECIAL(
        "terms", api_losses, terms, api_dec_terms,
        "{\"type\": \"array\", \"items\": {\"type\": \"array\", \"items\": {\"type\": \"number\"}, "
        "\"minItems\": 3, \"maxItems\": 3}, \"minItems\": 1, \"maxItems\": 32}",
        "loss W = sum of k w^i |T|^j over [i, j, k], w in rad/s and T in N m at the motor shaft"),
    SPECIAL("idle_terms", api_losses, idle_terms, api_dec_idle_terms,
            "{\"type\": [\"array\", \"null\"], \"items\": {\"type\": \"array\", \"items\": "
            "{\"type\": \"number\"}, \"minItems\": 2, \"maxItems\": 2}, \"maxItems\": 32}",
            "idle loss W = sum of k w^i over [i, k]; null: the active loss at T = 0 (no idle "
            "discount)"),
};
static const api_fdesc table_fields[] = {
    SPECIAL("speed_rpm", api_losses, speed_rpm, api_dec_speed_axis, AXIS_SCHEMA,
            "speed axis, rpm, increasing"),
    SPECIAL("torque_nm", api_losses, torque_nm, api_dec_torque_axis, AXIS_SCHEMA,
            "torque axis, N m, increasing, both signs"),
    SPECIAL("loss_w", api_losses, values_json, api_dec_borrow, GRID_SCHEMA,
            "loss W, rows by speed, columns by torque; null where not measured (outside the "
            "envelope, 0 rpm): filled from the nearest measured cell"),
    SPECIAL("idle_loss_w", api_losses, idle_json, api_dec_borrow,
            "{\"type\": \"array\", \"items\": {\"type\": \"number\"}}",
            "loss W when idle, per speed"),
};
static const api_fdesc eff_table_fields[] = {
    SPECIAL("speed_rpm", api_losses, speed_rpm, api_dec_speed_axis, AXIS_SCHEMA,
            "speed axis, rpm, increasing"),
    SPECIAL("torque_nm", api_losses, torque_nm, api_dec_torque_axis, AXIS_SCHEMA,
            "torque axis, N m, increasing, both signs"),
    SPECIAL("efficiency", api_losses, values_json, api_dec_borrow, GRID_SCHEMA,
            "efficiency in (0, 1], rows by speed, columns by torque; null where not measured "
            "(outside the envelope, 0 rpm): the loss of the nearest measured cell"),
    SPECIAL("idle_loss_w", api_losses, idle_json, api_dec_borrow,
            "{\"type\": \"array\", \"items\": {\"type\": \"number\"}}",
            "loss W when idle, per speed"),
};
static const api_fdesc physical_fields[] = {
    SPECIAL("parameters", api_losses, params_json, api_dec_borrow,
            "{\"type\": [\"object\", \"null\"], \"additionalProperties\": {\"type\": \"number\"}}",
            "the machine's parameters given directly instead of derived from the ratings (SI; "
            "names as evtorque losses reports them in derived_motor_parameters): pole_pairs, "
            "current_max_a and the technology's own (PMSM: stator_resistance_ohm, "
            "flux_linkage_wb, ld_h, lq_h; IM: stator_resistance_ohm, rotor_resistance_ohm, "
            "magnetizing_inductance_h, stator_inductance_h, rotor_inductance_h, "
            "rated_magnetizing_current_a), optionally the iron and mechanical loss "
            "coefficients (0 if left out); null: derived"),
};
static const api_variant loss_variants[] = {
    {"physical", physical_fields, ARRAY_LEN(physical_fields)},
    {"polynomial", poly_fields, ARRAY_LEN(poly_fields)},
    {"table", table_fields, ARRAY_LEN(table_fields)},
    {"efficiency_table", eff_table_fields, ARRAY_LEN(eff_table_fields)},
};
static const api_odesc losses_desc = {.name = "losses",
                                      .tag = "model",
                                      .tag_off = offsetof(api_losses, model),
                                      .variants = loss_variants,
                                      .n_variants = ARRAY_LEN(loss_variants),
                                      .default_variant = 0,
                                      .check = check_losses,
                                      .desc = "motor loss model (MODEL.md 2.1)"};

/* Names and descriptions from the core's table (mot.h), in enum order. */
#define TECH_WIRE(name, wire, desc, ops) wire,
#define TECH_DESC(name, wire, desc, ops) " " wire " (" desc ")"
static const char *const tech_names[] = {MOT_TECH_LIST(TECH_WIRE) NULL};
static const api_fdesc motor_fields[] = {
    ENUM("technology", api_motor, technology, 0, tech_names,
         "motor technology:" MOT_TECH_LIST(TECH_DESC)),
    NUM_REQ("peak_torque_nm", api_motor, peak_torque_nm, 0.0, 20000.0, "peak torque, N m"),
    NUM_REQ("peak_power_w", api_motor, peak_power_w, 0.0, 2e6, "peak power, W"),
    NUM_REQ("max_speed_rpm", api_motor, max_speed_rpm, 0.0, 60000.0, "maximum speed, rpm"),
    NUM_NULL("continuous_torque_nm", api_motor, continuous_torque_nm, 0.0, 20000.0,
             "continuous torque, N m; null: half the peak"),
    NUM_NULL("continuous_power_w", api_motor, continuous_power_w, 0.0, 2e6,
             "continuous power, W; null: half the peak"),
    NUM("rotor_inertia_kgm2", api_motor, rotor_inertia_kgm2, 0.03, 0.0, 10.0,
        "rotor inertia, kg m^2"),
    NUM_POS("generating_torque_scale", api_motor, generating_torque_scale, 1.0, 2.0,
            "generating envelope over the motoring one"),
    {.name = "losses",
     .type = API_F_OBJ,
     .off = offsetof(api_motor, losses),
     .sub = &losses_desc,
     .desc = "loss model; omitted: physical"},
};
static const api_odesc motor_desc = {.name = "motor",
                                     .fields = motor_fields,
                                     .n_fields = ARRAY_LEN(motor_fields),
                                     .check = check_motor};

static const api_fdesc igbt_fields[] = {
    NUM("v_ce0_v", api_inverter, v_ce0_v, 0.8, 0.0, 10.0, "IGBT threshold voltage, V"),
    NUM("r_ce_ohm", api_inverter, r_ce_ohm, 0.001, 0.0, 1.0, "IGBT slope resistance, ohm"),
    NUM("v_f0_v", api_inverter, v_f0_v, 0.9, 0.0, 10.0, "diode threshold voltage, V"),
    NUM("r_f_ohm", api_inverter, r_f_ohm, 0.0008, 0.0, 1.0, "diode slope resistance, ohm"),
    NUM("e_on_off_j", api_inverter, e_on_off_j, 0.040, 0.0, 10.0,
        "turn-on + turn-off energy at v_ref_v, i_ref_a, J"),
    NUM("e_rr_j", api_inverter, e_rr_j, 0.008, 0.0, 10.0, "diode reverse-recovery energy, J"),
    NUM_POS("v_ref_v", api_inverter, v_ref_v, 400.0, 5000.0,
            "reference voltage of the switching energies, V"),
    NUM_POS("i_ref_a", api_inverter, i_ref_a, 450.0, 10000.0,
            "reference current of the switching energies, A"),
    NUM_POS("switching_frequency_hz", api_inverter, switching_frequency_hz, 10000.0, 200000.0,
            "PWM frequency, Hz"),
    NUM("standby_w", api_inverter, standby_w, 30.0, 0.0, 5000.0, "loss when active, W"),
};
static const api_fdesc sic_fields[] = {
    NUM("r_ds_on_ohm", api_inverter, r_ce_ohm, 0.003, 0.0, 1.0, "MOSFET on-resistance, ohm"),
    NUM("v_f0_v", api_inverter, v_f0_v, 0.0, 0.0, 10.0,
        "body-diode threshold, V (0: synchronous rectification)"),
    NUM("r_f_ohm", api_inverter, r_f_ohm, 0.003, 0.0, 1.0, "reverse-conduction resistance, ohm"),
    NUM("e_on_off_j", api_inverter, e_on_off_j, 0.012, 0.0, 10.0,
        "turn-on + turn-off energy at v_ref_v, i_ref_a, J"),
    NUM("e_rr_j", api_inverter, e_rr_j, 0.0005, 0.0, 10.0, "reverse-recovery energy, J"),
    NUM_POS("v_ref_v", api_inverter, v_ref_v, 800.0, 5000.0,
            "reference voltage of the switching energies, V"),
    NUM_POS("i_ref_a", api_inverter, i_ref_a, 400.0, 10000.0,
            "reference current of the switching energies, A"),
    NUM_POS("switching_frequency_hz", api_inverter, switching_frequency_hz, 10000.0, 200000.0,
            "PWM frequency, Hz"),
    NUM("standby_w", api_inverter, standby_w, 30.0, 0.0, 5000.0, "loss when active, W"),
};
static const api_fdesc const_inv_fields[] = {
    {.name = "efficiency",
     .type = API_F_NUM,
     .off = offsetof(api_inverter, efficiency),
     .def = 0.97,
     .lo = 0.5,
     .hi = 1.0,
     .desc = "constant efficiency"},
    NUM("standby_w", api_inverter, standby_w, 0.0, 0.0, 5000.0, "loss when active, W"),
};
static const api_variant inverter_variants[] = {
    {"igbt", igbt_fields, ARRAY_LEN(igbt_fields)},
    {"sic", sic_fields, ARRAY_LEN(sic_fields)},
    {"constant", const_inv_fields, ARRAY_LEN(const_inv_fields)},
    {"ideal", NULL, 0},
};
const api_odesc api_inverter_desc = {.name = "inverter",
                                     .tag = "model",
                                     .tag_off = offsetof(api_inverter, model),
                                     .variants = inverter_variants,
                                     .n_variants = ARRAY_LEN(inverter_variants),
                                     .default_variant = 0,
                                     .desc = "two-level three-phase inverter (MODEL.md 2.2)"};

static const api_fdesc gearbox_fields[] = {
    NUM_REQ("ratio", api_gearbox, ratio, 0.0, 40.0,
            "single-speed ratio i_g (motor speed over wheel speed)"),
    {.name = "mesh_efficiency",
     .type = API_F_NUM,
     .off = offsetof(api_gearbox, mesh_efficiency),
     .def = 0.98,
     .lo = 0.5,
     .hi = 1.0,
     .desc = "mesh efficiency"},
    SPECIAL("spin_loss_nm", api_gearbox, spin_loss_nm, api_dec_spin_loss,
            "{\"type\": \"array\", \"items\": {\"type\": \"number\", \"minimum\": 0}, "
            "\"minItems\": 2, \"maxItems\": 2, \"default\": [0.04, 3.5e-5]}",
            "spin loss torque c0 + c1 w at the input, [N m, N m/(rad/s)]"),
    SPECIAL("decoupler", api_gearbox, decoupler, api_dec_decoupler,
            "{\"oneOf\": [{\"enum\": [\"none\", \"motor_side\", \"wheel_side\"]}, "
            "{\"type\": \"boolean\"}], \"default\": \"none\"}",
            "what an idle drivetrain disconnects: none; motor_side (a clutch between motor and "
            "gearbox: no motor or inverter loss when idle); wheel_side (a half-shaft disconnect: "
            "no gearbox spin either); true means motor_side, false none"),
    NUM("inertia_kgm2", api_gearbox, inertia_kgm2, 0.005, 0.0, 10.0,
        "gearbox inertia at its input, kg m^2"),
};
static const api_odesc gearbox_desc = {
    .name = "gearbox", .fields = gearbox_fields, .n_fields = ARRAY_LEN(gearbox_fields)};

static const api_fdesc drivetrain_fields[] = {
    NUM_NULL(
        "dc_voltage_v", api_drivetrain, dc_voltage_v, 24.0, 2000.0,
        "DC link voltage, V; null: the battery's nominal voltage (cells_series x OCV at SOC 0.5)"),
    {.name = "motor",
     .type = API_F_OBJ,
     .off = offsetof(api_drivetrain, motor),
     .required = true,
     .sub = &motor_desc,
     .desc = "traction motor: ratings and loss model"},
    {.name = "inverter",
     .type = API_F_OBJ,
     .off = offsetof(api_drivetrain, inverter),
     .sub = &api_inverter_desc,
     .desc = "inverter; omitted: igbt with MODEL.md defaults"},
    {.name = "gearbox",
     .type = API_F_OBJ,
     .off = offsetof(api_drivetrain, gearbox),
     .required = true,
     .sub = &gearbox_desc,
     .desc = "single-speed gearbox"},
};
const api_odesc api_drivetrain_desc = {.name = "drivetrain",
                                       .fields = drivetrain_fields,
                                       .n_fields = ARRAY_LEN(drivetrain_fields),
                                       .desc = "motor + inverter + single-speed gearbox"};

static const char *const layout_names[] = {"independent", "axle", "none", NULL};
static const api_fdesc axle_fields[] = {
    ENUM("layout", api_axle, layout, 0, layout_names,
         "independent: one drivetrain per wheel; axle: one with an open differential; none"),
    {.name = "drivetrain",
     .type = API_F_OBJ,
     .off = offsetof(api_axle, drivetrain),
     .nullable = true,
     .flag_off = offsetof(api_axle, has_drivetrain),
     .sub = &api_drivetrain_desc},
};
static const api_odesc axle_desc = {
    .name = "axle", .fields = axle_fields, .n_fields = ARRAY_LEN(axle_fields), .check = check_axle};

static const api_fdesc road_load_fields[] = {
    NUM("a_n", api_road_load, a_n, 0.0, 0.0, 20000.0, "coast-down A, N"),
    NUM("b_n_per_mps", api_road_load, b_n_per_mps, 0.0, -100.0, 1000.0, "coast-down B, N/(m/s)"),
    NUM("c_n_per_mps2", api_road_load, c_n_per_mps2, 0.0, 0.0, 50.0, "coast-down C, N/(m/s)^2"),
    BOOL("includes_driveline_drag", api_road_load, includes_driveline_drag, 1,
         "the coast-down was driven with the drivetrains coupled, so A/B/C hold their zero-torque "
         "drag: it is taken out of the road load at each speed and counted once, as drivetrain "
         "loss (MODEL.md 1)"),
};
static const api_odesc road_load_desc = {
    .name = "road_load",
    .fields = road_load_fields,
    .n_fields = ARRAY_LEN(road_load_fields),
    .desc = "EPA target coefficients: F = A + B V + C V^2 on level road"};

static const api_fdesc vehicle_fields[] = {
    {.name = "mass_kg",
     .type = API_F_NUM,
     .off = offsetof(api_vehicle, mass_kg),
     .required = true,
     .lo = 50.0,
     .hi = 100000.0,
     .desc = "curb or test mass, kg"},
    NUM("payload_kg", api_vehicle, payload_kg, 0.0, 0.0, 50000.0, "payload added to mass_kg, kg"),
    {.name = "wheel_radius_m",
     .type = API_F_NUM,
     .off = offsetof(api_vehicle, wheel_radius_m),
     .required = true,
     .lo = 0.1,
     .hi = 2.0,
     .desc = "dynamic wheel radius, m"},
    NUM_REQ("wheelbase_m", api_vehicle, wheelbase_m, 0.0, 20.0, "wheelbase, m"),
    NUM_REQ("cg_to_front_m", api_vehicle, cg_to_front_m, 0.0, 20.0,
            "centre of gravity to front axle, m"),
    NUM_REQ("cg_height_m", api_vehicle, cg_height_m, 0.0, 5.0, "centre of gravity height, m"),
    NUM("track_m", api_vehicle, track_m, 1.6, 0.3, 5.0, "track width, m"),
    {.name = "drag_coefficient",
     .type = API_F_NUM,
     .off = offsetof(api_vehicle, drag_coefficient),
     .required = true,
     .nullable = true,
     .lo = 0.0,
     .lo_open = true,
     .hi = 3.0,
     .desc = "drag coefficient C_d; required unless road_load is given"},
    {.name = "frontal_area_m2",
     .type = API_F_NUM,
     .off = offsetof(api_vehicle, frontal_area_m2),
     .required = true,
     .nullable = true,
     .lo = 0.0,
     .lo_open = true,
     .hi = 30.0,
     .desc = "frontal area, m^2; required unless road_load is given"},
    {.name = "rolling_resistance",
     .type = API_F_NUM,
     .off = offsetof(api_vehicle, rolling_resistance),
     .required = true,
     .nullable = true,
     .lo = 0.0,
     .hi = 0.1,
     .desc = "rolling resistance coefficient f0; required unless road_load is given"},
    NUM("rolling_resistance_speed_s2_m2", api_vehicle, rolling_resistance_speed_s2_m2, 0.0, 0.0,
        1e-3, "speed term f2 of f_r = f0 + f2 V^2, s^2/m^2"),
    {.name = "road_load",
     .type = API_F_OBJ,
     .off = offsetof(api_vehicle, road_load),
     .nullable = true,
     .flag_off = offsetof(api_vehicle, has_road_load),
     .sub = &road_load_desc,
     .desc = "coast-down coefficients instead of drag and rolling resistance"},
    NUM("wheel_inertia_kgm2", api_vehicle, wheel_inertia_kgm2, 1.0, 0.0, 100.0,
        "inertia of one wheel with tyre, kg m^2"),
    NUM("adhesion", api_vehicle, adhesion, 0.9, 0.05, 2.0, "tyre-road friction coefficient"),
    NUM("air_density_kg_m3", api_vehicle, air_density_kg_m3, 1.2, 0.5, 2.0, "air density, kg/m^3"),
    NUM("aux_power_w", api_vehicle, aux_power_w, 300.0, 0.0, 50000.0,
        "auxiliary load on the battery, W"),
    NUM("wind_speed_kmh", api_vehicle, wind_speed_kmh, 0.0, -200.0, 200.0,
        "wind along the direction of travel (tail wind positive), km/h"),
    NUM_NULL("speed_limit_kmh", api_vehicle, speed_limit_kmh, 5.0, 600.0,
             "electronic top-speed limiter, km/h; null: none"),
};
static const api_odesc vehicle_desc = {.name = "vehicle",
                                       .fields = vehicle_fields,
                                       .n_fields = ARRAY_LEN(vehicle_fields),
                                       .check = check_vehicle};

static const api_fdesc battery_fields[] = {
    INT("cells_series", api_battery, cells_series, 96, 1, 1000, "cells in series"),
    INT("cells_parallel", api_battery, cells_parallel, 4, 1, 1000, "cells in parallel"),
    NUM_POS("cell_capacity_ah", api_battery, cell_capacity_ah, 50.0, 2000.0, "cell capacity, Ah"),
    NUM_POS("cell_mass_kg", api_battery, cell_mass_kg, 0.9, 100.0, "cell mass, kg"),
    NUM("soc_initial", api_battery, soc_initial, 0.9, 0.0, 1.0, "state of charge at the start"),
    NUM("soc_min", api_battery, soc_min, 0.05, 0.0, 1.0, "lowest usable state of charge"),
    NUM("soc_max", api_battery, soc_max, 1.0, 0.0, 1.0, "highest usable state of charge"),
    SPECIAL("ocv_v", api_battery, ocv_v, api_dec_ocv, SOC_SCHEMA,
            "cell open-circuit voltage over SOC, V (default: NMC, MODEL.md 3)"),
    SPECIAL("r0_ohm", api_battery, r0_ohm, api_dec_r0, SOC_SCHEMA,
            "cell ohmic resistance over SOC, ohm"),
    NUM("rc_resistance_ohm", api_battery, rc_resistance_ohm, 0.0, 0.0, 10.0,
        "cell RC-branch resistance, ohm (0: Rint model)"),
    NUM("rc_capacitance_f", api_battery, rc_capacitance_f, 0.0, 0.0, 1e7,
        "cell RC-branch capacitance, F"),
    NUM_POS("max_discharge_c_rate", api_battery, max_discharge_c_rate, 5.0, 100.0,
            "discharge current limit, C"),
    NUM_POS("max_charge_c_rate", api_battery, max_charge_c_rate, 2.0, 100.0,
            "charge (regen) current limit, C"),
    NUM_POS("cell_voltage_min_v", api_battery, cell_voltage_min_v, 2.8, 6.0,
            "lowest cell terminal voltage, V"),
    NUM_POS("cell_voltage_max_v", api_battery, cell_voltage_max_v, 4.25, 6.0,
            "highest cell terminal voltage, V"),
    {.name = "charge_efficiency",
     .type = API_F_NUM,
     .off = offsetof(api_battery, charge_efficiency),
     .def = 0.86, /* NREL FASTSim's chg_eff (docs/drivetrain.md "Defaults and their sources") */
     .lo = 0.5,
     .hi = 1.0,
     .desc = "wall to battery efficiency of the charger (0.86: NREL FASTSim's default)"},
};
const api_odesc api_battery_desc = {.name = "battery",
                                    .fields = battery_fields,
                                    .n_fields = ARRAY_LEN(battery_fields),
                                    .check = check_battery};

static const char *const model_names[] = {"quasi-static", "forward", NULL};
static const char *const axle_names[] = {"auto", "front", "rear", NULL};
#define BRAKING_WIRE(name, wire, desc) wire,
#define BRAKING_DESC(name, wire, desc) " " wire " (" desc ")"
static const char *const braking_names[] = {ALLOC_BRAKING_LIST(BRAKING_WIRE) NULL};
#define BRAKING_DESCS ALLOC_BRAKING_LIST(BRAKING_DESC)
static const api_fdesc options_fields[] = {
    ENUM("model", api_options, model, 0, model_names,
         "quasi-static backward model or forward model with a PI driver"),
    {.name = "dt_s",
     .type = API_F_NUM,
     .off = offsetof(api_options, dt_s),
     .def = 1.0,
     .lo = 0.001,
     .hi = 10.0,
     .desc = "time step, s; smaller than the cycle's sample interval resamples it"},
    BOOL("traces", api_options, traces, 0, "return per-step traces"),
    NUM_NULL("trace_interval_s", api_options, trace_interval_s, 0.001, 3600.0,
             "traces: keep the first sample, then each at least this long after the last kept, "
             "and the last; null: every step, or as many as fit where the answer would carry "
             "more than 50,000 samples over its strategies"),
    ENUM("primary_axle", api_options, primary_axle, 0, axle_names,
         "the axle SA and CA drive alone: auto (the one whose single-axle operation loses less, "
         "docs/allocation.md), front or rear"),
    NUM("front_ratio_min", api_options, front_ratio_min, 0.0, 0.0, 1.0,
        "lowest front-to-total torque ratio r (the thesis' understeer rule: 0.5)"),
    NUM("front_ratio_max", api_options, front_ratio_max, 1.0, 0.0, 1.0,
        "highest front-to-total torque ratio r"),
    ENUM("braking_distribution", api_options, braking, 0, braking_names,
         "how braking may be split between the axles:" BRAKING_DESCS),
    NUM("regen_full_kmh", api_options, regen_full_kmh, 10.0, 0.0, 100.0,
        "full regenerative braking above, km/h"),
    NUM("regen_min_kmh", api_options, regen_min_kmh, 3.0, 0.0, 100.0,
        "no regenerative braking below, km/h"),
    SPECIAL("gradeability_speeds_kmh", api_options, gradeability_speeds_kmh, api_dec_grade_speeds,
            "{\"type\": \"array\", \"items\": {\"type\": \"number\", \"minimum\": 0}, "
            "\"minItems\": 1, \"maxItems\": 16, \"default\": [10, 30, 60, 100]}",
            "speeds at which perf reports gradeability, km/h"),
};
static const api_odesc options_desc = {.name = "options",
                                       .fields = options_fields,
                                       .n_fields = ARRAY_LEN(options_fields),
                                       .check = check_options};

static const api_fdesc spec_fields[] = {
    SPECIAL("name", api_spec, name, api_dec_name,
            "{\"type\": \"string\", \"minLength\": 1, \"maxLength\": 63, \"default\": \"custom\"}",
            "name of the vehicle or study"),
    {.name = "vehicle",
     .type = API_F_OBJ,
     .off = offsetof(api_spec, vehicle),
     .required = true,
     .sub = &vehicle_desc,
     .desc = "body, tyres and environment"},
    SPECIAL("powertrain", api_spec, name, api_dec_expanded,
            "{\"type\": \"object\", \"additionalProperties\": false, \"required\": [\"drive\", "
            "\"motors\", \"rated_power_kw\"], \"properties\": {\"drive\": {\"enum\": [\"front\", "
            "\"rear\", \"awd\"]}, \"motors\": {\"type\": \"integer\", \"minimum\": 1, \"maximum\": "
            "4}, \"rated_power_kw\": {\"type\": \"number\", \"minimum\": 1, \"maximum\": 2000}}}",
            "instead of front and rear: a car from public test data (drive layout, motor count, "
            "total rated power, kW), expanded into drivetrains and the missing geometry by the "
            "rules of docs/spec.md; the result's spec shows the expansion"),
    {.name = "front",
     .type = API_F_OBJ,
     .off = offsetof(api_spec, front),
     .required = true,
     .sub = &axle_desc,
     .desc = "front axle: layout and drivetrain"},
    {.name = "rear",
     .type = API_F_OBJ,
     .off = offsetof(api_spec, rear),
     .sub = &axle_desc,
     .desc = "rear axle; omitted: the same as front"},
    {.name = "battery",
     .type = API_F_OBJ,
     .off = offsetof(api_spec, battery),
     .sub = &api_battery_desc,
     .desc = "traction battery; omitted: every default"},
    SPECIAL("cycle", api_spec, cycle, api_dec_cycle,
            "{\"oneOf\": [{\"type\": \"string\"}, {\"type\": \"object\", \"additionalProperties\": "
            "false, \"properties\": {\"name\": {\"type\": \"string\"}, \"time_s\": {\"type\": "
            "\"array\", \"items\": {\"type\": \"number\"}}, \"speed_kmh\": {\"type\": \"array\", "
            "\"items\": {\"type\": \"number\"}}, \"grade_pct\": {\"type\": \"array\", \"items\": "
            "{\"type\": \"number\"}}, \"csv\": {\"type\": \"string\"}}}], \"default\": "
            "\"wltc_class3b\"}",
            "a built-in cycle name, arrays of time, speed and optional grade and yaw moment, or "
            "CSV text"),
    {.name = "strategies",
     .type = API_F_SPECIAL,
     .off = offsetof(api_spec, strategies),
     .special = api_dec_strategies,
     .schema = "{\"type\": \"array\", \"minItems\": 1, \"uniqueItems\": true}",
     .enums = strategy_names,
     .desc = "torque distribution strategies to compare; default all:" STRATEGY_DESCS},
    {.name = "options",
     .type = API_F_OBJ,
     .off = offsetof(api_spec, options),
     .sub = &options_desc,
     .desc = "simulation and report options; omitted: every default"},
};
const api_odesc api_spec_desc = {.name = "spec",
                                 .fields = spec_fields,
                                 .n_fields = ARRAY_LEN(spec_fields),
                                 .desc = "an evtorque vehicle spec (DESIGN.md \"The spec\"); "
                                         "any object may be {\"preset\": NAME, ...overrides}"};

cJSON *api_spec_schema(void)
{
    cJSON *s = api_odesc_schema(&api_spec_desc);
    cJSON_AddStringToObject(s, "$schema", "https://json-schema.org/draft/2020-12/schema");
    cJSON_AddStringToObject(s, "$id", "evtorque/spec.json");
    return s;
}
