/*
 * test_sim.c - the backward simulation's energy ledger (MODEL.md 5): rolling and aero energy
 * over WLTC class 3b against a closed-form sum over the same steps; the ledger closes; an
 * underpowered car misses the trace without NaN; SOC limits and the battery's charge limit.
 */
#include "check.h"
#include "sim.h"

#include <stdlib.h>
#include <string.h>

static const double R_W = 0.36;

static veh_params suv(void)
{
    return (veh_params){.mass_kg = 2250,
                        .wheel_radius_m = R_W,
                        .wheelbase_m = 2.66,
                        .cg_to_front_m = 1.30,
                        .cg_height_m = 0.60,
                        .track_m = 1.62,
                        .road_model = VEH_ROAD_COEFFICIENTS,
                        .drag_coefficient = 0.35,
                        .frontal_area_m2 = 2.55,
                        .rolling_f0 = 0.010,
                        .air_density_kg_m3 = 1.2,
                        .inertia_front_kg_m2 = 2.2,
                        .inertia_rear_kg_m2 = 2.2,
                        .adhesion = 0.9};
}

static bat_params pack(void)
{
    return (bat_params){.cells_series = 96,
                        .cells_parallel = 4,
                        .cell_capacity_ah = 50,
                        .n_ocv = 2,
                        .ocv_soc = {0, 1},
                        .ocv_v = {3.5, 4.2},
                        .n_r0 = 2,
                        .r0_soc = {0, 1},
                        .r0_ohm = {0.0012, 0.0012},
                        .max_discharge_current_a = 1000,
                        .max_charge_current_a = 400,
                        .voltage_min_v = 250,
                        .voltage_max_v = 420,
                        .soc_min = 0.05,
                        .soc_max = 1.0,
                        .charge_efficiency = 0.9};
}

static dt_model *poly_dt_to(double peak_nm, double peak_w, double max_rpm)
{
    const dt_spec s = {
        .motor = {.tech = MOT_PMSM,
                  .ratings = {peak_nm, peak_w, max_rpm * 2 * EV_PI / 60, peak_nm / 2, peak_w / 2,
                              1.0},
                  .kind = MOT_LOSS_POLYNOMIAL,
                  .dc_voltage_v = 370,
                  .poly = {.n = 3, .i = {0, 1, 0}, .j = {0, 0, 2}, .k = {100, 0.1, 0.02}}},
        .inverter = {.model = INV_CONSTANT, .efficiency = 0.97},
        .gearbox = {10.5, 0.98, 0.04, 3.5e-5, false, 0.005},
        .wheel_radius_m = R_W};
    return dt_model_create(&s, NULL);
}

static dt_model *poly_dt(double peak_nm, double peak_w)
{
    return poly_dt_to(peak_nm, peak_w, 16000);
}

typedef struct car {
    veh_params veh;
    bat_params bat;
    dt_model *dt;
    alloc_vehicle alloc;
    alloc_map *map;
    sim_config cfg;
} car;

static void car_init(car *c, double peak_nm, double peak_w)
{
    c->veh = suv();
    c->bat = pack();
    c->dt = poly_dt(peak_nm, peak_w);
    c->alloc = (alloc_vehicle){.front = {c->dt, false},
                               .rear = {c->dt, false},
                               .primary = ALLOC_FRONT,
                               .front_ratio_min = 0.5,
                               .front_ratio_max = 1.0,
                               .braking = ALLOC_BRAKING_FRONT_FIRST,
                               .regen_full_m_s = 10 / 3.6,
                               .regen_min_m_s = 3 / 3.6,
                               .stability_b_over_l = 1.36 / 2.66,
                               .stability_h_over_l = 0.6 / 2.66};
    c->map = alloc_map_create(&c->alloc, 21, 21, NULL);
    c->cfg = (sim_config){.veh = &c->veh,
                          .alloc = &c->alloc,
                          .map = c->map,
                          .bat = &c->bat,
                          .soc_initial = 0.9,
                          .aux_power_w = 300.0};
}

static void car_free(car *c)
{
    alloc_map_free(c->map);
    dt_model_free(c->dt);
}

static void road_energy_matches_a_closed_form_sum_over_the_steps(void)
{
    car c;
    car_init(&c, 200, 80000);
    const cyc_trace *w = cyc_builtin_find("wltc_class3b");
    sim_result r;
    CHECK(sim_run(&c.cfg, w, ALLOC_ED, &r, NULL, NULL) == EV_OK);
    double roll = 0, aero = 0, dist = 0;
    for (size_t k = 0; k + 1 < w->n; k++) {
        const double dt = w->time_s[k + 1] - w->time_s[k];
        const double v = 0.5 * (w->speed_m_s[k] + w->speed_m_s[k + 1]);
        dist += v * dt;
        roll += v > 0 ? 0.010 * 2250 * 9.80665 * v * dt : 0.0;
        aero += 0.5 * 1.2 * 0.35 * 2.55 * v * v * v * dt;
    }
    CHECK_NEAR_REL(r.rolling_j, roll, 1e-9);
    CHECK_NEAR_REL(r.aero_j, aero, 1e-9);
    CHECK_NEAR_REL(r.distance_m, dist, 1e-12);
    CHECK_NEAR_ABS(r.kinetic_j, 0.0, 1e-6); /* starts and ends at rest */
    CHECK_NEAR_REL(r.aux_j, 300.0 * 1800, 1e-12);
    CHECK(fabs(r.residual) < 1e-12);
    CHECK_NEAR_REL(r.internal_j, r.terminal_j + r.battery_j, 1e-9);
    CHECK(r.trace_miss_s == 0.0 && !r.soc_min_reached);
    CHECK(r.beyond_grip_s == 0.0); /* WLTC asks at most 1.67 m/s^2, within mu g = 8.8 m/s^2 */
    car_free(&c);
}

static void a_cycle_beyond_the_tyres_grip_is_reported(void)
{
    car c;
    car_init(&c, 200, 80000);
    /* 0 to 500 km/h in 1 ms: 1.4e5 m/s^2 against mu g = 8.8 m/s^2 (no powertrain follows it) */
    static const double t[] = {0, 0.001, 10};
    static const double v[] = {0, 500 / 3.6, 500 / 3.6};
    const cyc_trace jump = {"jump", "", 3, t, v, NULL};
    sim_result r;
    CHECK(sim_run(&c.cfg, &jump, ALLOC_ED, &r, NULL, NULL) == EV_OK);
    CHECK_NEAR_ABS(r.beyond_grip_s, 0.001, 1e-15);
    CHECK(r.trace_miss_s > 0.0 && fabs(r.residual) < 1e-12);
    car_free(&c);
}

static void grade_energy_is_m_g_h(void)
{
    car c;
    car_init(&c, 200, 80000);
    static const double t[] = {0, 10, 110, 120};
    static const double v[] = {0, 10, 10, 0};
    static double g[4];
    for (int k = 0; k < 4; k++)
        g[k] = atan(0.05);
    const cyc_trace hill = {"hill", "", 4, t, v, g};
    sim_result r;
    CHECK(sim_run(&c.cfg, &hill, ALLOC_OPT, &r, NULL, NULL) == EV_OK);
    /* 1100 m along a 5 % grade: height 1100 sin(atan 0.05) */
    CHECK_NEAR_REL(r.potential_j, 2250 * 9.80665 * 1100 * sin(atan(0.05)), 1e-12);
    CHECK(fabs(r.residual) < 1e-12);
    car_free(&c);
}

static void an_underpowered_car_misses_the_trace_without_nan(void)
{
    car c;
    car_init(&c, 60, 15000); /* 4 x 15 kW for a 2.25 t SUV on US06 */
    sim_result r;
    CHECK(sim_run(&c.cfg, cyc_builtin_find("us06"), ALLOC_CA, &r, NULL, NULL) == EV_OK);
    CHECK(r.trace_miss_s > 0.0);
    CHECK(r.unmet_j > 0.0);
    CHECK(isfinite(r.terminal_j) && isfinite(r.residual) && fabs(r.residual) < 1e-9);
    car_free(&c);
}

static void a_full_battery_takes_no_regen_and_says_so(void)
{
    car c;
    car_init(&c, 200, 80000);
    c.cfg.soc_initial = 0.99;
    /* 20 m/s for 600 s down an 8 % grade: about 35 kW of regen fills the pack in ~75 s */
    static double t[601], v[601], g[601];
    for (int k = 0; k <= 600; k++) {
        t[k] = k;
        v[k] = 20.0;
        g[k] = -atan(0.08);
    }
    const cyc_trace down = {"downhill", "", 601, t, v, g};
    sim_result r;
    CHECK(sim_run(&c.cfg, &down, ALLOC_ED, &r, NULL, NULL) == EV_OK);
    CHECK(r.soc_max_reached);
    CHECK(r.soc_end <= 1.0 + 1e-3);             /* at most one step past the window */
    CHECK(r.friction_j > 0.5 * -r.potential_j); /* most of the descent went to the brakes */
    CHECK(fabs(r.residual) < 1e-12);
    car_free(&c);
}

static void an_empty_pack_stops_delivering_and_says_how_much_was_not_delivered(void)
{
    car c;
    car_init(&c, 200, 80000);
    c.cfg.aux_power_w = 30000.0; /* a 62.5 kWh usable pack is empty after ~2.1 h */
    enum { N = 10001 };
    static double t[N], v[N];
    for (int k = 0; k < N; k++)
        t[k] = k;
    const cyc_trace still = {"standstill", "", N, t, v, NULL};
    sim_result r;
    CHECK(sim_run(&c.cfg, &still, ALLOC_ED, &r, NULL, NULL) == EV_OK);
    /* By hand: OCV = 3.5 + 0.7 SOC per cell, 96 s x 200 Ah; from SOC 0.9 down to soc_min 0.05
     * the pack holds 96 * 200 Ah * (3.5 * 0.85 + 0.35 * (0.81 - 0.0025)) V = 62 546.4 Wh.
     * It gives that and no more (one 1 s step of 30 kW may pass soc_min: 8.3 Wh). */
    CHECK_NEAR_REL(r.internal_j, 62546.4 * 3600.0, 2e-4);
    CHECK(r.soc_end >= 0.05 - 2e-4 && r.soc_end < 0.05 + 1e-9);
    CHECK(r.soc_min_reached);
    CHECK_NEAR_REL(r.aux_j, 30000.0 * 10000.0, 1e-12);
    /* what the loads asked for beyond that was not delivered: the ledger closes with it */
    CHECK_NEAR_REL(r.undelivered_j, r.aux_j + r.motor_j + r.inverter_j + r.gearbox_j - r.terminal_j,
                   1e-9);
    CHECK(r.undelivered_j > 0.2 * r.aux_j && r.undelivered_s > 2000.0 && r.undelivered_s < 3000.0);
    CHECK(fabs(r.residual) < 1e-12);
    /* a pack that does not run empty delivers everything */
    c.cfg.aux_power_w = 300.0;
    CHECK(sim_run(&c.cfg, &still, ALLOC_ED, &r, NULL, NULL) == EV_OK);
    CHECK(r.undelivered_j == 0.0 && r.undelivered_s == 0.0 && !r.soc_min_reached);
    car_free(&c);
}

/* Standing still, a run keeps the split it worked out the first time (sim.c: it reads nothing
 * of the step); before and after driving, whatever the battery's state then, each such step
 * books the four drivetrains' idle loss at zero speed: by hand, the polynomial's 100 W constant
 * each, no inverter loss (gates off), no gearbox spin loss at zero speed. */
static void standing_still_books_the_idle_losses_before_and_after_driving(void)
{
    car c;
    car_init(&c, 200, 80000);
    enum { N = 101 };
    double t[N], v[N], motor[N], inverter[N], gearbox[N];
    for (int k = 0; k < N; k++) { /* 30 s still, 0 -> 10 -> 0 m/s over 40 s, 30 s still */
        t[k] = k;
        v[k] = k <= 30 || k >= 70 ? 0.0 : k < 40 ? k - 30.0 : k > 60 ? 70.0 - k : 10.0;
    }
    const cyc_trace cyc = {"still-drive-still", "", N, t, v, NULL};
    for (int st = ALLOC_ED; st < ALLOC_STRATEGY_COUNT; st++) {
        sim_trace tr = {.motor_w = motor, .inverter_w = inverter, .gearbox_w = gearbox};
        sim_result r;
        CHECK(sim_run(&c.cfg, &cyc, (alloc_strategy)st, &r, &tr, NULL) == EV_OK);
        int bad = 0;
        for (int k = 1; k < N; k++) { /* sample k: the step from k - 1 to k */
            if (v[k - 1] != 0.0 || v[k] != 0.0)
                continue;
            bad += motor[k] != 400.0 || inverter[k] != 0.0 || gearbox[k] != 0.0;
        }
        CHECK(bad == 0);
        CHECK(motor[50] > 400.0); /* driving: more than idling */
        CHECK(fabs(r.residual) < 1e-12);
    }
    car_free(&c);
}

/* One model on both axles is evaluated once where both get the same wheel torque (alloc.c);
 * the same car with a second, separately built but identical rear model takes the other path
 * and gives the same bits (CA and ICA with the one car's map: a map is a function of what the
 * models are, not of where). */
static void one_model_on_both_axles_gives_what_two_identical_models_give(void)
{
    car c;
    car_init(&c, 200, 80000);
    dt_model *rear = poly_dt(200, 80000);
    alloc_vehicle two = c.alloc;
    two.rear.dt = rear;
    sim_config cfg2 = c.cfg;
    cfg2.alloc = &two;
    const cyc_trace *u = cyc_builtin_find("udds");
    for (int st = ALLOC_ED; st < ALLOC_STRATEGY_COUNT; st++) {
        static sim_result a, b;
        CHECK(sim_run(&c.cfg, u, (alloc_strategy)st, &a, NULL, NULL) == EV_OK);
        CHECK(sim_run(&cfg2, u, (alloc_strategy)st, &b, NULL, NULL) == EV_OK);
        CHECK(memcmp(&a, &b, sizeof a) == 0);
        CHECK(a.motor_j > 0.0);
    }
    dt_model_free(rear);
    car_free(&c);
}

static void regen_is_capped_by_the_charge_current_limit(void)
{
    car c;
    car_init(&c, 200, 80000);
    c.bat.max_charge_current_a = 20.0; /* 0.1 C: about 7.5 kW */
    const cyc_trace *u = cyc_builtin_find("us06");
    const size_t n = u->n;
    double *cur = calloc(n, sizeof *cur);
    sim_trace t = {.current_a = cur};
    sim_result r;
    CHECK(sim_run(&c.cfg, u, ALLOC_ED, &r, &t, NULL) == EV_OK);
    double most_negative = 0.0;
    for (size_t k = 0; k < n; k++)
        most_negative = fmin(most_negative, cur[k]);
    CHECK(r.regen_limited_s > 0.0);
    CHECK(most_negative >= -20.0 * (1 + 1e-6));
    CHECK(fabs(r.residual) < 1e-12);
    free(cur);
    car_free(&c);
}

static void traction_is_capped_by_the_discharge_current_limit(void)
{
    car c;
    car_init(&c, 200, 80000);
    c.bat.max_discharge_current_a = 100.0; /* about 38 kW: US06 asks for more */
    const cyc_trace *u = cyc_builtin_find("us06");
    double *cur = calloc(u->n, sizeof *cur);
    for (int s = ALLOC_ED; s < ALLOC_STRATEGY_COUNT; s++) {
        sim_trace t = {.current_a = cur};
        sim_result r;
        CHECK(sim_run(&c.cfg, u, (alloc_strategy)s, &r, &t, NULL) == EV_OK);
        double most = 0.0;
        for (size_t k = 0; k < u->n; k++)
            most = fmax(most, cur[k]);
        CHECK(most <= 100.0 * (1 + 1e-9)); /* never beyond the limit */
        CHECK(most >= 100.0 * (1 - 1e-6)); /* and the largest traction that keeps to it */
        CHECK(r.unmet_j > 0.0);
        CHECK(fabs(r.residual) < 1e-12);
    }
    free(cur);
    car_free(&c);
}

static void forward_model_follows_the_cycle_and_agrees_with_backward(void)
{
    car c;
    car_init(&c, 200, 80000);
    const cyc_trace *w = cyc_builtin_find("wltc_class3b");
    sim_result b, f;
    CHECK(sim_run(&c.cfg, w, ALLOC_ICA, &b, NULL, NULL) == EV_OK);
    c.cfg.forward = true;
    c.cfg.dt_s = 0.01;
    CHECK(sim_run(&c.cfg, w, ALLOC_ICA, &f, NULL, NULL) == EV_OK);
    printf("  WLTC 3b battery energy: backward %.1f Wh, forward %.1f Wh; speed error rms %.3f, "
           "max %.3f km/h\n",
           b.terminal_j / 3600, f.terminal_j / 3600, 3.6 * f.speed_error_rms_m_s,
           3.6 * f.speed_error_max_m_s);
    CHECK_NEAR_REL(f.terminal_j, b.terminal_j, 0.01);
    CHECK(3.6 * f.speed_error_max_m_s <= 2.0); /* the cycle's usual +/-2 km/h tolerance */
    CHECK(fabs(f.residual) < 1e-9);
    CHECK(f.n_steps == 180000);
    car_free(&c);
}

static void forward_model_reports_the_speed_error_of_an_underpowered_car(void)
{
    car c;
    car_init(&c, 60, 15000);
    c.cfg.forward = true;
    c.cfg.dt_s = 0.01;
    sim_result f;
    CHECK(sim_run(&c.cfg, cyc_builtin_find("us06"), ALLOC_ED, &f, NULL, NULL) == EV_OK);
    printf("  underpowered on US06, forward: trace missed %.1f s, speed error rms %.2f, max %.2f "
           "km/h\n",
           f.trace_miss_s, 3.6 * f.speed_error_rms_m_s, 3.6 * f.speed_error_max_m_s);
    CHECK(f.trace_miss_s > 0.0 && f.speed_error_max_m_s > 2.0 / 3.6);
    CHECK(isfinite(f.speed_error_rms_m_s) && fabs(f.residual) < 1e-9);
    car_free(&c);
}

static void a_yaw_moment_costs_energy_and_keeps_the_ledger_closed(void)
{
    car c;
    car_init(&c, 200, 80000);
    const cyc_trace *u = cyc_builtin_find("udds");
    double *zero = calloc(u->n, sizeof *zero), *yaw = calloc(u->n, sizeof *yaw);
    for (size_t k = 0; k < u->n; k++)
        yaw[k] = 800.0 * sin(0.05 * (double)k); /* a slalom of +/-800 N m */
    sim_result straight, z, tv;
    CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &straight, NULL, NULL) == EV_OK);
    c.cfg.yaw_moment_nm = zero;
    CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &z, NULL, NULL) == EV_OK);
    CHECK(z.terminal_j == straight.terminal_j); /* a zero yaw moment changes nothing */
    c.cfg.yaw_moment_nm = yaw;
    CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &tv, NULL, NULL) == EV_OK);
    CHECK(tv.terminal_j > straight.terminal_j); /* unequal sides lose more (convex losses) */
    CHECK_NEAR_REL(tv.rolling_j, straight.rolling_j, 1e-12);
    CHECK(fabs(tv.residual) < 1e-12);
    c.alloc.rear.shared = true; /* an open differential cannot vectorise */
    ev_err e;
    CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &tv, NULL, &e) == EV_EINVAL && !strcmp(e.field, "yaw_nm"));
    free(zero);
    free(yaw);
    car_free(&c);
}

/* Strategies stepped together (sim_run_strategies) give bit for bit what each gives alone, traces
 * included: straight, with a yaw moment (two sides), near an empty pack (the battery limits) and
 * in the forward model, traced (the general step) and untraced (the lean one, each strategy's
 * driver the same: its force reads nothing a strategy decides). Stepped together they share
 * the motor halves of their evaluations at each step (alloc_rows: CA splitting as ED or SA,
 * OPT or ICA at an end of r), each with the inverter at its own DC link; alone they evaluate
 * every point whole. */
static void strategies_stepped_together_give_what_each_gives_alone(void)
{
    car c;
    car_init(&c, 200, 80000);
    const cyc_trace *u = cyc_builtin_find("us06");
    double *yaw = calloc(u->n, sizeof *yaw);
    for (size_t k = 0; k < u->n; k++)
        yaw[k] = 600.0 * sin(0.07 * (double)k);
    const alloc_strategy s[] = {ALLOC_ED, ALLOC_SA, ALLOC_CA, ALLOC_ICA, ALLOC_OPT};
    enum { NS = sizeof s / sizeof s[0] };
    for (int variant = 0; variant < 5; variant++) {
        c.cfg.yaw_moment_nm = variant == 1 ? yaw : NULL;
        c.cfg.soc_initial = variant == 2 ? 0.06 : 0.9; /* soc_min 0.05: limits bind */
        c.cfg.forward = variant >= 3;
        const bool untraced = variant == 4;
        const size_t n = sim_step_count(&c.cfg, u) + 1;
        double *buf = calloc(2 * NS * 4 * n, sizeof *buf);
        sim_trace t[2][NS];
        sim_trace *tp[NS];
        for (int w = 0; w < 2; w++)
            for (int i = 0; i < NS; i++) {
                double *b = buf + ((size_t)w * NS + (size_t)i) * 4 * n;
                t[w][i] = (sim_trace){
                    .front_nm = b, .rear_nm = b + n, .battery_w = b + 2 * n, .soc = b + 3 * n};
                tp[i] = &t[1][i];
            }
        sim_result alone[NS], together[NS], lean[NS];
        for (int i = 0; i < NS; i++) {
            CHECK(sim_run(&c.cfg, u, s[i], &alone[i], &t[0][i], NULL) == EV_OK);
            CHECK(sim_run(&c.cfg, u, s[i], &lean[i], NULL, NULL) == EV_OK);
            CHECK(memcmp(&alone[i], &lean[i], sizeof alone[i]) == 0);
        }
        CHECK(sim_run_strategies(&c.cfg, u, s, NS, together, untraced ? NULL : tp, NULL) == EV_OK);
        for (int i = 0; i < NS; i++) {
            CHECK(memcmp(&alone[i], &together[i], sizeof alone[i]) == 0);
            CHECK(untraced || memcmp(t[0][i].front_nm, t[1][i].front_nm, 4 * n * sizeof *buf) == 0);
        }
        if (variant >= 3) /* each strategy's driver the same */
            CHECK(alone[0].speed_error_rms_m_s > 0.0 &&
                  alone[0].speed_error_rms_m_s == alone[NS - 1].speed_error_rms_m_s);
        if (variant == 2)
            CHECK(alone[0].soc_min_reached);
        free(buf);
    }
    c.cfg.yaw_moment_nm = NULL;
    c.cfg.forward = false;
    sim_result r[SIM_STRATEGIES_MAX + 1];
    alloc_strategy many[SIM_STRATEGIES_MAX + 1] = {0};
    ev_err e;
    CHECK(sim_run_strategies(&c.cfg, u, many, SIM_STRATEGIES_MAX + 1, r, NULL, &e) == EV_EINVAL &&
          !strcmp(e.field, "strategies"));
    free(yaw);
    car_free(&c);
}

/* Runs of different cars stepped together (sim_run_group: a batch's specs) give bit for bit
 * what each gives alone: two masses and a smaller motor, one car with two strategies (those
 * share their demand), one near an empty pack; the forward model is refused. */
static void runs_of_different_cars_stepped_together_give_what_each_gives_alone(void)
{
    car a, b, m;
    car_init(&a, 200, 80000);
    car_init(&b, 200, 80000);
    car_init(&m, 150, 60000);
    b.veh.mass_kg += 350.0;
    m.cfg.soc_initial = 0.06; /* soc_min 0.05: the limits bind */
    /* a's drivetrain models (the same objects) in a heavier car: the rows at each speed are
     * a's, taken over from it, as for a batch's cars that differ in mass */
    veh_params heavy = a.veh;
    heavy.mass_kg += 500.0;
    sim_config h = a.cfg;
    h.veh = &heavy;
    const cyc_trace *u = cyc_builtin_find("us06");
    const sim_config *cfg[] = {&a.cfg, &b.cfg, &a.cfg, &m.cfg, &h};
    const alloc_strategy s[] = {ALLOC_ED, ALLOC_ICA, ALLOC_ICA, ALLOC_CA, ALLOC_ED};
    enum { N = sizeof s / sizeof s[0] };
    sim_result alone[N], together[N];
    for (int i = 0; i < N; i++)
        CHECK(sim_run(cfg[i], u, s[i], &alone[i], NULL, NULL) == EV_OK);
    CHECK(sim_run_group(cfg, s, N, u, together, NULL) == EV_OK);
    for (int i = 0; i < N; i++)
        CHECK(memcmp(&alone[i], &together[i], sizeof alone[i]) == 0);
    CHECK(alone[3].soc_min_reached && alone[1].terminal_j > alone[2].terminal_j);
    CHECK(alone[4].terminal_j > alone[0].terminal_j * 1.05); /* 500 kg more: its own result */
    b.cfg.forward = true;
    ev_err e;
    CHECK(sim_run_group(cfg, s, N, u, together, &e) == EV_EINVAL && !strcmp(e.field, "forward"));
    car_free(&a);
    car_free(&b);
    car_free(&m);
}

/* The lean-path tests' strategies, their downhill cycle and their battery variants. */
static const alloc_strategy lean_s[] = {ALLOC_ED, ALLOC_SA, ALLOC_CA, ALLOC_ICA, ALLOC_OPT};
enum { LEAN_NS = sizeof lean_s / sizeof lean_s[0], LEAN_VARIANTS = 8 };

/* 20 m/s down an 8 % grade for 600 s: the pack fills. */
static const cyc_trace *downhill(void)
{
    static double tt[601], vv[601], gg[601];
    static const cyc_trace down = {"downhill", "", 601, tt, vv, gg};
    for (int k = 0; k <= 600; k++) {
        tt[k] = k;
        vv[k] = k == 0 ? 0.0 : 20.0;
        gg[k] = -atan(0.08);
    }
    return &down;
}

/* Variants 3 to 6 of the pack: the discharge limit binds, the charge limit binds, the pack
 * runs empty, the pack starts full (on the downhill cycle). */
static void pack_variant(car *c, int variant)
{
    if (variant == 3)
        c->bat.max_discharge_current_a = 60.0; /* traction held to the pack */
    if (variant == 4)
        c->bat.max_charge_current_a = 20.0; /* regeneration held to the pack */
    if (variant == 5) {                     /* the pack runs empty */
        c->cfg.soc_initial = 0.052;
        c->cfg.aux_power_w = 20000.0;
    }
    if (variant == 6)
        c->cfg.soc_initial = 0.99;
}

/* Every lean_s strategy of c on u traced (the general path), untraced (the lean one) and all
 * stepped together untraced: the same bits; the untraced results in lean[]. */
static void traced_untraced_together(const car *c, const cyc_trace *u, sim_result lean[LEAN_NS])
{
    double *soc = calloc(u->n, sizeof *soc);
    sim_result traced[LEAN_NS], together[LEAN_NS];
    for (int i = 0; i < LEAN_NS; i++) {
        sim_trace t = {.soc = soc};
        CHECK(sim_run(&c->cfg, u, lean_s[i], &traced[i], &t, NULL) == EV_OK);
        CHECK(sim_run(&c->cfg, u, lean_s[i], &lean[i], NULL, NULL) == EV_OK);
        CHECK(memcmp(&traced[i], &lean[i], sizeof lean[i]) == 0);
    }
    CHECK(sim_run_strategies(&c->cfg, u, lean_s, LEAN_NS, together, NULL, NULL) == EV_OK);
    for (int i = 0; i < LEAN_NS; i++)
        CHECK(memcmp(&traced[i], &together[i], sizeof lean[i]) == 0);
    free(soc);
}

/* The flags the pack variants (pack_variant) must raise in r. */
static void pack_variant_flags(const sim_result *r, int variant)
{
    if (variant == 3)
        CHECK(r->unmet_j > 0.0 && r->trace_miss_s > 0.0);
    if (variant == 4)
        CHECK(r->regen_limited_s > 0.0);
    if (variant == 5)
        CHECK(r->soc_min_reached && r->undelivered_j > 0.0);
    if (variant == 6)
        CHECK(r->soc_max_reached);
}

/* A car with one drivetrain, no yaw moment and untraced, takes its own short step (sim.c
 * lean_alloc, lean_book); traced, the general one: both give the same bits, for every
 * strategy alone and stepped together (the motor halves kept in the step's rows), front- or
 * rear-driven, one motor per wheel or one per axle, where the battery's discharge or charge
 * limit binds, where the pack runs empty or full, and on a cycle faster than the drivetrain. */
static void one_drivetrain_books_the_same_traced_or_not(void)
{
    for (int variant = 0; variant < LEAN_VARIANTS; variant++) {
        car c;
        car_init(&c, 200, 80000);
        dt_model *slow = poly_dt_to(200, 80000, 8000); /* 28.7 m/s: US06 reaches 35.9 */
        const alloc_axle one = {variant == 7 ? slow : c.dt, variant == 2};
        const bool rear = variant == 1;
        c.alloc.front = rear ? (alloc_axle){NULL, false} : one;
        c.alloc.rear = rear ? one : (alloc_axle){NULL, false};
        c.alloc.primary = rear ? ALLOC_REAR : ALLOC_FRONT;
        alloc_map_free(c.map);
        c.map = alloc_map_create(&c.alloc, 21, 21, NULL);
        c.cfg.map = c.map;
        pack_variant(&c, variant);
        sim_result lean[LEAN_NS];
        traced_untraced_together(&c, variant == 6 ? downhill() : cyc_builtin_find("us06"), lean);
        const sim_result *r = &lean[0];
        CHECK(r->motor_j > 0.0 && fabs(r->residual) < 1e-12); /* beyond the speed limit too */
        CHECK(r->axle[rear ? 1 : 0].loss_j > 0.0 && r->axle[rear ? 0 : 1].loss_j == 0.0);
        pack_variant_flags(r, variant);
        if (variant == 7)
            CHECK(r->unmet_j > 0.0 && r->trace_miss_s > 0.0);
        dt_model_free(slow);
        car_free(&c);
    }
}

/* A car with two drivetrains, no yaw moment and untraced, takes the short step too (sim.c
 * lean_alloc with alloc_two_side); traced, the general one: the same bits for every strategy
 * alone and stepped together, with one model on both axles or two, one axle's motor shared by
 * its wheels, either axle primary, the R13-H rule or front-first braking, where the battery's
 * discharge or charge limit binds, where the pack runs empty or full, where adhesion caps the
 * wheels, and on a cycle faster than a drivetrain. */
static void two_drivetrains_book_the_same_traced_or_not(void)
{
    for (int variant = 0; variant < LEAN_VARIANTS; variant++) {
        car c;
        car_init(&c, 200, 80000);
        dt_model *other = poly_dt_to(150, 60000, 8000); /* 28.7 m/s: US06 reaches 35.9 */
        if (variant == 1) { /* two models, the rear's motor shared by its wheels, rear primary,
                               any split, the R13-H rule */
            c.alloc.front = (alloc_axle){other, false};
            c.alloc.rear = (alloc_axle){c.dt, true};
            c.alloc.primary = ALLOC_REAR;
            c.alloc.front_ratio_min = 0.0;
            c.alloc.braking = ALLOC_BRAKING_R13H;
        }
        if (variant == 2) /* the wheels' grip caps them */
            c.veh.adhesion = 0.3;
        alloc_map_free(c.map);
        c.map = alloc_map_create(&c.alloc, 21, 21, NULL);
        c.cfg.map = c.map;
        pack_variant(&c, variant);
        const cyc_trace *u = variant == 6   ? downhill()
                             : variant == 7 ? cyc_builtin_find("wltc_class3b")
                                            : cyc_builtin_find("us06");
        sim_result lean[LEAN_NS];
        traced_untraced_together(&c, u, lean);
        for (int i = 0; i < LEAN_NS; i++)
            CHECK(lean[i].motor_j > 0.0 && fabs(lean[i].residual) < 1e-12);
        const sim_result *ed = &lean[0], *sa = &lean[1];
        CHECK(ed->axle[0].loss_j > 0.0 && ed->axle[1].loss_j > 0.0); /* both drive */
        CHECK(sa->single_axle_s > 0.0);
        if (variant == 1)
            CHECK(ed->trace_miss_s > 0.0); /* beyond the front's speed limit */
        if (variant == 2)
            CHECK(ed->adhesion_limited_s > 0.0);
        pack_variant_flags(ed, variant);
        car_free(&c);
        dt_model_free(other);
    }
}

/* A drivetrain whose loss is k T^2 at its wheel (ideal inverter, lossless gearbox), no idle. */
static dt_model *quad_dt(double k)
{
    const dt_spec s = {.motor = {.tech = MOT_PMSM,
                                 .ratings = {2500, 150000, 2000 * 2 * EV_PI / 60, 1250, 75000, 1.0},
                                 .kind = MOT_LOSS_POLYNOMIAL,
                                 .dc_voltage_v = 370,
                                 .poly = {.n = 1,
                                          .i = {0},
                                          .j = {2},
                                          .k = {k},
                                          .n_idle = 1,
                                          .idle_i = {0},
                                          .idle_k = {0.0}}},
                       .inverter = {.model = INV_IDEAL},
                       .gearbox = {1.0, 1.0, 0.0, 0.0, GBX_DECOUPLER_NONE, 0.0},
                       .wheel_radius_m = R_W};
    return dt_model_create(&s, NULL);
}

/* The regulation's largest adhesion utilisation at braking rate z (R13-H Annex 5, from
 * z >= 0.10 + 0.7 (k - 0.2) for k in [0.2, 0.8]), written out again here. */
static double k_allowed(double z)
{
    return z <= 0.10 ? 0.20 : z <= 0.52 ? (z + 0.04) / 0.7 : HUGE_VAL;
}

/* Every step of a traced run against adhesion (mu W_axle / 2 per wheel, W from the load-
 * transfer formula of MODEL.md 1 written out here) and, braking, against R13-H Annex 5; counts
 * the steps where the rear took its regulation limit. */
static void check_caps(const car *c, const cyc_trace *cyc, const sim_trace *t, size_t n, int *bad,
                       int *rear_at_cap)
{
    const veh_params *p = &c->veh;
    const double m = p->mass_kg, g = EV_G_M_S2, L = p->wheelbase_m, mu = p->adhesion;
    const double a_cg = p->cg_to_front_m, b_cg = L - a_cg, h = p->cg_height_m;
    const double m_eff = veh_mass_eff_kg(p);
    for (size_t k = 1; k < n; k++) { /* sample k carries step k - 1 */
        const double dt = cyc->time_s[k] - cyc->time_s[k - 1];
        const double acc = (cyc->speed_m_s[k] - cyc->speed_m_s[k - 1]) / dt;
        const double v = 0.5 * (cyc->speed_m_s[k] + cyc->speed_m_s[k - 1]);
        veh_road_load rl;
        veh_road_load_eval(p, v, 0.0, &rl);
        const double force = m_eff * acc + rl.roll_n + rl.aero_n;
        const double wf = m * g * (b_cg - h * acc / g) / L, wr = m * g - wf;
        double cap_f = 0.5 * mu * wf * R_W, cap_r = 0.5 * mu * wr * R_W;
        if (force < 0.0) {
            const double d = -force, z = d / (m * g), kz = k_allowed(z);
            double rear_n = kz * wr;
            if (z >= 0.15 && z <= 0.80) {
                double ideal = d * wr / (wf + wr);
                if (z >= 0.30 && z <= 0.45)
                    ideal = fmax(ideal, (z + 0.05) * wr);
                rear_n = fmin(rear_n, ideal);
            }
            cap_f = fmin(cap_f, 0.5 * kz * wf * R_W);
            cap_r = fmin(cap_r, 0.5 * rear_n * R_W);
            *rear_at_cap += fabs(t->rear_nm[k]) > 0.999 * cap_r && cap_r > 1.0;
        }
        *bad += fabs(t->front_nm[k]) > cap_f * (1 + 1e-9) + 1e-9;
        *bad += fabs(t->rear_nm[k]) > cap_r * (1 + 1e-9) + 1e-9;
    }
}

static void no_wheel_exceeds_adhesion_and_regen_keeps_to_r13h(void)
{
    car c;
    car_init(&c, 200, 80000);
    dt_model *lossy = quad_dt(0.05), *good = quad_dt(0.01);
    c.alloc.front.dt = lossy;
    c.alloc.rear.dt = good;
    c.alloc.primary = ALLOC_REAR;
    c.alloc.front_ratio_min = 0.0;
    c.alloc.braking = ALLOC_BRAKING_R13H;
    c.veh.adhesion = 0.5;
    c.veh.inertia_front_kg_m2 = c.veh.inertia_rear_kg_m2 = 2.2;
    c.cfg.map = NULL;
    const cyc_trace *cycles[2] = {cyc_builtin_find("us06"), cyc_builtin_find("udds")};
    for (int k = 0; k < 2; k++) {
        const cyc_trace *u = cycles[k];
        const size_t n = u->n;
        double *buf = calloc(4 * n, sizeof *buf);
        sim_trace t = {
            .time_s = buf, .front_nm = buf + n, .rear_nm = buf + 2 * n, .r = buf + 3 * n};
        for (int s = ALLOC_ED; s < ALLOC_STRATEGY_COUNT; s++) {
            if (alloc_strategy_needs_map((alloc_strategy)s))
                continue;
            sim_result r;
            CHECK(sim_run(&c.cfg, u, (alloc_strategy)s, &r, &t, NULL) == EV_OK);
            int bad = 0, at_cap = 0;
            check_caps(&c, u, &t, n, &bad, &at_cap);
            CHECK(bad == 0);
            /* the rear, rear-primary and with the better drivetrain, regenerates up to the
             * regulation's limit somewhere on these cycles; the front takes the rest */
            if (s == ALLOC_SA)
                CHECK(at_cap > 0);
            /* mu 0.5 and at most 3.8 m/s^2 (US06): both axles together always follow */
            CHECK(r.trace_miss_s == 0.0);
            if (k == 0 && s == ALLOC_SA)
                CHECK(r.adhesion_limited_steps > 0); /* the rear alone cannot take US06 */
        }
        free(buf);
    }
    dt_model_free(lossy);
    dt_model_free(good);
    car_free(&c);
}

/* A trace thinned as it is written (sim_trace.interval_s) holds exactly the samples thinning
 * the whole trace afterwards keeps: the first, the last, and each one at least the interval
 * (less 1e-9 of it) after the last kept. The forward model on US06 at 0.01 s (60 001 samples)
 * every 0.37 s, strategies stepped together and alone; the backward model every 7 s. Its room
 * (sim_trace_capacity) holds them; one sample less of room fails by name and writes nothing
 * beyond it. */
static void a_trace_thinned_as_written_keeps_what_thinning_it_after_keeps(void)
{
    car c;
    car_init(&c, 200, 80000);
    const cyc_trace *u = cyc_builtin_find("us06");
    const alloc_strategy s[] = {ALLOC_ED, ALLOC_ICA};
    for (int model = 0; model < 2; model++) {
        c.cfg.forward = model == 0;
        c.cfg.dt_s = model == 0 ? 0.01 : 0.0;
        const double every = model == 0 ? 0.37 : 7.0;
        const size_t n = sim_step_count(&c.cfg, u) + 1;
        const size_t room = sim_trace_capacity(&c.cfg, u, every);
        double *full_t = calloc(2 * n, sizeof *full_t), *full_soc = full_t + n;
        double *thin = calloc(2 * 2 * (room + 1), sizeof *thin);
        sim_trace full = {.time_s = full_t, .soc = full_soc};
        sim_trace tt[2];
        sim_trace *tp[2];
        for (int i = 0; i < 2; i++) {
            double *b = thin + (size_t)i * 2 * (room + 1);
            tt[i] = (sim_trace){
                .time_s = b, .soc = b + room + 1, .interval_s = every, .capacity = room};
            b[room] = -1.0; /* beyond the room: never written */
            tp[i] = &tt[i];
        }
        sim_result alone, together[2];
        CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &alone, &full, NULL) == EV_OK);
        CHECK(full.n_kept == n);
        CHECK(sim_run_strategies(&c.cfg, u, s, 2, together, tp, NULL) == EV_OK);
        CHECK(memcmp(&alone, &together[1], sizeof alone) == 0);
        /* thinning the whole trace by the rule */
        size_t m = 1, bad = 0;
        double last = full_t[0];
        bad += tt[1].time_s[0] != full_t[0] || tt[1].soc[0] != full_soc[0];
        for (size_t k = 1; k < n; k++) {
            if (k < n - 1 && full_t[k] - last < every * (1.0 - 1e-9))
                continue;
            last = full_t[k];
            bad += m >= room || tt[1].time_s[m] != full_t[k] || tt[1].soc[m] != full_soc[k];
            m++;
        }
        CHECK(bad == 0 && tt[1].n_kept == m && tt[0].n_kept == m);
        CHECK(m <= room && tt[1].time_s[room] == -1.0);
        /* samples every 0.37 s over 600 s: the first, 1621 more, the last; every 7 s: 0, 7, ...,
         * 595, then 600 */
        CHECK(m == (model == 0 ? 1623u : 87u));
        printf("  thinned as written: %zu of %zu samples, room %zu\n", m, n, room);
        /* one sample too little room */
        sim_trace small = tt[1];
        small.capacity = m - 1;
        ev_err e;
        sim_result r;
        CHECK(sim_run(&c.cfg, u, ALLOC_ICA, &r, &small, &e) == EV_ERANGE &&
              !strcmp(e.field, "traces"));
        CHECK(tt[1].time_s[room] == -1.0);
        free(full_t);
        free(thin);
    }
    car_free(&c);
}

int main(void)
{
    a_trace_thinned_as_written_keeps_what_thinning_it_after_keeps();
    strategies_stepped_together_give_what_each_gives_alone();
    runs_of_different_cars_stepped_together_give_what_each_gives_alone();
    one_drivetrain_books_the_same_traced_or_not();
    two_drivetrains_book_the_same_traced_or_not();
    a_yaw_moment_costs_energy_and_keeps_the_ledger_closed();
    forward_model_reports_the_speed_error_of_an_underpowered_car();
    road_energy_matches_a_closed_form_sum_over_the_steps();
    grade_energy_is_m_g_h();
    an_underpowered_car_misses_the_trace_without_nan();
    a_full_battery_takes_no_regen_and_says_so();
    an_empty_pack_stops_delivering_and_says_how_much_was_not_delivered();
    standing_still_books_the_idle_losses_before_and_after_driving();
    one_model_on_both_axles_gives_what_two_identical_models_give();
    a_cycle_beyond_the_tyres_grip_is_reported();
    regen_is_capped_by_the_charge_current_limit();
    traction_is_capped_by_the_discharge_current_limit();
    forward_model_follows_the_cycle_and_agrees_with_backward();
    no_wheel_exceeds_adhesion_and_regen_keeps_to_r13h();
    return CHECK_DONE();
}
