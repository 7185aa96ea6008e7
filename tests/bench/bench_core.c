/*
 * bench_core.c - `make bench`: ns per road-load evaluation and us per 0-100 km/h computation
 * on the quad-suv preset. Prints figures; asserts nothing.
 */
#include "alloc.h"
#include "api_map.h"
#include "api_model.h"
#include "api_sim.h"
#include "api_size.h"
#include "api_spec.h"
#include "dt.h"
#include "sim.h"
#include "veh.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static dt_spec drivetrain(mot_tech tech, mot_loss_kind kind)
{
    static double w[41], t[41], loss[41 * 41];
    for (int i = 0; i < 41; i++) {
        w[i] = 1675.5 * i / 40.0;
        t[i] = -200.0 + 10.0 * i;
    }
    for (int k = 0; k < 41 * 41; k++)
        loss[k] = 100.0 + 0.01 * k;
    return (dt_spec){
        .motor =
            {.tech = tech,
             .ratings = {200, 80000, 1675.5, 100, 40000, 1.0},
             .kind = kind,
             .dc_voltage_v = 356.16,
             .poly = {.n = 4, .i = {0, 1, 0, 1}, .j = {0, 0, 2, 2}, .k = {150, 0.5, 0.02, 1e-5}},
             .table = {41, 41, w, t, loss, false, NULL}},
        .inverter = {INV_IGBT, 0.8, 0.001, 0.9, 0.0008, 0.040, 0.008, 400, 450, 10000, 30, 0},
        .gearbox = {10.5, 0.98, 0.04, 3.5e-5, false, 0.005},
        .wheel_radius_m = 0.36};
}

/* ns per drivetrain loss evaluation (wheel speed and torque to electrical power, with the
 * inverter's IGBT model), per motor model, and the time to build (tabulate) each model. */
static double bench_drivetrains(void)
{
    static const struct {
        const char *name;
        mot_tech tech;
        mot_loss_kind kind;
    } cases[] = {{"polynomial", MOT_PMSM, MOT_LOSS_POLYNOMIAL},
                 {"table 41x41", MOT_PMSM, MOT_LOSS_TABLE},
                 {"physical PMSM (tabulated)", MOT_PMSM, MOT_LOSS_PHYSICAL},
                 {"physical IM (tabulated)", MOT_IM, MOT_LOSS_PHYSICAL},
                 {"physical SRM (closed form)", MOT_SRM, MOT_LOSS_PHYSICAL}};
    double sink = 0.0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const dt_spec s = drivetrain(cases[c].tech, cases[c].kind);
        /* the first build (its tables' memory touched for the first time) and the best of 5 */
        double t_first = 0.0, t_build = HUGE_VAL, t0;
        dt_model *d = NULL;
        for (int k = 0; k < 5; k++) {
            dt_model_free(d);
            t0 = now_s();
            d = dt_model_create(&s, NULL);
            const double t = now_s() - t0;
            t_first = k ? t_first : t;
            t_build = fmin(t_build, t);
        }
        const long n = 2000000;
        t0 = now_s();
        for (long i = 0; i < n; i++) {
            const double v = 1.0 + (double)(i % 5000) * 0.01;
            const double tw = dt_wheel_torque_max_nm(d, v) * ((double)(i % 199) / 99.0 - 1.0);
            dt_point p;
            if (dt_eval(d, v, tw, DT_ACTIVE, &p, NULL) == EV_OK)
                sink += p.loss_w;
        }
        const double t_eval = now_s() - t0;
        printf("drivetrain loss evaluation, %-27s %6.1f ns   (model built in %.2f ms, the first "
               "%.2f ms%s)\n",
               cases[c].name, t_eval / (double)n * 1e9, t_build * 1e3, t_first * 1e3,
               cases[c].kind == MOT_LOSS_PHYSICAL && cases[c].tech != MOT_SRM ? "; goal <= 1 ms"
                                                                              : "");
        dt_model_free(d);
    }
    return sink;
}

/* Time to build the allocation maps of a spec (drivetrain models built beforehand). */
static double map_build_ms(const char *json, double *lookup_ns, double *sink)
{
    api_spec s;
    api_error err;
    if (api_spec_parse(json, strlen(json), &s, &err))
        return -1.0;
    api_alloc a;
    if (api_alloc_init(&s, &a, &err)) {
        api_spec_free(&s);
        return -1.0;
    }
    const int reps = 5;
    double t0 = now_s();
    alloc_map *m = NULL;
    for (int k = 0; k < reps; k++) {
        alloc_map_free(m);
        m = alloc_map_create(&a.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, NULL);
    }
    const double build = (now_s() - t0) / reps;
    const long n = 10000000;
    const double v_end = m->speed_m_s[m->n_speed - 1], t_end = m->traction_nm[m->n_torque - 1];
    t0 = now_s();
    for (long i = 0; i < n; i++) { /* NaN beyond the envelope: kept out of the sink */
        const double r =
            alloc_map_r(m, v_end * (double)(i % 997) / 997.0, t_end * (double)(i % 1009) / 1009.0);
        *sink += isnan(r) ? 0.0 : r;
    }
    *lookup_ns = (now_s() - t0) / (double)n * 1e9;
    alloc_map_free(m);
    api_alloc_cleanup(&a);
    api_spec_free(&s);
    return build * 1e3;
}

static double bench_maps(void)
{
    static const char *const poly = "{\"model\": \"polynomial\", \"terms\": [[0, 0, 150], [1, 0, "
                                    "0.3], [2, 0, 1e-4], [0, 2, 0.02], [1, 2, 1e-5]], "
                                    "\"idle_terms\": [[1, 0.1], [2, 5e-5]]}";
    char q_poly[1024], m_poly[1024];
    snprintf(q_poly, sizeof q_poly,
             "{\"preset\": \"quad-suv\", \"front\": {\"drivetrain\": {\"motor\": "
             "{\"losses\": %s}}}, \"rear\": {\"drivetrain\": {\"motor\": {\"losses\": %s}}}}",
             poly, poly);
    snprintf(m_poly, sizeof m_poly,
             "{\"preset\": \"model3-awd\", \"front\": {\"drivetrain\": {\"motor\": "
             "{\"losses\": %s}}}, \"rear\": {\"drivetrain\": {\"motor\": {\"losses\": %s}}}}",
             poly, poly);
    double sink = 0.0, ns_a, ns_b;
    const double qa = map_build_ms("{\"preset\": \"quad-suv\"}", &ns_a, &sink);
    const double ma = map_build_ms("{\"preset\": \"model3-awd\"}", &ns_b, &sink);
    printf("allocation maps %dx%d, presets as shipped (physical, tabulated): quad-suv %.1f ms + "
           "model3-awd %.1f ms = %.1f ms (goal <= 5 ms each)\n",
           API_MAP_N_SPEED, API_MAP_N_TORQUE, qa, ma, qa + ma);
    const double qp = map_build_ms(q_poly, &ns_a, &sink);
    const double mp = map_build_ms(m_poly, &ns_b, &sink);
    printf(
        "allocation maps, both presets with polynomial motor losses: %.1f ms + %.1f ms = %.1f ms\n",
        qp, mp, qp + mp);
    printf("I-CA online lookup (bilinear r*): %.1f ns\n", 0.5 * (ns_a + ns_b));
    return sink;
}

/* us per simulation of WLTC class 3b, maps and models built once (as the daemon caches them). */
static double bench_sim(const char *preset)
{
    char json[128];
    snprintf(json, sizeof json, "{\"preset\": \"%s\"}", preset);
    api_spec s;
    api_error err;
    if (api_spec_parse(json, strlen(json), &s, &err))
        return 0.0;
    api_alloc a;
    api_alloc_init(&s, &a, &err);
    alloc_map *m = alloc_map_create(&a.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, NULL);
    veh_params veh;
    bat_params bat;
    api_spec_vehicle_params(&s, &veh);
    api_battery_params(&s.battery, &bat);
    sim_config cfg = {.veh = &veh,
                      .alloc = &a.vehicle,
                      .map = m,
                      .bat = &bat,
                      .soc_initial = 0.9,
                      .aux_power_w = 300.0};
    const cyc_trace *w = cyc_builtin_find("wltc_class3b");
    double sink = 0.0, total = 0.0;
    const double mass = veh.mass_kg;
    printf("simulation of WLTC class 3b (1800 steps), %s:", preset);
    for (int st = ALLOC_ED; st < ALLOC_STRATEGY_COUNT; st++) {
        const int reps = st == ALLOC_OPT ? 5 : 50;
        sim_result r;
        const double t0 = now_s();
        for (int k = 0; k < reps; k++) { /* each run another car: 100 g more */
            veh.mass_kg = mass + 0.1 * k;
            sim_run(&cfg, w, (alloc_strategy)st, &r, NULL, NULL);
            sink += r.terminal_j;
        }
        veh.mass_kg = mass;
        const double us = (now_s() - t0) / reps * 1e6;
        total += us;
        printf(" %s %.0f us (%.0f ns/step)%s", alloc_strategy_name((alloc_strategy)st), us,
               us * 1e3 / 1800, st + 1 < ALLOC_STRATEGY_COUNT ? "," : "");
    }
    printf("; all five %.1f ms (goals: a map strategy <= 40 ns/step, OPT <= 1000 ns/step)\n",
           total / 1e3);
    /* ICA runs of different masses side by side (a batch's group of 1, 2, 4 and 8 specs: they
     * share the drivetrains' rows, and the processor overlaps their steps), ns per run and
     * step */
    {
        enum { G = 8 };
        veh_params vg[G];
        sim_config cg[G];
        const sim_config *pc[G];
        alloc_strategy sg[G];
        sim_result rg[G];
        for (int i = 0; i < G; i++) {
            vg[i] = veh;
            vg[i].mass_kg += 10.0 * i;
            cg[i] = cfg;
            cg[i].veh = &vg[i];
            pc[i] = &cg[i];
            sg[i] = ALLOC_ICA;
        }
        printf("ICA, runs of different masses stepped together, %s:", preset);
        for (int n = 1; n <= G; n *= 2) {
            const int reps = 400 / n;
            const double t0 = now_s();
            for (int k = 0; k < reps; k++) {
                sim_run_group(pc, sg, (size_t)n, w, rg, NULL);
                sink += rg[0].terminal_j;
            }
            printf(" %d: %.0f ns", n, (now_s() - t0) / reps / n / 1800 * 1e9);
        }
        printf(" a run and step\n");
    }
    cfg.forward = true;
    cfg.dt_s = 0.01;
    sim_result r;
    double t0 = now_s();
    sim_run(&cfg, w, ALLOC_ICA, &r, NULL, NULL);
    printf("forward model at 0.01 s (180 000 steps), ICA, %s: %.1f ms (goal <= 10 ms)\n", preset,
           (now_s() - t0) * 1e3);
    sink += r.terminal_j;
    /* a forward request's four map strategies, stepped together (one driver: its force reads
     * nothing a strategy decides) */
    const alloc_strategy four[] = {ALLOC_ED, ALLOC_SA, ALLOC_CA, ALLOC_ICA};
    sim_result r4[4];
    t0 = now_s();
    sim_run_strategies(&cfg, w, four, 4, r4, NULL, NULL);
    const double ms4 = (now_s() - t0) * 1e3;
    printf("forward model at 0.01 s, ED SA CA ICA stepped together, %s: %.1f ms (%.1f ms a "
           "strategy)\n",
           preset, ms4, ms4 / 4);
    sink += r4[3].terminal_j;
    /* a whole request: decode, drivetrain models, maps, five strategies, JSON */
    t0 = now_s();
    const int reps = 5;
    for (int k = 0; k < reps; k++) {
        cJSON *out = api_simulate_run(&s, &err);
        sink += out ? 1.0 : 0.0;
        cJSON_Delete(out);
    }
    printf("whole simulate request (models and maps built, five strategies), %s: %.1f ms\n", preset,
           (now_s() - t0) / reps * 1e3);
    alloc_map_free(m);
    api_alloc_cleanup(&a);
    api_spec_free(&s);
    return sink;
}

/* Time to size one vehicle, and sweep points per second with 2 threads. */
static double bench_size(void)
{
    static const char req[] =
        "{\"base\": {\"preset\": \"quad-suv\"}, \"requirements\": {\"top_speed_kmh\": 180, "
        "\"accel_0_100_s\": 6.5, \"gradeability\": [{\"grade_pct\": 12, \"speed_kmh\": 60}], "
        "\"start_grade_pct\": 30, \"range_km\": 400}}";
    static const char sw[] =
        "{\"base\": {\"preset\": \"quad-suv\"}, \"requirements\": {\"accel_0_100_s\": 7, "
        "\"range_km\": 350}, "
        "\"sweep\": {\"ratios\": [9, 10.5], \"technologies\": [\"pmsm\", \"im\", \"srm\"], "
        "\"front_power_shares\": [0.5, 0.7], \"cycles\": [\"wltc_class3b\"]}}";
    api_error err;
    double t0 = now_s();
    cJSON *a = api_size_run(req, strlen(req), &err);
    const double t_size = now_s() - t0;
    t0 = now_s();
    cJSON *b = api_size_sweep(sw, strlen(sw), 2, NULL, NULL, &err);
    const double t_sweep = now_s() - t0;
    const int n = b ? cJSON_GetArraySize(cJSON_GetObjectItem(b, "points")) : 0;
    printf("sizing one vehicle (quad-suv, five requirements): %.0f ms\n", t_size * 1e3);
    printf("sizing sweep, %d points (sized, simulated, five strategies), 2 threads: %.2f s = %.1f "
           "points/s\n",
           n, t_sweep, n / t_sweep);
    const double sink = (a ? 1.0 : 0.0) + n;
    cJSON_Delete(a);
    cJSON_Delete(b);
    return sink;
}

int main(void)
{
    api_spec spec;
    api_error err;
    const char *text = "{\"preset\": \"quad-suv\"}";
    if (api_spec_parse(text, strlen(text), &spec, &err)) {
        fprintf(stderr, "bench: %s\n", err.message);
        return 1;
    }
    veh_params p;
    api_spec_vehicle_params(&spec, &p);
    const long n_rl = 20000000;
    double sink = 0.0;
    double t0 = now_s();
    for (long i = 0; i < n_rl; i++) {
        veh_road_load rl;
        veh_road_load_eval(&p, 1.0 + (double)(i % 4000) * 0.01, 0.01, &rl);
        sink += veh_road_load_total_n(&rl);
    }
    double t1 = now_s();
    printf("road load evaluation: %.2f ns (%ld calls)\n", (t1 - t0) / (double)n_rl * 1e9, n_rl);

    const veh_simple_drive d = {2, 200.0, 80000.0, 1675.5, 10.5, 0.98, 0.36};
    const veh_envelope env = {veh_simple_drive_torque_nm, &d, veh_simple_drive_torque_nm, &d,
                              veh_simple_drive_speed_max_m_s(&d)};
    const int n_acc = 2000;
    t0 = now_s();
    for (int i = 0; i < n_acc; i++) {
        veh_accel_run r;
        veh_accel_time(&p, &env, 0.0, 100.0 / 3.6, &r, NULL);
        sink += r.time_s;
    }
    t1 = now_s();
    printf("0-100 km/h computation: %.1f us (%d runs, adhesion-limited start)\n",
           (t1 - t0) / n_acc * 1e6, n_acc);
    sink += bench_drivetrains();
    sink += bench_maps();
    sink += bench_sim("quad-suv");
    sink += bench_sim("model3-awd");
    sink += bench_size();
    api_spec_free(&spec);
    return sink > 0.0 ? 0 : 1;
}
