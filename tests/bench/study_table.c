/*
 * study_table.c - `build/study_table`: what a table of each strategy's outcome would give in
 * place of the exact allocation at every step (docs/performance.md, "The two goals not met").
 * Not part of the product: the simulation evaluates the allocation exactly. Prints figures;
 * asserts nothing.
 *
 * Error: each strategy's side electrical power (alloc_side) tabulated over speed and side torque,
 * the torque normalised by the envelope at the node's speed (nodes from -1, the braking
 * envelope, to 1, the traction one), bilinear between nodes, against the exact allocation at
 * each step of four cycles. The DC link is held at the pack's OCV at 90 % SOC and there are no
 * caps or battery limits: the best case for a table (in a simulation the DC link moves with the
 * SOC and the sag, and caps and limits bind on some steps).
 *
 * Cost: a step of ICA read from such a table, with the road load, the battery and a ledger, in
 * two forms: the ledger's twelve quantities interpolated at every step; or only the power, the
 * ledger booked afterwards from the time the steps' weights gave each node. The second once
 * more with the battery's SOC held where it starts (no model: it shows what the chain from one
 * step's SOC to the next, through the pack's OCV, resistance, square root and current, costs).
 */
#include "alloc.h"
#include "api_map.h"
#include "api_model.h"
#include "api_spec.h"
#include "bat.h"
#include "cyc.h"
#include "ev_num.h"
#include "veh.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { NQ = 12 }; /* the quantities a ledger books of a side */

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef struct car {
    api_spec spec;
    api_alloc alloc;
    alloc_map *map;
    veh_params veh;
    bat_params bat;
} car;

static int car_open(const char *preset, car *c)
{
    char json[128];
    snprintf(json, sizeof json, "{\"preset\": \"%s\"}", preset);
    api_error err;
    if (api_spec_parse(json, strlen(json), &c->spec, &err))
        return -1;
    if (api_alloc_init(&c->spec, &c->alloc, &err)) {
        api_spec_free(&c->spec);
        return -1;
    }
    c->map = alloc_map_create(&c->alloc.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, NULL);
    api_spec_vehicle_params(&c->spec, &c->veh);
    api_battery_params(&c->spec.battery, &c->bat);
    c->alloc.vehicle.dc_voltage_v = bat_ocv_v(&c->bat, 0.9);
    return c->map ? 0 : -1;
}

static void car_close(car *c)
{
    alloc_map_free(c->map);
    api_alloc_cleanup(&c->alloc);
    api_spec_free(&c->spec);
}

/* The exact side outcome of strategy s at speed v and side torque tau: the ledger's quantities
 * (power first). */
static int outcome(const car *c, alloc_strategy s, double v, double tau, double q[NQ])
{
    const alloc_request rq = alloc_request_at(v, tau);
    alloc_result r;
    if (alloc_side(&c->alloc.vehicle, c->map, s, &rq, &r, NULL) != EV_OK)
        return -1;
    const double vals[NQ] = {r.power_elec_w,    r.delivered_nm,  r.front_nm,
                             r.rear_nm,         r.front_motor_w, r.front_inverter_w,
                             r.front_gearbox_w, r.rear_motor_w,  r.rear_inverter_w,
                             r.rear_gearbox_w,  r.loss_w,        r.friction_nm};
    memcpy(q, vals, sizeof vals);
    return 0;
}

/* A table of one strategy's outcome: n_v speeds from 0 to v_max, 2 n_t + 1 normalised torques;
 * node-major, NQ quantities a node. */
typedef struct table {
    size_t n_v, n_t, width;
    double v_max, inv_dv;
    double *env_max, *env_min; /* the side's envelopes at the nodes' speeds */
    double *q;
} table;

static void table_free(table *t)
{
    free(t->env_max);
    free(t->env_min);
    free(t->q);
}

static int table_build(const car *c, alloc_strategy s, size_t n_v, size_t n_t, double v_max,
                       table *t)
{
    t->n_v = n_v;
    t->n_t = n_t;
    t->width = 2 * n_t + 1;
    t->v_max = v_max;
    t->inv_dv = (double)(n_v - 1) / v_max;
    t->env_max = malloc(sizeof(double) * n_v);
    t->env_min = malloc(sizeof(double) * n_v);
    t->q = malloc(sizeof(double) * NQ * n_v * t->width);
    if (!t->env_max || !t->env_min || !t->q) {
        table_free(t);
        return -1;
    }
    for (size_t i = 0; i < n_v; i++) {
        const double v = v_max * (double)i / (double)(n_v - 1);
        t->env_max[i] = alloc_side_torque_max_nm(&c->alloc.vehicle, v);
        t->env_min[i] = alloc_side_torque_min_nm(&c->alloc.vehicle, v);
        for (size_t j = 0; j < t->width; j++) {
            const double x = ((double)j - (double)n_t) / (double)n_t;
            const double tau = x >= 0.0 ? x * t->env_max[i] : x * t->env_min[i];
            if (outcome(c, s, v, tau, t->q + NQ * (i * t->width + j))) {
                table_free(t);
                return -1;
            }
        }
    }
    return 0;
}

/* The cell of (v, tau) and its four corners' weights: corner (a, b) at index + a width + b. */
typedef struct cell {
    size_t at;
    double w[4]; /* (0, 0), (0, 1), (1, 0), (1, 1) */
} cell;

static cell table_cell(const table *t, double v, double tau)
{
    const double fv = ev_min(v * t->inv_dv, (double)(t->n_v - 1));
    size_t i = (size_t)fv;
    if (i > t->n_v - 2)
        i = t->n_v - 2;
    const double wv = fv - (double)i;
    const double env = tau >= 0.0 ? t->env_max[i] + wv * (t->env_max[i + 1] - t->env_max[i])
                                  : t->env_min[i] + wv * (t->env_min[i + 1] - t->env_min[i]);
    const double x = ev_max(ev_min(tau / env, 1.0), -1.0);
    const double fx = (x + 1.0) * (double)t->n_t;
    size_t j = (size_t)fx;
    if (j > t->width - 2)
        j = t->width - 2;
    const double wx = fx - (double)j;
    return (cell){i * t->width + j,
                  {(1.0 - wv) * (1.0 - wx), (1.0 - wv) * wx, wv * (1.0 - wx), wv * wx}};
}

static double table_at(const table *t, const cell *k, size_t n)
{
    const double *a = t->q + NQ * k->at, *b = a + NQ * t->width;
    return k->w[0] * a[n] + k->w[1] * a[NQ + n] + k->w[2] * b[n] + k->w[3] * b[NQ + n];
}

/* A step's speed and side torque from trace sample k to k + 1 (the simulation's demand; the
 * car's effective mass m_eff); false standing still. */
static bool step_demand(const car *c, const cyc_trace *cy, size_t k, double m_eff, double *v,
                        double *tau, double *dt)
{
    *dt = cy->time_s[k + 1] - cy->time_s[k];
    *v = 0.5 * (cy->speed_m_s[k] + cy->speed_m_s[k + 1]);
    const double a = (cy->speed_m_s[k + 1] - cy->speed_m_s[k]) / *dt;
    const double grade = cy->grade_rad ? 0.5 * (cy->grade_rad[k] + cy->grade_rad[k + 1]) : 0.0;
    veh_road_load rl;
    veh_road_load_eval(&c->veh, *v, grade, &rl);
    *tau = 0.5 * (m_eff * a + veh_road_load_total_n(&rl)) * c->veh.wheel_radius_m;
    return *v > 0.0;
}

static const char *const cycles[] = {"wltc_class3b", "udds", "hwfet", "us06"};
enum { N_CYCLES = sizeof cycles / sizeof cycles[0], N_S = ALLOC_STRATEGY_COUNT };

static void study_error(const char *preset, size_t n_v, size_t n_t)
{
    car c;
    if (car_open(preset, &c)) {
        printf("%s: not built\n", preset);
        return;
    }
    double v_max = 0.0;
    for (size_t k = 0; k < N_CYCLES; k++) {
        const cyc_trace *cy = cyc_builtin_find(cycles[k]);
        for (size_t i = 0; i < cy->n; i++)
            v_max = fmax(v_max, cy->speed_m_s[i]);
    }
    v_max *= 1.01;
    table t[N_S];
    double build_ms[N_S];
    for (int s = 0; s < N_S; s++) {
        const double t0 = now_s();
        if (table_build(&c, (alloc_strategy)s, n_v, n_t, v_max, &t[s])) {
            printf("%s: table not built\n", preset);
            while (s-- > 0)
                table_free(&t[s]);
            car_close(&c);
            return;
        }
        build_ms[s] = (now_s() - t0) * 1e3;
    }
    printf("%s, %zu x %zu nodes (%.1f MB a strategy); built in", preset, n_v, 2 * n_t + 1,
           (double)(NQ * n_v * (2 * n_t + 1) * sizeof(double)) / 1e6);
    for (int s = 0; s < N_S; s++)
        printf(" %s %.1f ms", alloc_strategy_name((alloc_strategy)s), build_ms[s]);
    printf("\n");
    const double m_eff = veh_mass_eff_kg(&c.veh);
    for (size_t k = 0; k < N_CYCLES; k++) {
        const cyc_trace *cy = cyc_builtin_find(cycles[k]);
        double e_exact[N_S] = {0}, e_table[N_S] = {0}, worst_w[N_S] = {0};
        size_t opt_above_ica = 0;
        for (size_t i = 0; i + 1 < cy->n; i++) {
            double v, tau, dt, q[NQ], p_table[N_S];
            if (!step_demand(&c, cy, i, m_eff, &v, &tau, &dt))
                continue;
            /* held to the envelopes, as the simulation caps a demand beyond them */
            tau = fmax(fmin(tau, alloc_side_torque_max_nm(&c.alloc.vehicle, v)),
                       -alloc_side_torque_min_nm(&c.alloc.vehicle, v));
            for (int s = 0; s < N_S; s++) {
                const cell cl = table_cell(&t[s], v, tau);
                p_table[s] = table_at(&t[s], &cl, 0);
                if (outcome(&c, (alloc_strategy)s, v, tau, q))
                    continue;
                e_exact[s] += q[0] * dt;
                e_table[s] += p_table[s] * dt;
                worst_w[s] = fmax(worst_w[s], fabs(p_table[s] - q[0]));
            }
            opt_above_ica += p_table[ALLOC_OPT] > p_table[ALLOC_ICA] + 1e-9;
        }
        printf("  %-12s energy, table against exact:", cycles[k]);
        for (int s = 0; s < N_S; s++)
            printf(" %s %+.3f %% (a step at most %.0f W)", alloc_strategy_name((alloc_strategy)s),
                   100.0 * (e_table[s] - e_exact[s]) / e_exact[s], worst_w[s]);
        printf("\n  %-12s saving against ED, exact -> table:", "");
        for (int s = 1; s < N_S; s++)
            printf(" %s %.2f -> %.2f %%", alloc_strategy_name((alloc_strategy)s),
                   100.0 * (e_exact[0] - e_exact[s]) / e_exact[0],
                   100.0 * (e_table[0] - e_table[s]) / e_table[0]);
        printf("; steps where OPT's table is above ICA's: %zu\n", opt_above_ica);
    }
    for (int s = 0; s < N_S; s++)
        table_free(&t[s]);
    car_close(&c);
}

/* ns a step of ICA read from a table (121 x 121 nodes), over WLTC class 3b, each run 100 g
 * heavier; per_node: only the power interpolated at each step, the ledger from node times;
 * hold_soc: the SOC not moved on (the current booked instead). */
static void study_cost(const char *preset, bool per_node, bool hold_soc)
{
    car c;
    table t;
    if (car_open(preset, &c))
        return;
    if (table_build(&c, ALLOC_ICA, 121, 60, 40.0, &t)) {
        car_close(&c);
        return;
    }
    const cyc_trace *cy = cyc_builtin_find("wltc_class3b");
    const size_t nodes = t.n_v * t.width;
    double *node_s = calloc(nodes, sizeof(double));
    const double m0 = c.veh.mass_kg;
    const int reps = 1000;
    double sink = 0.0;
    size_t steps = 0;
    const double t0 = now_s();
    for (int rep = 0; rep < reps; rep++) {
        c.veh.mass_kg = m0 + 0.1 * rep;
        const double m_eff = veh_mass_eff_kg(&c.veh);
        bat_state b = bat_state_at(&c.bat, 0.9, 0.0);
        double ledger[NQ + 3] = {0};
        for (size_t k = 0; k + 1 < cy->n; k++, steps++) {
            double v, tau, dt;
            step_demand(&c, cy, k, m_eff, &v, &tau, &dt); /* standing still too: the table's */
            const cell cl = table_cell(&t, v, tau);
            if (per_node) {
                node_s[cl.at] += cl.w[0] * dt;
                node_s[cl.at + 1] += cl.w[1] * dt;
                node_s[cl.at + t.width] += cl.w[2] * dt;
                node_s[cl.at + t.width + 1] += cl.w[3] * dt;
            } else
                for (size_t n = 1; n < NQ; n++)
                    ledger[n] += table_at(&t, &cl, n) * dt;
            const double p = 2.0 * table_at(&t, &cl, 0) + 300.0;
            double p_dis, p_chg;
            bat_power_limits(&c.bat, &b, &p_dis, &p_chg);
            bat_point bp;
            if (p > p_dis || -p > p_chg ||
                bat_current_for_power(&c.bat, &b, p, &bp, NULL, NULL) != EV_OK)
                continue;
            ledger[0] += p * dt;
            ledger[NQ] += bp.loss_w * dt;
            ledger[NQ + 1] += ev_max(-p, 0.0) * dt;
            ledger[NQ + 2] += bp.ocv_v * bp.current_a * dt;
            if (hold_soc)
                ledger[NQ + 2] += bp.current_a * dt;
            else
                bat_state_step(&c.bat, &b, bp.current_a, dt);
        }
        if (per_node) /* the ledger's quantities from the time at each node */
            for (size_t i = 0; i < nodes; i++)
                if (node_s[i] != 0.0) {
                    for (size_t n = 1; n < NQ; n++)
                        ledger[n] += node_s[i] * t.q[NQ * i + n];
                    node_s[i] = 0.0;
                }
        for (size_t n = 0; n < NQ + 3; n++)
            sink += ledger[n];
    }
    const double ns = (now_s() - t0) / (double)steps * 1e9;
    printf("%s, ICA from a table, WLTC class 3b: %.1f ns a step (%s%s; checksum %.6g)\n", preset,
           ns,
           per_node ? "the power interpolated, the ledger from node times"
                    : "the ledger's 12 quantities interpolated at each step",
           hold_soc ? "; the SOC held, no model" : "", sink);
    free(node_s);
    table_free(&t);
    car_close(&c);
}

int main(void)
{
    const char *presets[] = {"quad-suv", "model3-awd"};
    const size_t grids[][2] = {{41, 20}, {121, 60}, {241, 120}};
    for (size_t g = 0; g < 3; g++)
        for (size_t p = 0; p < 2; p++)
            study_error(presets[p], grids[g][0], grids[g][1]);
    for (size_t p = 0; p < 2; p++) {
        study_cost(presets[p], false, false);
        study_cost(presets[p], true, false);
        study_cost(presets[p], true, true);
    }
    return 0;
}
