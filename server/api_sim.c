/*
 * api_sim.c - cycle simulation results as JSON in edge units (Wh, km, km/h).
 * Thread-safety: reentrant.
 */
#include "api_sim.h"

#include "api_cycle_catalog.h"
#include "api_map.h"
#include "api_model.h"
#include "sim.h"
#include "version.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define WH(j) ((j) / 3600.0)
#ifndef API_SIM_STEPS_MAX         /* the fuzz build lowers it: see CMakeLists.txt */
#define API_SIM_STEPS_MAX 2000000 /* steps in one simulation (forward model at 0.01 s: 5.5 h) */
#endif
/* Trace samples one answer carries over all its strategies (11 columns each: about 11 MB of
 * JSON). Beyond it, traces without trace_interval_s are thinned to fit; an interval that
 * keeps more is refused. */
#define API_SIM_TRACE_POINTS_MAX 50000

typedef struct sim_setup {
    api_alloc alloc; /* owned when built here */
    alloc_map *map;
    const api_alloc *va; /* the models in use (owned or shared) */
    const alloc_map *vmap;
    alloc_vehicle vehicle; /* va's with this request's options (a shared one may differ) */
    veh_params veh;
    bat_params bat;
    cyc_trace cycle;                   /* possibly resampled */
    const double *yaw;                 /* yaw moment per cycle sample, or NULL */
    double *rs_t, *rs_v, *rs_g, *rs_y; /* resampling buffers */
} sim_setup;

static void setup_free(sim_setup *s)
{
    alloc_map_free(s->map);
    api_alloc_cleanup(&s->alloc);
    free(s->rs_t);
    free(s->rs_v);
    free(s->rs_g);
    free(s->rs_y);
}

/* Whether dt is shorter than every step of the cycle (by more than rounding): the first step
 * as long or shorter decides, so a cycle at its own interval is not walked to its end. */
static bool finer_than_every_step(const cyc_trace *c, double dt)
{
    for (size_t k = 0; k + 1 < c->n; k++)
        if (!(dt < (c->time_s[k + 1] - c->time_s[k]) * (1.0 - 1e-9)))
            return false;
    return true;
}

/* The cycle at options.dt_s when that is finer than its own sample interval. */
static int setup_cycle(const api_spec *s, sim_setup *st, api_error *err)
{
    cyc_trace c;
    api_spec_cycle_trace(s, &c);
    st->cycle = c;
    st->yaw = s->cycle.builtin ? NULL : s->cycle.yaw_nm;
    if (s->options.model == 1 || !finer_than_every_step(&c, s->options.dt_s))
        return 0;
    const size_t n = cyc_resample_count(&c, s->options.dt_s);
    st->rs_t = calloc(n ? n : 1, sizeof(double));
    st->rs_v = calloc(n ? n : 1, sizeof(double));
    st->rs_g = c.grade_rad ? calloc(n ? n : 1, sizeof(double)) : NULL;
    ev_err e;
    if (!n || !st->rs_t || !st->rs_v ||
        cyc_resample(&c, s->options.dt_s, st->rs_t, st->rs_v, st->rs_g, n, &st->cycle, &e) != EV_OK)
        return api_fail(err, API_E_TOO_MANY_STEPS, "/options/dt_s",
                        "/options/dt_s: %g s gives too many steps for this cycle", s->options.dt_s);
    if (st->yaw) { /* resample the yaw moment the same way (it rides in the grade slot) */
        const cyc_trace y = {c.name, c.title, c.n, c.time_s, c.speed_m_s, st->yaw};
        double *tt = calloc(n, sizeof(double)), *vv = calloc(n, sizeof(double));
        st->rs_y = calloc(n, sizeof(double));
        cyc_trace out;
        const bool ok = tt && vv && st->rs_y &&
                        cyc_resample(&y, s->options.dt_s, tt, vv, st->rs_y, n, &out, &e) == EV_OK;
        free(tt);
        free(vv);
        if (!ok)
            return api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory resampling the cycle");
        st->yaw = st->rs_y;
    }
    return 0;
}

/* Models (drivetrains and maps) from a cache, or built here. */
static int setup(const api_spec *s, const api_alloc *shared, const alloc_map *shared_map,
                 sim_setup *st, api_error *err)
{
    memset(st, 0, sizeof *st);
    ev_err e;
    if (shared) {
        st->va = shared;
        st->vmap = shared_map;
    } else {
        if (api_alloc_init(s, &st->alloc, err))
            return -1;
        st->va = &st->alloc;
        const bool need_map = api_spec_needs_map(s);
        st->map = need_map
                      ? alloc_map_create(&st->alloc.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, &e)
                      : NULL;
        if (need_map && !st->map) {
            setup_free(st);
            return api_fail_core(err, "", &e);
        }
        st->vmap = st->map;
    }
    st->vehicle = st->va->vehicle;
    api_alloc_options(s, &st->vehicle);
    api_spec_vehicle_params(s, &st->veh);
    api_battery_params(&s->battery, &st->bat);
    if (bat_params_validate(&st->bat, &e) != EV_OK) {
        setup_free(st);
        return api_fail_core(err, "/battery", &e);
    }
    if (setup_cycle(s, st, err)) {
        setup_free(st);
        return -1;
    }
    return 0;
}

/* One axle's histogram edges as printed, kept for the next strategy of the request: its bounds
 * are the drivetrain's, the same for every strategy, and printing 34 edges costs more than the
 * 256 bins (each edge a shortest round-trip conversion). */
typedef struct edges_kept {
    bool set;
    double v_max, t_min, t_max; /* the bounds they were printed from */
    cJSON *speed, *torque;      /* owned */
} edges_kept;

static void edges_kept_free(edges_kept kept[2])
{
    for (int k = 0; k < 2; k++) {
        cJSON_Delete(kept[k].speed);
        cJSON_Delete(kept[k].torque);
        kept[k] = (edges_kept){0};
    }
}

/* The edges and the bins as printed arrays (api_json_numbers): 290 numbers an axle; the edges
 * copied from kept where they were printed from the same bounds, else printed and kept. */
static cJSON *histogram(const sim_axle *ax, edges_kept *kept)
{
    cJSON *h = cJSON_CreateObject();
    const bool same = kept->set && kept->v_max == ax->hist_speed_max_m_s &&
                      kept->t_min == ax->hist_torque_min_nm &&
                      kept->t_max == ax->hist_torque_max_nm;
    if (!same) {
        double sp[SIM_HIST_N + 1], tq[SIM_HIST_N + 1];
        for (int i = 0; i <= SIM_HIST_N; i++) {
            sp[i] = 3.6 * ax->hist_speed_max_m_s * i / SIM_HIST_N;
            tq[i] = -ax->hist_torque_min_nm +
                    (ax->hist_torque_max_nm + ax->hist_torque_min_nm) * i / SIM_HIST_N;
        }
        cJSON_Delete(kept->speed);
        cJSON_Delete(kept->torque);
        *kept = (edges_kept){true,
                             ax->hist_speed_max_m_s,
                             ax->hist_torque_min_nm,
                             ax->hist_torque_max_nm,
                             api_json_numbers(sp, SIM_HIST_N + 1, 0),
                             api_json_numbers(tq, SIM_HIST_N + 1, 0)};
    }
    api_put_cs(h, "speed_kmh_edges", cJSON_Duplicate(kept->speed, false));
    api_put_cs(h, "wheel_torque_nm_edges", cJSON_Duplicate(kept->torque, false));
    api_put_cs(h, "time_s",
               api_json_numbers(&ax->hist_s[0][0], SIM_HIST_N * SIM_HIST_N, SIM_HIST_N));
    return h;
}

static cJSON *drivetrains_json(const sim_result *r, const api_alloc *a, edges_kept kept[2])
{
    cJSON *o = cJSON_CreateObject();
    static const char *const names[2] = {"front", "rear"};
    for (int k = 0; k < 2; k++) {
        if (!a->dt[k])
            continue;
        const sim_axle *ax = &r->axle[k];
        cJSON *d = api_add_object(o, names[k]);
        api_add_number(d, "energy_out_wh", WH(ax->energy_out_j));
        api_add_number(d, "energy_regen_wh", WH(ax->energy_in_j));
        api_add_number(d, "loss_wh", WH(ax->loss_j));
        api_add_number(d, "idle_s", ax->idle_s);
        api_add_number(d, "active_s", ax->active_s);
        api_put_cs(d, "histogram", histogram(ax, &kept[k]));
    }
    return o;
}

/* The trace columns: their names and scales in the answer, in the order of trace_column(). */
static const struct {
    const char *name;
    double scale;
} TRACE_COLS[] = {{"time_s", 1.0},
                  {"speed_kmh", 3.6},
                  {"front_wheel_torque_nm", 1.0},
                  {"rear_wheel_torque_nm", 1.0},
                  {"front_ratio", 1.0},
                  {"motor_loss_w", 1.0},
                  {"inverter_loss_w", 1.0},
                  {"gearbox_loss_w", 1.0},
                  {"battery_loss_w", 1.0},
                  {"battery_current_a", 1.0},
                  {"soc", 1.0}};
enum { N_TRACE_COLS = sizeof TRACE_COLS / sizeof TRACE_COLS[0] };

/* Where column c of a trace is kept. */
static double **trace_column(sim_trace *t, size_t c)
{
    double **const cols[N_TRACE_COLS] = {
        &t->time_s,     &t->speed_m_s, &t->front_nm,  &t->rear_nm,   &t->r,  &t->motor_w,
        &t->inverter_w, &t->gearbox_w, &t->battery_w, &t->current_a, &t->soc};
    return cols[c];
}

/* Each column scaled to its unit in place and printed whole (api_json_numbers). */
static cJSON *traces_json(sim_trace *t, size_t n)
{
    cJSON *o = cJSON_CreateObject();
    for (size_t c = 0; c < N_TRACE_COLS; c++) {
        double *v = *trace_column(t, c);
        for (size_t k = 0; k < n; k++)
            v[k] *= TRACE_COLS[c].scale;
        api_put_cs(o, TRACE_COLS[c].name, api_json_numbers(v, n, 0));
    }
    return o;
}

static cJSON *result_json(const api_spec *s, const sim_setup *st, const sim_result *r,
                          edges_kept kept[2])
{
    cJSON *o = cJSON_CreateObject();
    const double km = r->distance_m / 1000.0;
    api_add_number(o, "battery_energy_wh", WH(r->terminal_j));
    api_add_number(o, "consumption_wh_per_km", km > 0.0 ? WH(r->terminal_j) / km : 0.0);
    api_add_number(o, "regen_energy_wh", WH(r->regen_j));
    api_add_number(o, "distance_km", km);
    cJSON *l = api_add_object(o, "losses_wh");
    api_add_number(l, "motor", WH(r->motor_j));
    api_add_number(l, "inverter", WH(r->inverter_j));
    api_add_number(l, "gearbox", WH(r->gearbox_j));
    api_add_number(l, "battery", WH(r->battery_j));
    api_add_number(l, "friction_brake", WH(r->friction_j));
    api_add_number(l, "rolling", WH(r->rolling_j));
    api_add_number(l, "aero", WH(r->aero_j));
    cJSON *e = api_add_object(o, "energy_wh");
    api_add_number(e, "kinetic_change", WH(r->kinetic_j));
    api_add_number(e, "potential_change", WH(r->potential_j));
    api_add_number(e, "aux", WH(r->aux_j));
    api_add_number(e, "unmet_demand", WH(r->unmet_j));
    api_add_number(e, "not_delivered", WH(r->undelivered_j));
    api_add_number(e, "driveline_drag_moved", WH(r->driveline_drag_j));
    api_add_number(e, "internal", WH(r->internal_j));
    api_add_number(o, "wall_energy_wh", WH(r->internal_j) / s->battery.charge_efficiency);
    api_add_number(o, "energy_balance_residual", r->residual);
    api_add_number(o, "trace_miss_s", r->trace_miss_s);
    api_add_number(o, "not_delivered_s", r->undelivered_s);
    api_add_number(o, "beyond_grip_s", r->beyond_grip_s);
    const double usable = bat_usable_energy_j(&st->bat);
    api_put_cs(o, "range_km",
               r->internal_j > 0.0 ? cJSON_CreateNumber(km * usable / r->internal_j)
                                   : cJSON_CreateNull());
    api_add_number(o, "soc_end", r->soc_end);
    api_add_bool(o, "soc_min_reached", r->soc_min_reached);
    api_add_bool(o, "soc_max_reached", r->soc_max_reached);
    api_add_number(o, "regen_limited_s", r->regen_limited_s);
    api_add_number(o, "single_axle_s", r->single_axle_s);
    api_add_number(o, "adhesion_limited_s", r->adhesion_limited_s);
    api_add_number(o, "adhesion_limited_steps", (double)r->adhesion_limited_steps);
    if (s->options.model == 1) {
        api_add_number(o, "speed_error_rms_kmh", 3.6 * r->speed_error_rms_m_s);
        api_add_number(o, "speed_error_max_kmh", 3.6 * r->speed_error_max_m_s);
    }
    api_put_cs(o, "drivetrains", drivetrains_json(r, st->va, kept));
    return o;
}

/* The core config of a run of strategy k on the setup's cycle. */
static sim_config run_config(const api_spec *s, const sim_setup *st)
{
    return (sim_config){.veh = &st->veh,
                        .alloc = &st->va->vehicle,
                        .map = st->vmap,
                        .bat = &st->bat,
                        .soc_initial = s->battery.soc_initial,
                        .aux_power_w = s->vehicle.aux_power_w,
                        .yaw_moment_nm = st->yaw,
                        .forward = s->options.model == 1,
                        .driveline_drag_in_road_load = s->vehicle.has_road_load &&
                                                       s->vehicle.road_load.includes_driveline_drag,
                        .dt_s = s->options.dt_s < 1.0 ? s->options.dt_s : 0.01};
}

/* The step limit, traced or not: a trace is thinned as it is written (run_all), so its memory
 * is the answer's, not the steps'. */
static int check_steps(size_t n, api_error *err)
{
    if (n > API_SIM_STEPS_MAX)
        return api_fail(err, API_E_TOO_MANY_STEPS, "/options/dt_s",
                        "/options/dt_s: %zu steps; at most %d per simulation", n,
                        API_SIM_STEPS_MAX);
    return 0;
}

/* Strategies k[0..n-1] on the setup's cycle into r[i] (traces t[i], t may be NULL), stepped
 * together (sim_run_strategies). */
static int run_core(const sim_config *cfg, const sim_setup *st, const alloc_strategy *k, size_t n,
                    sim_result *r, sim_trace *const *t, api_error *err)
{
    ev_err e;
    if (sim_run_strategies(cfg, &st->cycle, k, n, r, t, &e) != EV_OK)
        return api_fail_core(err, strcmp(e.field, "yaw_nm") ? "" : "/cycle/yaw_moment_nm", &e);
    return 0;
}

/* The interval traces are thinned to (0: every sample, sim_trace's) so that the answer carries at
 * most API_SIM_TRACE_POINTS_MAX samples over its strategies; -1 with err when the spec's own
 * trace_interval_s keeps more. */
static double trace_interval(const api_spec *s, const cyc_trace *c, size_t n, api_error *err)
{
    const double ns = (double)(s->strategies.n ? s->strategies.n : 1);
    const double per = floor(API_SIM_TRACE_POINTS_MAX / ns); /* samples per strategy */
    const double duration = c->time_s[c->n - 1] - c->time_s[0];
    const double asked = s->options.trace_interval_s;
    if (isnan(asked))
        return (double)n <= per ? 0.0 : duration / (per - 2.0);
    const double kept = fmin((double)n, floor(duration / asked) + 2.0);
    if (kept > per) {
        api_fail(err, API_E_TOO_MANY, "/options/trace_interval_s",
                 "/options/trace_interval_s: %.0f trace samples in the answer; at most %d over "
                 "its strategies (a trace_interval_s of at least %.3g s, or null to thin "
                 "automatically)",
                 kept * ns, API_SIM_TRACE_POINTS_MAX, duration / (per - 2.0));
        return -1.0;
    }
    return asked;
}

/* Strategy k's result r under results (its object, for what the caller adds to it) and in
 * res[k]. */
static cJSON *put_result(cJSON *results, const api_spec *s, const sim_setup *st, alloc_strategy k,
                         const sim_result *r, edges_kept *kept,
                         sim_result res[ALLOC_STRATEGY_COUNT])
{
    cJSON *o = result_json(s, st, r, kept);
    res[k] = *r;
    return api_put_cs(results, alloc_strategy_name(k), o) ? o : NULL;
}

/* Every strategy of the spec, its result under results and in res[strategy]; traces thinned
 * as they are written (sim_trace), so that each holds no more than the answer prints. */
static int run_all(const api_spec *s, const sim_setup *st, cJSON *results,
                   sim_result res[ALLOC_STRATEGY_COUNT], api_error *err)
{
    const sim_config cfg = run_config(s, st);
    const size_t n = sim_step_count(&cfg, &st->cycle) + 1, ns = s->strategies.n;
    if (check_steps(n, err))
        return -1;
    const double interval = s->options.traces ? trace_interval(s, &st->cycle, n, err) : 0.0;
    if (interval < 0.0)
        return -1;
    const size_t room = sim_trace_capacity(&cfg, &st->cycle, interval); /* samples a trace holds */
    sim_trace t[ALLOC_STRATEGY_COUNT] = {{0}};
    sim_trace *tp[ALLOC_STRATEGY_COUNT];
    double *buf = NULL;
    if (s->options.traces) {
        buf = calloc(ns * N_TRACE_COLS * room, sizeof *buf);
        if (!buf)
            return api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory for %zu trace samples",
                            ns * room);
        for (size_t i = 0; i < ns; i++) {
            for (size_t c = 0; c < N_TRACE_COLS; c++)
                *trace_column(&t[i], c) = buf + (i * N_TRACE_COLS + c) * room;
            t[i].interval_s = interval;
            t[i].capacity = room;
            tp[i] = &t[i];
        }
    }
    sim_result r[ALLOC_STRATEGY_COUNT];
    if (run_core(&cfg, st, s->strategies.v, ns, r, buf ? tp : NULL, err)) {
        free(buf);
        return -1;
    }
    edges_kept kept[2] = {{0}}; /* each axle's histogram edges, printed once */
    for (size_t i = 0; i < ns; i++) {
        cJSON *o = put_result(results, s, st, s->strategies.v[i], &r[i], kept, res);
        if (buf)
            api_put_cs(o, "traces", traces_json(&t[i], t[i].n_kept));
    }
    free(buf);
    edges_kept_free(kept);
    return 0;
}

int api_simulate_core(const api_spec *s, api_cache *cache, sim_result out[ALLOC_STRATEGY_COUNT],
                      double *usable_j, api_error *err)
{
    api_models m = {0};
    if (cache && api_cache_get(cache, s, api_spec_needs_map(s), &m, NULL, err))
        return -1;
    sim_setup st;
    if (setup(s, cache ? &m.alloc : NULL, m.map, &st, err)) {
        if (cache)
            api_cache_release(cache, &m);
        return -1;
    }
    const sim_config cfg = run_config(s, &st);
    int rc = check_steps(sim_step_count(&cfg, &st.cycle) + 1, err);
    sim_result r[ALLOC_STRATEGY_COUNT];
    if (rc == 0)
        rc = run_core(&cfg, &st, s->strategies.v, s->strategies.n, r, NULL, err);
    for (size_t i = 0; i < s->strategies.n && rc == 0; i++)
        out[s->strategies.v[i]] = r[i];
    *usable_j = bat_usable_energy_j(&st.bat);
    setup_free(&st);
    if (cache)
        api_cache_release(cache, &m);
    return rc;
}

double api_range_m(const sim_result *r, double usable_j)
{
    return r->internal_j > 0.0 ? r->distance_m * usable_j / r->internal_j : (double)NAN;
}

cJSON *api_savings_json(const api_spec *s, const sim_result res[ALLOC_STRATEGY_COUNT])
{
    cJSON *o = cJSON_CreateObject();
    bool has_ed = false, has_sa = false;
    for (size_t i = 0; i < s->strategies.n; i++) {
        has_ed = has_ed || s->strategies.v[i] == ALLOC_ED;
        has_sa = has_sa || s->strategies.v[i] == ALLOC_SA;
    }
    const double ed = res[ALLOC_ED].terminal_j, sa = res[ALLOC_SA].terminal_j;
    for (size_t i = 0; i < s->strategies.n; i++) {
        cJSON *v = api_add_object(o, alloc_strategy_name(s->strategies.v[i]));
        const double e = res[s->strategies.v[i]].terminal_j;
        if (has_ed && ed != 0.0)
            api_add_number(v, "vs_ED", 100.0 * (ed - e) / ed);
        if (has_sa && sa != 0.0)
            api_add_number(v, "vs_SA", 100.0 * (sa - e) / sa);
    }
    return o;
}

/* What an answer carries beside its results (savings, cycle, maps, spec...), into out; frees
 * the setup. */
static void answer_finish(cJSON *out, const api_spec *s, sim_setup *st,
                          const sim_result res[ALLOC_STRATEGY_COUNT], const char *key)
{
    api_put_cs(out, "savings_pct", api_savings_json(s, res));
    api_put_cs(out, "cycle", api_cycle_json(&st->cycle, false));
    char own_key[65];
    if (!key)
        api_map_key(s, own_key);
    cJSON *maps = api_add_object(out, "maps");
    api_add_string(maps, "key", key ? key : own_key);
    api_add_bool(out, "single_axle", !st->va->dt[0] || !st->va->dt[1]);
    api_add_string(out, "primary_axle", api_axle_name(st->vehicle.primary));
    api_add_string(out, "model", s->options.model == 1 ? "forward" : "quasi-static");
    api_add_string(out, "model_version", EVTORQUE_MODEL_VERSION);
    api_add_string(out, "version", EVTORQUE_VERSION);
    api_put_cs(out, "spec", api_spec_resolved(s, st->vehicle.primary));
    setup_free(st);
}

/* key: the map key of models (NULL: none given, worked out here). */
static cJSON *simulate(const api_spec *s, const api_alloc *models, const alloc_map *map,
                       const char *key, api_error *err)
{
    sim_setup st;
    if (models && !map && api_spec_needs_map(s))
        return api_fail(err, API_E_INTERNAL, "", "the strategies need the map"), NULL;
    if (setup(s, models, map, &st, err))
        return NULL;
    cJSON *out = cJSON_CreateObject(), *results = api_add_object(out, "results");
    sim_result res[ALLOC_STRATEGY_COUNT];
    if (run_all(s, &st, results, res, err)) {
        cJSON_Delete(out);
        setup_free(&st);
        return NULL;
    }
    answer_finish(out, s, &st, res, key);
    return out;
}

/* The same cycle samples (a builtin cycle's are one array; a spec's own are compared). */
static bool same_cycle(const cyc_trace *a, const cyc_trace *b)
{
    const size_t bytes = a->n * sizeof(double);
    return a->n == b->n && (a->grade_rad == NULL) == (b->grade_rad == NULL) &&
           (a->time_s == b->time_s || !memcmp(a->time_s, b->time_s, bytes)) &&
           (a->speed_m_s == b->speed_m_s || !memcmp(a->speed_m_s, b->speed_m_s, bytes)) &&
           (a->grade_rad == b->grade_rad || !memcmp(a->grade_rad, b->grade_rad, bytes));
}

/* Where a group's answers go as each is built (group_run): answer g of the group's specs,
 * owned by the taker. */
typedef void (*group_take)(void *ctx, size_t g, cJSON *answer);

/* Up to API_SIM_GROUP_MAX specs with their strategies stepped together (api_simulate_some's
 * rules), each answer handed to take(ctx, g, answer) as soon as it is built (the next one is
 * built after it: one answer's tree alive at a time): 0 when at least two were stepped
 * together, -1 with nothing taken when fewer can be or the run fails. */
static int group_run(const api_spec *const *s, const api_models *const *m, size_t n,
                     group_take take, void *ctx)
{
    sim_setup st[API_SIM_GROUP_MAX];
    sim_config cfg[API_SIM_GROUP_MAX];
    const sim_config *cfgs[SIM_STRATEGIES_MAX];
    alloc_strategy k[SIM_STRATEGIES_MAX];
    size_t in[API_SIM_GROUP_MAX]; /* the specs stepped together: s[in[0]], ... s[in[ready - 1]] */
    size_t runs = 0, ready = 0;
    for (size_t i = 0; i < n && i < API_SIM_GROUP_MAX; i++) {
        api_error e = {0};
        if (s[i]->options.traces || s[i]->options.model == 1 ||
            runs + s[i]->strategies.n > SIM_STRATEGIES_MAX ||
            (!m[i]->map && api_spec_needs_map(s[i])) ||
            setup(s[i], &m[i]->alloc, m[i]->map, &st[ready], &e) != 0)
            continue;
        cfg[ready] = run_config(s[i], &st[ready]);
        if (!same_cycle(&st[ready].cycle, &st[0].cycle) ||
            check_steps(sim_step_count(&cfg[ready], &st[ready].cycle) + 1, &e) != 0) {
            setup_free(&st[ready]);
            continue;
        }
        for (size_t j = 0; j < s[i]->strategies.n; j++, runs++) {
            cfgs[runs] = &cfg[ready];
            k[runs] = s[i]->strategies.v[j];
        }
        in[ready++] = i;
    }
    sim_result r[SIM_STRATEGIES_MAX];
    const bool ok = ready >= 2 && sim_run_group(cfgs, k, runs, &st[0].cycle, r, NULL) == EV_OK;
    for (size_t g = 0, run = 0; g < ready; g++) {
        if (!ok) {
            setup_free(&st[g]);
            continue;
        }
        const size_t i = in[g];
        cJSON *out = cJSON_CreateObject();
        cJSON *results = api_add_object(out, "results");
        sim_result res[ALLOC_STRATEGY_COUNT];
        edges_kept kept[2] = {{0}}; /* each axle's histogram edges, printed once */
        for (size_t j = 0; j < s[i]->strategies.n; j++, run++)
            put_result(results, s[i], &st[g], s[i]->strategies.v[j], &r[run], kept, res);
        edges_kept_free(kept);
        answer_finish(out, s[i], &st[g], res, m[i]->key);
        take(ctx, i, out);
    }
    return ok ? 0 : -1;
}

static void take_into(void *ctx, size_t g, cJSON *answer)
{
    ((cJSON **)ctx)[g] = answer;
}

/* A group's answers into api_simulate_each's taker: answer g is spec base + at[g]'s, kept only
 * when no allocation failed while it was built (else it is built again alone, done[] not set). */
typedef struct group_sink {
    const size_t *at;
    size_t base;
    bool *done;
    api_answer_take take;
    void *ctx;
} group_sink;

static void take_checked(void *ctx, size_t g, cJSON *answer)
{
    const group_sink *gs = ctx;
    if (!api_json_intact()) {
        cJSON_Delete(answer);
        return;
    }
    gs->done[gs->at[g]] = true;
    gs->take(gs->ctx, gs->base + gs->at[g], answer);
}

/* api_simulate_each of specs base .. base + n - 1 (n <= API_SIM_GROUP_MAX). */
static void each_of(const api_spec *const *s, const api_models *const *m, size_t base, size_t n,
                    api_error *err, api_answer_take take, void *ctx)
{
    bool done[API_SIM_GROUP_MAX] = {false};
    s += base;
    m += base;
    for (size_t i = 0; i < n;) {
        /* the next group: the specs from i on while their strategies fit in one sim_run_group */
        const api_spec *gs[API_SIM_GROUP_MAX];
        const api_models *gm[API_SIM_GROUP_MAX];
        size_t at[API_SIM_GROUP_MAX], k = 0, runs = 0, j = i;
        for (; j < n && k < API_SIM_GROUP_MAX; j++) {
            if (!s[j])
                continue;
            if (runs + s[j]->strategies.n > SIM_STRATEGIES_MAX)
                break;
            runs += s[j]->strategies.n;
            gs[k] = s[j];
            gm[k] = m[j];
            at[k++] = j;
        }
        i = j > i ? j : i + 1;
        if (k >= 2) {
            group_sink sink = {at, base, done, take, ctx};
            group_run(gs, gm, k, take_checked, &sink);
        }
    }
    for (size_t i = 0; i < n; i++)
        if (s[i] && !done[i])
            take(ctx, base + i,
                 api_json_checked(api_simulate_with(s[i], m[i], &err[base + i]), &err[base + i]));
}

void api_simulate_each(const api_spec *const *s, const api_models *const *m, size_t n,
                       api_error *err, api_answer_take take, void *ctx)
{
    for (size_t base = 0; base < n; base += API_SIM_GROUP_MAX)
        each_of(s, m, base, n - base < API_SIM_GROUP_MAX ? n - base : API_SIM_GROUP_MAX, err, take,
                ctx);
}

void api_simulate_some(const api_spec *const *s, const api_models *const *m, size_t n, cJSON **out,
                       api_error *err)
{
    for (size_t i = 0; i < n; i++)
        out[i] = NULL;
    api_simulate_each(s, m, n, err, take_into, out);
}

cJSON *api_simulate_run(const api_spec *s, api_error *err)
{
    return simulate(s, NULL, NULL, NULL, err);
}

cJSON *api_simulate_with(const api_spec *s, const api_models *m, api_error *err)
{
    return simulate(s, &m->alloc, m->map, m->key, err);
}

char *api_simulate_csv(const cJSON *result)
{
    static const char *const loss_keys[] = {"motor",          "inverter", "gearbox", "battery",
                                            "friction_brake", "rolling",  "aero"};
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    if (!buf)
        return NULL;
    len +=
        (size_t)snprintf(buf, cap,
                         "strategy,battery_energy_wh,consumption_wh_per_km,"
                         "regen_energy_wh,distance_km,motor_wh,inverter_wh,gearbox_wh,battery_wh,"
                         "friction_brake_wh,rolling_wh,aero_wh,wall_energy_wh,range_km,"
                         "trace_miss_s,energy_balance_residual\n");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(result, "results");
    for (const cJSON *r = res ? res->child : NULL; r && len + 512 < cap; r = r->next) {
        const cJSON *l = cJSON_GetObjectItemCaseSensitive(r, "losses_wh");
        len +=
            (size_t)snprintf(buf + len, cap - len, "%s,%.6f,%.6f,%.6f,%.6f", r->string,
                             cJSON_GetNumberValue(cJSON_GetObjectItem(r, "battery_energy_wh")),
                             cJSON_GetNumberValue(cJSON_GetObjectItem(r, "consumption_wh_per_km")),
                             cJSON_GetNumberValue(cJSON_GetObjectItem(r, "regen_energy_wh")),
                             cJSON_GetNumberValue(cJSON_GetObjectItem(r, "distance_km")));
        for (size_t k = 0; k < sizeof loss_keys / sizeof loss_keys[0]; k++)
            len += (size_t)snprintf(buf + len, cap - len, ",%.6f",
                                    cJSON_GetNumberValue(cJSON_GetObjectItem(l, loss_keys[k])));
        const cJSON *range = cJSON_GetObjectItem(r, "range_km");
        len += (size_t)snprintf(
            buf + len, cap - len, ",%.6f,%.3f,%.6f,%.3e\n",
            cJSON_GetNumberValue(cJSON_GetObjectItem(r, "wall_energy_wh")),
            cJSON_IsNumber(range) ? range->valuedouble : 0.0,
            cJSON_GetNumberValue(cJSON_GetObjectItem(r, "trace_miss_s")),
            cJSON_GetNumberValue(cJSON_GetObjectItem(r, "energy_balance_residual")));
    }
    return buf;
}
