/*
 * api_size.c - sizing by bisection on a power scale and a fixed point on mass.
 *
 * The base spec's drivetrains keep their shape (front/rear split, base speed = P/T, continuous
 * share, technology); one scale s multiplies every drivetrain's peak and continuous torque and
 * power. For each performance requirement the least s that meets it is found by bisection on
 * `perf` (monotone in s); the largest is the design's, and its requirement is binding. The
 * gear ratio is the base ratio clamped into its feasible window: at most the ratio at which
 * the motors reach top speed, at least the ratio whose wheel torque holds the start grade.
 * The battery gets as many parallel strings as the range needs on the range cycle (I-CA,
 * usable energy between the SOC limits). Battery and motor masses change the vehicle mass;
 * the loop repeats until the mass moves by less than 0.1 kg.
 * Thread-safety: reentrant.
 */
#include "api_size.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_decode.h"
#include "api_model.h"
#include "api_perf.h"
#include "api_sim.h"
#include "api_spec.h"

#define MASS_TOL_KG 0.1
#define ITER_MAX    30
#define S_MAX_CAP   40.0 /* the largest power scale tried, within the spec's own bounds */

typedef struct grade_req {
    double grade_pct, speed_kmh;
} grade_req;

typedef struct size_req {
    double top_speed_kmh, accel_0_100_s, start_grade_pct, range_km; /* NaN: not required */
    size_t n_grades;
    grade_req grades[8];
    char range_cycle[64];
    /* constraints */
    double motor_max_speed_rpm, dc_link_voltage_v, specific_energy_wh_kg, energy_density_wh_l,
        power_density_kw_kg, start_mass_kg;
} size_req;

/* ---------- decoding the request ---------- */

static int dec_grades(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    size_req *r = (size_req *)((char *)m - offsetof(size_req, n_grades));
    r->n_grades = 0;
    if (!item || cJSON_IsNull(item)) {
        *norm = cJSON_CreateArray();
        return 0;
    }
    if (!cJSON_IsArray(item) || cJSON_GetArraySize(item) > 8)
        return api_fail(err, 422, "wrong_type", path, "%s: expected up to 8 {\"grade_pct\", \"speed_kmh\"}", path);
    char p[256], q[256];
    for (const cJSON *c = item->child; c; c = c->next, r->n_grades++) {
        api_path_index(p, sizeof p, path, r->n_grades);
        const cJSON *g = cJSON_GetObjectItemCaseSensitive(c, "grade_pct");
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(c, "speed_kmh");
        if (!cJSON_IsObject(c) || cJSON_GetArraySize(c) != 2)
            return api_fail(err, 422, "wrong_type", p, "%s: expected {\"grade_pct\", \"speed_kmh\"}", p);
        if (api_get_number(g, api_path_join(q, sizeof q, p, "grade_pct"), 0.0, 100.0, &r->grades[r->n_grades].grade_pct, err) ||
            api_get_number(v, api_path_join(q, sizeof q, p, "speed_kmh"), 0.0, 400.0, &r->grades[r->n_grades].speed_kmh, err))
            return -1;
    }
    *norm = cJSON_Duplicate(item, 1);
    return 0;
}

static int dec_cycle_name(const cJSON *item, void *m, const char *path, cJSON **norm, api_error *err)
{
    const char *name = item ? cJSON_GetStringValue(item) : "wltc_class3b";
    if (!name || !cyc_builtin_find(name))
        return api_fail(err, 422, "unknown_cycle", path, "%s: expected a built-in cycle name", path);
    snprintf(m, 64, "%s", name);
    *norm = cJSON_CreateString(name);
    return 0;
}

#define RNUM(n, m, l, h, ds)                                                                    \
    {.name = n, .type = API_F_NUM, .off = offsetof(size_req, m), .nullable = true, .def = NAN,  \
     .lo = l, .lo_open = true, .hi = h, .desc = ds}
static const api_fdesc req_fields[] = {
    RNUM("top_speed_kmh", top_speed_kmh, 0.0, 500.0, "top speed, km/h"),
    RNUM("accel_0_100_s", accel_0_100_s, 0.0, 100.0, "0-100 km/h time, s"),
    {.name = "gradeability", .type = API_F_SPECIAL, .off = offsetof(size_req, n_grades), .special = dec_grades,
     .schema = "{\"type\": \"array\"}", .desc = "grades to hold at speeds"},
    RNUM("start_grade_pct", start_grade_pct, 0.0, 100.0, "steepest standing-start grade, %"),
    RNUM("range_km", range_km, 0.0, 5000.0, "range on range_cycle, km"),
    {.name = "range_cycle", .type = API_F_SPECIAL, .off = offsetof(size_req, range_cycle), .special = dec_cycle_name,
     .schema = "{\"type\": \"string\"}", .desc = "built-in cycle of the range requirement"},
};
static const api_odesc req_desc = {.name = "requirements", .fields = req_fields,
                                   .n_fields = sizeof req_fields / sizeof req_fields[0]};
static const api_fdesc con_fields[] = {
    RNUM("motor_max_speed_rpm", motor_max_speed_rpm, 0.0, 60000.0, "motor speed limit, rpm; null: the base's"),
    RNUM("dc_link_voltage_v", dc_link_voltage_v, 24.0, 2000.0, "nominal DC link voltage, V; null: the base battery's"),
    RNUM("battery_specific_energy_wh_per_kg", specific_energy_wh_kg, 10.0, 1000.0, "cell specific energy; null: the base cell's"),
    RNUM("battery_energy_density_wh_per_l", energy_density_wh_l, 10.0, 2000.0, "cell energy density (reported volume); null: 600"),
    RNUM("motor_power_density_kw_per_kg", power_density_kw_kg, 0.1, 50.0, "motor power density; null: 2.5"),
    RNUM("start_mass_kg", start_mass_kg, 50.0, 100000.0, "where the mass fixed point starts; null: the base's mass"),
};
static const api_odesc con_desc = {.name = "constraints", .fields = con_fields,
                                   .n_fields = sizeof con_fields / sizeof con_fields[0]};

/* ---------- a candidate design ---------- */

typedef struct design {
    double s, s_max, ratio[2], mass_kg;
    int cells_series, cells_parallel;
    double cell_mass_kg;
} design;

static cJSON *at(cJSON *o, const char *a, const char *b, const char *c)
{
    cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);
    if (b)
        x = cJSON_GetObjectItemCaseSensitive(x, b);
    if (c)
        x = cJSON_GetObjectItemCaseSensitive(x, c);
    return x;
}

static void set_num(cJSON *o, const char *key, double v)
{
    if (cJSON_GetObjectItemCaseSensitive(o, key))
        cJSON_ReplaceItemInObjectCaseSensitive(o, key, cJSON_CreateNumber(v));
    else
        cJSON_AddNumberToObject(o, key, v);
}

/* The base's normalised spec with a design applied. Ownership: a new cJSON. */
static cJSON *design_spec(const cJSON *base, const design *d, const size_req *r)
{
    cJSON *s = cJSON_Duplicate(base, 1);
    static const char *const axles[2] = {"front", "rear"};
    for (int k = 0; k < 2; k++) {
        cJSON *m = at(s, axles[k], "drivetrain", "motor");
        if (!m)
            continue;
        const char *keys[] = {"peak_torque_nm", "peak_power_w", "continuous_torque_nm", "continuous_power_w"};
        const cJSON *bm = at((cJSON *)base, axles[k], "drivetrain", "motor");
        for (int j = 0; j < 4; j++)
            set_num(m, keys[j], d->s * cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(bm, keys[j])));
        if (!isnan(r->motor_max_speed_rpm))
            set_num(m, "max_speed_rpm", r->motor_max_speed_rpm);
        set_num(at(s, axles[k], "drivetrain", "gearbox"), "ratio", d->ratio[k]);
    }
    cJSON *b = cJSON_GetObjectItemCaseSensitive(s, "battery");
    set_num(b, "cells_series", d->cells_series);
    set_num(b, "cells_parallel", d->cells_parallel);
    set_num(b, "cell_mass_kg", d->cell_mass_kg);
    set_num(cJSON_GetObjectItemCaseSensitive(s, "vehicle"), "mass_kg", d->mass_kg);
    cJSON_DeleteItemFromObjectCaseSensitive(s, "cycle");
    cJSON_AddStringToObject(s, "cycle", r->range_cycle);
    return s;
}

static int decode(const cJSON *doc, api_spec *out, api_error *err)
{
    return api_spec_decode(doc, out, err);
}

/* perf of a design. Ownership: a new cJSON, or NULL with err. */
static cJSON *perf_of(const cJSON *base, const design *d, const size_req *r, api_error *err)
{
    cJSON *doc = design_spec(base, d, r);
    api_spec s;
    cJSON *p = decode(doc, &s, err) == 0 ? api_perf_run(&s, err) : NULL;
    if (p)
        api_spec_free(&s);
    cJSON_Delete(doc);
    return p;
}

static double num(const cJSON *o, const char *k)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsNumber(x) ? x->valuedouble : (double)NAN;
}

/* How far requirement k is from being met by a perf result: <= 0 met, > 0 missed (relative). */
enum { R_TOP, R_ACCEL, R_START, R_GRADE0 };

static double shortfall(const cJSON *p, const size_req *r, int k)
{
    switch (k) {
    case R_TOP:
        return 1.0 - num(p, "top_speed_kmh") / r->top_speed_kmh;
    case R_ACCEL: {
        const double t = num(p, "accel_0_100_s");
        return isnan(t) ? 1.0 : t / r->accel_0_100_s - 1.0;
    }
    case R_START:
        return 1.0 - num(p, "start_grade_pct") / r->start_grade_pct;
    default: {
        /* gradeability: the grade at the requirement's speed, from perf's own list */
        const grade_req *g = &r->grades[k - R_GRADE0];
        const cJSON *list = cJSON_GetObjectItemCaseSensitive(p, "gradeability");
        for (const cJSON *c = list ? list->child : NULL; c; c = c->next)
            if (num(c, "speed_kmh") == g->speed_kmh)
                return 1.0 - num(c, "grade_pct") / g->grade_pct;
        return 1.0;
    }
    }
}

static bool required(const size_req *r, int k)
{
    return k == R_TOP ? !isnan(r->top_speed_kmh)
         : k == R_ACCEL ? !isnan(r->accel_0_100_s)
         : k == R_START ? !isnan(r->start_grade_pct)
                        : (size_t)(k - R_GRADE0) < r->n_grades;
}

static const char *req_name(int k)
{
    static const char *const names[] = {"top_speed_kmh", "accel_0_100_s", "start_grade_pct"};
    return k < R_GRADE0 ? names[k] : "gradeability";
}

/* The base spec with gradeability speeds set to the requirements'. */
static void set_grade_speeds(cJSON *base, const size_req *r)
{
    cJSON *a = cJSON_CreateArray();
    double last = -1.0;
    for (size_t i = 0; i < r->n_grades; i++) /* perf wants increasing speeds */
        if (r->grades[i].speed_kmh > last)
            cJSON_AddItemToArray(a, cJSON_CreateNumber(last = r->grades[i].speed_kmh));
    if (cJSON_GetArraySize(a) == 0)
        cJSON_AddItemToArray(a, cJSON_CreateNumber(60));
    cJSON_ReplaceItemInObjectCaseSensitive(cJSON_GetObjectItemCaseSensitive(base, "options"),
                                           "gradeability_speeds_kmh", a);
}

/* Least power scale meeting requirement k; 1 with *best (the shortfall at S_MAX) if none. */
static int least_scale(const cJSON *base, const design *d, const size_req *r, int k, double *s_out,
                       double *best, api_error *err)
{
    design t = *d;
    t.s = d->s_max;
    cJSON *p = perf_of(base, &t, r, err);
    if (!p)
        return -1;
    *best = shortfall(p, r, k);
    cJSON_Delete(p);
    if (*best > 1e-12)
        return 1;
    double lo = log(1e-3), hi = log(d->s_max);
    for (int it = 0; it < 40 && hi - lo > 1e-7; it++) {
        t.s = exp(0.5 * (lo + hi));
        p = perf_of(base, &t, r, err);
        if (!p)
            return -1;
        if (shortfall(p, r, k) <= 0.0)
            hi = 0.5 * (lo + hi);
        else
            lo = 0.5 * (lo + hi);
        cJSON_Delete(p);
    }
    *s_out = exp(hi);
    return 0;
}

static int infeasible(api_error *err, int k, const size_req *r, double best, double s_max)
{
    char path[96];
    snprintf(path, sizeof path, "/requirements/%s", req_name(k));
    const double want = k == R_TOP ? r->top_speed_kmh : k == R_ACCEL ? r->accel_0_100_s
                      : k == R_START ? r->start_grade_pct : r->grades[k - R_GRADE0].grade_pct;
    const double got = k == R_ACCEL ? want * (1.0 + best) : want * (1.0 - best);
    return api_fail(err, 422, "infeasible", path, "infeasible: %s %g cannot be met; with %g times "
                    "the base power the best is %.3g (short by %.1f %%), held back by adhesion or "
                    "the speed limit rather than power", req_name(k), want, s_max, got, 100.0 * best);
}

typedef struct mass_model {
    double base_mass, base_battery, base_motor, power_density_w_kg;
    int base_cells;
} mass_model;

static double mass_of(const mass_model *mm, const design *d, double motor_w)
{
    return mm->base_mass - mm->base_battery - mm->base_motor +
           d->cells_series * d->cells_parallel * d->cell_mass_kg + motor_w / mm->power_density_w_kg;
}

/* Installed peak motor power of the base (sum over drivetrains). */
static double base_power(const api_spec *b)
{
    return api_axle_drivetrains(&b->front) * b->front.drivetrain.motor.peak_power_w +
           api_axle_drivetrains(&b->rear) * b->rear.drivetrain.motor.peak_power_w;
}

/* Simulate the range cycle with I-CA: the range (km) of design d. */
static double range_of(const cJSON *base, const design *d, const size_req *r, cJSON **result, api_error *err)
{
    cJSON *doc = design_spec(base, d, r);
    cJSON *st = cJSON_CreateArray();
    cJSON_AddItemToArray(st, cJSON_CreateString("ICA"));
    cJSON_ReplaceItemInObjectCaseSensitive(doc, "strategies", st);
    api_spec s;
    cJSON *out = decode(doc, &s, err) == 0 ? api_simulate_run(&s, err) : NULL;
    if (out)
        api_spec_free(&s);
    cJSON_Delete(doc);
    if (!out)
        return NAN;
    const double km = num(at(out, "results", "ICA", NULL), "range_km");
    if (result)
        *result = out;
    else
        cJSON_Delete(out);
    return km;
}

/* The ratio window of an axle: top speed at the motor speed limit, start grade held. */
static void ratio_window(const api_spec *b, const size_req *r, int axle, double *lo, double *hi)
{
    const api_axle *a = axle ? &b->rear : &b->front;
    const double w_max = ev_rpm_to_rad_s(isnan(r->motor_max_speed_rpm) ? a->drivetrain.motor.max_speed_rpm
                                                                         : r->motor_max_speed_rpm);
    *hi = isnan(r->top_speed_kmh) ? 40.0 : w_max * b->vehicle.wheel_radius_m / ev_kmh_to_m_s(r->top_speed_kmh);
    *lo = 0.0;
}

static int size_loop(const cJSON *base_doc, const api_spec *b, const size_req *r, design *d,
                     double m_start, int *iterations, bool *converged, int *binding, api_error *err)
{
    const mass_model mm = {b->vehicle.mass_kg,
                           b->battery.cells_series * b->battery.cells_parallel * b->battery.cell_mass_kg,
                           base_power(b) / (1e3 * (isnan(r->power_density_kw_kg) ? 2.5 : r->power_density_kw_kg)),
                           1e3 * (isnan(r->power_density_kw_kg) ? 2.5 : r->power_density_kw_kg), 0};
    d->mass_kg = m_start;
    for (int k = 0; k < 2; k++) {
        double lo, hi;
        ratio_window(b, r, k, &lo, &hi);
        const double base_ratio = (k ? b->rear : b->front).drivetrain.gearbox.ratio;
        d->ratio[k] = fmin(base_ratio, hi * (1.0 - 1e-9));
    }
    *converged = false;
    for (*iterations = 1; *iterations <= ITER_MAX; (*iterations)++) {
        double s = 1e-3;
        *binding = -1;
        for (int k = 0; k < R_GRADE0 + (int)r->n_grades; k++) {
            if (!required(r, k))
                continue;
            double sk = 0.0, best = 0.0;
            const int rc = least_scale(base_doc, d, r, k, &sk, &best, err);
            if (rc < 0)
                return -1;
            if (rc > 0)
                return infeasible(err, k, r, best, d->s_max);
            if (sk > s) {
                s = sk;
                *binding = k;
            }
        }
        d->s = s;
        if (!isnan(r->range_km)) {
            const double km = range_of(base_doc, d, r, NULL, err);
            if (isnan(km))
                return -1;
            d->cells_parallel = (int)fmax(1.0, ceil(d->cells_parallel * r->range_km / km - 1e-9));
        }
        const double m_new = mass_of(&mm, d, s * base_power(b));
        const double moved = fabs(m_new - d->mass_kg);
        d->mass_kg = m_new;
        if (moved < MASS_TOL_KG) {
            *converged = true;
            break;
        }
    }
    return 0;
}

static cJSON *requirements_table(const size_req *r, const cJSON *perf, double range_km)
{
    cJSON *t = cJSON_CreateObject();
    const struct {
        const char *name;
        double want, got;
        bool at_least;
    } rows[] = {{"top_speed_kmh", r->top_speed_kmh, num(perf, "top_speed_kmh"), true},
                {"accel_0_100_s", r->accel_0_100_s, num(perf, "accel_0_100_s"), false},
                {"start_grade_pct", r->start_grade_pct, num(perf, "start_grade_pct"), true},
                {"range_km", r->range_km, range_km, true}};
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        if (isnan(rows[i].want))
            continue;
        cJSON *o = cJSON_AddObjectToObject(t, rows[i].name);
        cJSON_AddNumberToObject(o, "required", rows[i].want);
        cJSON_AddItemToObject(o, "achieved", isnan(rows[i].got) ? cJSON_CreateNull() : cJSON_CreateNumber(rows[i].got));
        cJSON_AddNumberToObject(o, "margin_pct", 100.0 * (rows[i].at_least ? rows[i].got / rows[i].want - 1.0
                                                                              : 1.0 - rows[i].got / rows[i].want));
    }
    return t;
}

static cJSON *drivetrains_info(const api_spec *s, const size_req *r, double mass_density_w_kg)
{
    cJSON *o = cJSON_CreateObject();
    const api_axle *axles[2] = {&s->front, &s->rear};
    static const char *const names[2] = {"front", "rear"};
    for (int k = 0; k < 2; k++) {
        if (api_axle_drivetrains(axles[k]) == 0)
            continue;
        const api_motor *m = &axles[k]->drivetrain.motor;
        cJSON *d = cJSON_AddObjectToObject(o, names[k]);
        cJSON_AddNumberToObject(d, "drivetrains", api_axle_drivetrains(axles[k]));
        cJSON_AddNumberToObject(d, "peak_torque_nm", m->peak_torque_nm);
        cJSON_AddNumberToObject(d, "peak_power_w", m->peak_power_w);
        cJSON_AddNumberToObject(d, "continuous_torque_nm", m->continuous_torque_nm);
        cJSON_AddNumberToObject(d, "continuous_power_w", m->continuous_power_w);
        cJSON_AddNumberToObject(d, "base_speed_rpm", ev_rad_s_to_rpm(m->peak_power_w / m->peak_torque_nm));
        cJSON_AddNumberToObject(d, "max_speed_rpm", m->max_speed_rpm);
        cJSON_AddNumberToObject(d, "motor_mass_kg", m->peak_power_w / mass_density_w_kg);
        double lo, hi;
        ratio_window(s, r, k, &lo, &hi);
        /* the least ratio (both axles scaled alike) whose wheel torque still holds the start grade */
        if (!isnan(r->start_grade_pct)) {
            veh_params vp;
            api_spec_vehicle_params(s, &vp);
            veh_road_load rl;
            veh_road_load_eval(&vp, 1e-6, ev_grade_pct_to_rad(r->start_grade_pct), &rl);
            double t_motor = 0.0;
            for (int j = 0; j < 2; j++)
                t_motor += api_axle_drivetrains(axles[j]) * axles[j]->drivetrain.motor.peak_torque_nm *
                           axles[j]->drivetrain.gearbox.mesh_efficiency *
                           axles[j]->drivetrain.gearbox.ratio / axles[k]->drivetrain.gearbox.ratio;
            lo = veh_road_load_total_n(&rl) * vp.wheel_radius_m / t_motor;
        }
        cJSON *win = cJSON_AddArrayToObject(d, "ratio_window");
        cJSON_AddItemToArray(win, cJSON_CreateNumber(lo));
        cJSON_AddItemToArray(win, cJSON_CreateNumber(hi));
        cJSON_AddNumberToObject(d, "ratio", axles[k]->drivetrain.gearbox.ratio);
        const double v_hat = 0.95 * api_battery_nominal_voltage_v(&s->battery) / sqrt(3.0);
        cJSON_AddNumberToObject(d, "inverter_current_peak_a", m->peak_power_w / (1.5 * v_hat * 0.85));
    }
    return o;
}

static cJSON *battery_info(const api_spec *s, double density_wh_l)
{
    bat_params p;
    api_battery_params(&s->battery, &p);
    const api_battery *b = &s->battery;
    const double cells = (double)b->cells_series * b->cells_parallel;
    const double nominal_wh = bat_ocv_v(&p, 0.5) * b->cells_parallel * b->cell_capacity_ah;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "cells_series", b->cells_series);
    cJSON_AddNumberToObject(o, "cells_parallel", b->cells_parallel);
    cJSON_AddNumberToObject(o, "capacity_ah", b->cells_parallel * b->cell_capacity_ah);
    cJSON_AddNumberToObject(o, "nominal_voltage_v", bat_ocv_v(&p, 0.5));
    cJSON_AddNumberToObject(o, "energy_kwh", nominal_wh / 1e3);
    cJSON_AddNumberToObject(o, "usable_energy_kwh", bat_usable_energy_j(&p) / 3.6e6);
    cJSON_AddNumberToObject(o, "mass_kg", cells * b->cell_mass_kg);
    cJSON_AddNumberToObject(o, "volume_l", nominal_wh / density_wh_l);
    return o;
}

/* Size a base spec (JSON, presets allowed) for decoded requirements. Ownership: new cJSON. */
static cJSON *size_from(const cJSON *b, const size_req *rq, api_error *err)
{
    cJSON *out = NULL, *base_norm = NULL, *design_doc = NULL, *perf = NULL, *sim = NULL;
    api_spec base = {0}, des = {0};
    size_req r = *rq;
    if (api_spec_decode(b, &base, err)) {
        char inner[sizeof err->path];
        snprintf(inner, sizeof inner, "%s", err->path);
        snprintf(err->path, sizeof err->path, "/base%.250s", inner);
        goto done;
    }
    base_norm = cJSON_Duplicate(base.normalized, 1);
    set_grade_speeds(base_norm, &r);
    const api_motor *mf = &base.front.drivetrain.motor, *mr = &base.rear.drivetrain.motor;
    const double p_top = fmax(api_axle_drivetrains(&base.front) ? mf->peak_power_w : 0.0,
                              api_axle_drivetrains(&base.rear) ? mr->peak_power_w : 0.0);
    const double t_top = fmax(api_axle_drivetrains(&base.front) ? mf->peak_torque_nm : 0.0,
                              api_axle_drivetrains(&base.rear) ? mr->peak_torque_nm : 0.0);
    design d = {.s = 1.0, .s_max = fmin(S_MAX_CAP, 0.999 * fmin(2e6 / p_top, 20000.0 / t_top)),
                .cells_series = base.battery.cells_series,
                .cells_parallel = base.battery.cells_parallel, .cell_mass_kg = base.battery.cell_mass_kg};
    const double mean_ocv = api_battery_nominal_voltage_v(&base.battery) / base.battery.cells_series;
    if (!isnan(r.dc_link_voltage_v))
        d.cells_series = (int)fmax(1.0, round(r.dc_link_voltage_v / mean_ocv));
    if (!isnan(r.specific_energy_wh_kg))
        d.cell_mass_kg = mean_ocv * base.battery.cell_capacity_ah / r.specific_energy_wh_kg;
    int iterations = 0, binding = -1;
    bool converged = false;
    if (size_loop(base_norm, &base, &r, &d, isnan(r.start_mass_kg) ? base.vehicle.mass_kg : r.start_mass_kg,
                  &iterations, &converged, &binding, err))
        goto done;
    design_doc = design_spec(base_norm, &d, &r);
    if (api_spec_decode(design_doc, &des, err))
        goto done;
    perf = api_perf_run(&des, err);
    const double range = isnan(r.range_km) ? (double)NAN : range_of(base_norm, &d, &r, &sim, err);
    if (!perf || (!isnan(r.range_km) && isnan(range)))
        goto done;
    out = cJSON_CreateObject();
    cJSON_AddItemToObject(out, "design", cJSON_Duplicate(des.normalized, 1));
    cJSON *bind = cJSON_AddArrayToObject(out, "binding");
    if (binding >= 0)
        cJSON_AddItemToArray(bind, cJSON_CreateString(req_name(binding)));
    if (!isnan(r.range_km))
        cJSON_AddItemToArray(bind, cJSON_CreateString("range_km"));
    cJSON_AddItemToObject(out, "requirements", requirements_table(&r, perf, range));
    cJSON_AddNumberToObject(out, "power_scale", d.s);
    cJSON_AddNumberToObject(out, "vehicle_mass_kg", d.mass_kg);
    cJSON_AddNumberToObject(out, "iterations", iterations);
    cJSON_AddBoolToObject(out, "converged", converged);
    cJSON_AddNumberToObject(out, "mass_tolerance_kg", MASS_TOL_KG);
    cJSON_AddItemToObject(out, "drivetrains", drivetrains_info(&des, &r, 1e3 * (isnan(r.power_density_kw_kg) ? 2.5 : r.power_density_kw_kg)));
    cJSON_AddItemToObject(out, "battery", battery_info(&des, isnan(r.energy_density_wh_l) ? 600.0 : r.energy_density_wh_l));
    cJSON_AddItemToObject(out, "performance", perf);
    perf = NULL;
    cJSON_DeleteItemFromObjectCaseSensitive(cJSON_GetObjectItemCaseSensitive(out, "performance"), "spec");
done:
    cJSON_Delete(perf);
    cJSON_Delete(sim);
    cJSON_Delete(design_doc);
    cJSON_Delete(base_norm);
    api_spec_free(&des);
    api_spec_free(&base);
    return out;
}

/* The request's top level: base, requirements, constraints (and sweep when allowed). */
static int parse_request(const cJSON *doc, bool sweep_ok, size_req *r, api_error *err)
{
    if (!cJSON_IsObject(doc))
        return api_fail(err, 422, "wrong_type", "", "expected {\"base\", \"requirements\", \"constraints\"}");
    for (const cJSON *c = doc->child; c; c = c->next)
        if (strcmp(c->string, "base") && strcmp(c->string, "requirements") &&
            strcmp(c->string, "constraints") && !(sweep_ok && !strcmp(c->string, "sweep"))) {
            char p[96];
            return api_fail(err, 422, "unknown_key", api_path_join(p, sizeof p, "", c->string),
                            "unknown key \"%s\"; expected base, requirements, constraints%s", c->string,
                            sweep_ok ? ", sweep" : "");
        }
    if (!cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(doc, "base")))
        return api_fail(err, 422, "missing", "/base", "/base: expected a spec or {\"preset\": NAME}");
    cJSON *norm = NULL;
    memset(r, 0, sizeof *r);
    if (api_decode_object(cJSON_GetObjectItemCaseSensitive(doc, "requirements"), &req_desc, r,
                          "/requirements", &norm, err))
        return -1;
    cJSON_Delete(norm);
    norm = NULL;
    const int rc = api_decode_object(cJSON_GetObjectItemCaseSensitive(doc, "constraints"), &con_desc, r,
                                     "/constraints", &norm, err);
    cJSON_Delete(norm);
    return rc;
}

cJSON *api_size_run(const char *text, size_t len, api_error *err)
{
    cJSON *doc = api_json_parse(text, len, err);
    if (!doc)
        return NULL;
    size_req r;
    cJSON *out = parse_request(doc, false, &r, err) ? NULL
                 : size_from(cJSON_GetObjectItemCaseSensitive(doc, "base"), &r, err);
    cJSON_Delete(doc);
    return out;
}

/* ---------- sweeps: gear ratio x technology x front power share (thesis 5.3) ---------- */

#include <pthread.h>

#define SWEEP_POINTS_MAX 500

typedef struct sweep {
    const cJSON *base;       /* normalised base spec */
    size_req req;
    bool size;               /* requirements given: each point is sized first */
    double ratios[32], shares[32];
    int techs[3];
    char cycles[8][64];
    size_t n_ratio, n_share, n_tech, n_cycle, n_points;
    cJSON **results;
    pthread_mutex_t lock;    /* guards next and done */
    size_t next, done;
    void (*progress)(void *, size_t, size_t);
    void *ctx;
} sweep;

static const char *const tech_names[] = {"pmsm", "im", "srm"};

static int sweep_numbers(const cJSON *o, const char *key, double lo, double hi, double *out,
                         size_t *n, api_error *err)
{
    char p[96];
    snprintf(p, sizeof p, "/sweep/%s", key);
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!a)
        return 0;
    if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) < 1 || cJSON_GetArraySize(a) > 32)
        return api_fail(err, 422, "wrong_type", p, "%s: expected 1 to 32 numbers", p);
    *n = 0;
    for (const cJSON *c = a->child; c; c = c->next) {
        char q[112];
        if (api_get_number(c, api_path_index(q, sizeof q, p, *n), lo, hi, &out[*n], err))
            return -1;
        (*n)++;
    }
    return 0;
}

static int parse_sweep(const cJSON *o, const api_spec *base, sweep *sw, api_error *err)
{
    for (const cJSON *c = o ? o->child : NULL; c; c = c->next)
        if (strcmp(c->string, "ratios") && strcmp(c->string, "technologies") &&
            strcmp(c->string, "front_power_shares") && strcmp(c->string, "cycles")) {
            char p[96];
            return api_fail(err, 422, "unknown_key", api_path_join(p, sizeof p, "/sweep", c->string),
                            "unknown key \"%s\" in /sweep; expected ratios, technologies, front_power_shares, cycles", c->string);
        }
    const api_axle *f = &base->front, *r = &base->rear;
    const double pf = api_axle_drivetrains(f) * f->drivetrain.motor.peak_power_w;
    const double pr = api_axle_drivetrains(r) * r->drivetrain.motor.peak_power_w;
    sw->ratios[0] = (api_axle_drivetrains(f) ? f : r)->drivetrain.gearbox.ratio;
    sw->shares[0] = pf / (pf + pr);
    sw->techs[0] = (int)(api_axle_drivetrains(f) ? f : r)->drivetrain.motor.technology;
    sw->n_ratio = sw->n_share = sw->n_tech = 1;
    snprintf(sw->cycles[0], 64, "%s", sw->req.range_cycle[0] ? sw->req.range_cycle : "wltc_class3b");
    sw->n_cycle = 1;
    if (sweep_numbers(o, "ratios", 0.5, 40.0, sw->ratios, &sw->n_ratio, err) ||
        sweep_numbers(o, "front_power_shares", 0.0, 1.0, sw->shares, &sw->n_share, err))
        return -1;
    const cJSON *t = cJSON_GetObjectItemCaseSensitive(o, "technologies");
    if (t) {
        sw->n_tech = 0;
        for (const cJSON *c = cJSON_IsArray(t) ? t->child : NULL; c && sw->n_tech < 3; c = c->next) {
            int k = -1;
            for (int j = 0; j < 3; j++)
                if (cJSON_IsString(c) && !strcmp(c->valuestring, tech_names[j]))
                    k = j;
            if (k < 0)
                return api_fail(err, 422, "invalid_value", "/sweep/technologies",
                                "/sweep/technologies: expected \"pmsm\", \"im\" or \"srm\"");
            sw->techs[sw->n_tech++] = k;
        }
        if (!sw->n_tech)
            return api_fail(err, 422, "wrong_type", "/sweep/technologies", "/sweep/technologies: expected 1 to 3 names");
    }
    const cJSON *cy = cJSON_GetObjectItemCaseSensitive(o, "cycles");
    if (cy) {
        sw->n_cycle = 0;
        for (const cJSON *c = cJSON_IsArray(cy) ? cy->child : NULL; c && sw->n_cycle < 8; c = c->next) {
            if (!cJSON_IsString(c) || !cyc_builtin_find(c->valuestring))
                return api_fail(err, 422, "unknown_cycle", "/sweep/cycles", "/sweep/cycles: expected up to 8 built-in cycle names");
            snprintf(sw->cycles[sw->n_cycle++], 64, "%s", c->valuestring);
        }
        if (!sw->n_cycle)
            return api_fail(err, 422, "wrong_type", "/sweep/cycles", "/sweep/cycles: expected 1 to 8 names");
    }
    sw->n_points = sw->n_ratio * sw->n_share * sw->n_tech;
    if (sw->n_points > SWEEP_POINTS_MAX)
        return api_fail(err, 422, "too_many", "/sweep", "/sweep: %zu points, at most %d", sw->n_points, SWEEP_POINTS_MAX);
    return 0;
}

/* The base with one sweep point's ratio, technology and front power share. New cJSON. */
static cJSON *point_spec(const sweep *sw, double ratio, int tech, double share)
{
    cJSON *s = cJSON_Duplicate(sw->base, 1);
    static const char *const axles[2] = {"front", "rear"};
    double p[2] = {0, 0};
    for (int k = 0; k < 2; k++) {
        const cJSON *m = at(s, axles[k], "drivetrain", "motor");
        const double n = !strcmp(cJSON_GetStringValue(at(s, axles[k], "layout", NULL)), "independent") ? 2 : 1;
        p[k] = m ? n * num(m, "peak_power_w") : 0.0;
    }
    const double share0 = p[0] / (p[0] + p[1]);
    for (int k = 0; k < 2; k++) {
        cJSON *m = at(s, axles[k], "drivetrain", "motor");
        if (!m)
            continue;
        cJSON_ReplaceItemInObjectCaseSensitive(m, "technology", cJSON_CreateString(tech_names[tech]));
        set_num(at(s, axles[k], "drivetrain", "gearbox"), "ratio", ratio);
        const double f = (p[0] > 0 && p[1] > 0) ? (k == 0 ? share / share0 : (1 - share) / (1 - share0)) : 1.0;
        const char *keys[] = {"peak_torque_nm", "peak_power_w", "continuous_torque_nm", "continuous_power_w"};
        for (int j = 0; j < 4; j++)
            set_num(m, keys[j], f * num(m, keys[j]));
    }
    return s;
}

static double installed_power(const cJSON *spec)
{
    double p = 0.0;
    static const char *const axles[2] = {"front", "rear"};
    for (int k = 0; k < 2; k++) {
        const cJSON *m = at((cJSON *)spec, axles[k], "drivetrain", "motor");
        const char *lay = cJSON_GetStringValue(at((cJSON *)spec, axles[k], "layout", NULL));
        if (m && lay)
            p += (!strcmp(lay, "independent") ? 2 : 1) * num(m, "peak_power_w");
    }
    return p;
}

static cJSON *point_run(const sweep *sw, size_t i)
{
    const size_t it = i % sw->n_tech, is = (i / sw->n_tech) % sw->n_share, ir = i / (sw->n_tech * sw->n_share);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "ratio", sw->ratios[ir]);
    cJSON_AddStringToObject(o, "technology", tech_names[sw->techs[it]]);
    cJSON_AddNumberToObject(o, "front_power_share", sw->shares[is]);
    cJSON *spec = point_spec(sw, sw->ratios[ir], sw->techs[it], sw->shares[is]);
    api_error e = {0};
    if (sw->size) {
        cJSON *sized = size_from(spec, &sw->req, &e);
        cJSON_Delete(spec);
        spec = sized ? cJSON_DetachItemFromObjectCaseSensitive(sized, "design") : NULL;
        if (sized)
            cJSON_AddItemToObject(o, "binding", cJSON_DetachItemFromObjectCaseSensitive(sized, "binding"));
        cJSON_Delete(sized);
    }
    if (!spec) {
        cJSON_AddBoolToObject(o, "feasible", false);
        cJSON_AddItemToObject(o, "error", cJSON_DetachItemFromObjectCaseSensitive(api_error_to_json(&e), "error"));
        return o;
    }
    cJSON_AddBoolToObject(o, "feasible", true);
    cJSON_AddNumberToObject(o, "installed_power_w", installed_power(spec));
    cJSON_AddNumberToObject(o, "vehicle_mass_kg", num(cJSON_GetObjectItemCaseSensitive(spec, "vehicle"), "mass_kg"));
    cJSON *cyc = cJSON_AddObjectToObject(o, "cycles");
    for (size_t c = 0; c < sw->n_cycle; c++) {
        cJSON_DeleteItemFromObjectCaseSensitive(spec, "cycle");
        cJSON_AddStringToObject(spec, "cycle", sw->cycles[c]);
        cJSON_DeleteItemFromObjectCaseSensitive(spec, "strategies");
        api_spec d;
        cJSON *res = api_spec_decode(spec, &d, &e) == 0 ? api_simulate_run(&d, &e) : NULL;
        if (res)
            api_spec_free(&d);
        cJSON *cc = cJSON_AddObjectToObject(cyc, sw->cycles[c]);
        if (!res) {
            cJSON_AddItemToObject(cc, "error", cJSON_DetachItemFromObjectCaseSensitive(api_error_to_json(&e), "error"));
            continue;
        }
        cJSON *en = cJSON_AddObjectToObject(cc, "battery_energy_wh");
        for (const cJSON *r = at(res, "results", NULL, NULL)->child; r; r = r->next)
            cJSON_AddNumberToObject(en, r->string, num(r, "battery_energy_wh"));
        cJSON_AddItemToObject(cc, "savings_pct", cJSON_DetachItemFromObjectCaseSensitive(res, "savings_pct"));
        cJSON_Delete(res);
    }
    cJSON_Delete(spec);
    return o;
}

static void *sweep_worker(void *arg)
{
    sweep *sw = arg;
    for (;;) {
        pthread_mutex_lock(&sw->lock);
        const size_t i = sw->next < sw->n_points ? sw->next++ : sw->n_points;
        pthread_mutex_unlock(&sw->lock);
        if (i >= sw->n_points)
            return NULL;
        sw->results[i] = point_run(sw, i);
        pthread_mutex_lock(&sw->lock);
        sw->done++;
        if (sw->progress)
            sw->progress(sw->ctx, sw->done, sw->n_points);
        pthread_mutex_unlock(&sw->lock);
    }
}

/* Points not dominated in (installed power, OPT energy on the first cycle). */
static cJSON *pareto(const sweep *sw)
{
    cJSON *front = cJSON_CreateArray();
    for (size_t i = 0; i < sw->n_points; i++) {
        const cJSON *a = sw->results[i];
        const double pa = num(a, "installed_power_w");
        const double ea = num(at((cJSON *)a, "cycles", sw->cycles[0], "battery_energy_wh"), "OPT");
        if (isnan(pa) || isnan(ea))
            continue;
        bool dominated = false;
        for (size_t j = 0; j < sw->n_points && !dominated; j++) {
            const double pb = num(sw->results[j], "installed_power_w");
            const double eb = num(at(sw->results[j], "cycles", sw->cycles[0], "battery_energy_wh"), "OPT");
            dominated = j != i && pb <= pa && eb <= ea && (pb < pa || eb < ea);
        }
        if (!dominated)
            cJSON_AddItemToArray(front, cJSON_CreateNumber((double)i));
    }
    return front;
}

cJSON *api_size_sweep(const char *text, size_t len, int jobs, void (*progress)(void *, size_t, size_t),
                      void *ctx, api_error *err)
{
    cJSON *doc = api_json_parse(text, len, err);
    if (!doc)
        return NULL;
    sweep sw = {.progress = progress, .ctx = ctx};
    api_spec base = {0};
    cJSON *out = NULL;
    if (parse_request(doc, true, &sw.req, err) ||
        api_spec_decode(cJSON_GetObjectItemCaseSensitive(doc, "base"), &base, err) ||
        parse_sweep(cJSON_GetObjectItemCaseSensitive(doc, "sweep"), &base, &sw, err))
        goto done;
    sw.base = base.normalized;
    sw.size = !isnan(sw.req.top_speed_kmh) || !isnan(sw.req.accel_0_100_s) || !isnan(sw.req.start_grade_pct) ||
              !isnan(sw.req.range_km) || sw.req.n_grades > 0;
    sw.results = calloc(sw.n_points, sizeof *sw.results);
    pthread_mutex_init(&sw.lock, NULL);
    pthread_t th[16];
    int started = 0;
    for (int k = 0; k < jobs && k < 16 && sw.results; k++)
        started += pthread_create(&th[started], NULL, sweep_worker, &sw) == 0;
    if (started == 0 && sw.results)
        sweep_worker(&sw);
    for (int k = 0; k < started; k++)
        pthread_join(th[k], NULL);
    pthread_mutex_destroy(&sw.lock);
    out = cJSON_CreateObject();
    cJSON *pts = cJSON_AddArrayToObject(out, "points");
    cJSON_AddItemToObject(out, "pareto", sw.results ? pareto(&sw) : cJSON_CreateArray());
    for (size_t i = 0; sw.results && i < sw.n_points; i++)
        cJSON_AddItemToArray(pts, sw.results[i]);
    cJSON *cy = cJSON_AddArrayToObject(out, "cycles");
    for (size_t c = 0; c < sw.n_cycle; c++)
        cJSON_AddItemToArray(cy, cJSON_CreateString(sw.cycles[c]));
    cJSON_AddStringToObject(out, "pareto_axes", "installed_power_w, battery_energy_wh (OPT, first cycle)");
    free(sw.results);
done:
    api_spec_free(&base);
    cJSON_Delete(doc);
    return out;
}
