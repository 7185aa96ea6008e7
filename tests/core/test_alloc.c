/*
 * test_alloc.c - torque distribution (MODEL.md 4, thesis 3.2) against the closed forms of the
 * switching torque, Jensen's ED optimum for convex identical drivetrains, a brute-force search
 * in r, single-axle cars, braking rules and capped demands.
 */
#include "alloc.h"
#include "check.h"

#include <stdlib.h>

/* A request without caps: speed, side torque, deceleration, battery charge limit. */
static alloc_request rq(double v, double tau, double decel, double charge_max_w)
{
    alloc_request q = alloc_request_at(v, tau);
    q.decel_m_s2 = decel;
    q.charge_power_max_w = charge_max_w;
    return q;
}

static const double R_W = 0.36;

/* Ideal chain (ratio 1, lossless gearbox and inverter): the wheel sees the polynomial. */
static dt_model *poly_dt(const double (*terms)[3], size_t n, const double (*idle)[2], size_t n_idle)
{
    dt_spec s = {.motor = {.tech = MOT_PMSM,
                           .ratings = {600, 80000, 1500 * 2 * EV_PI / 60, 300, 40000, 1.0},
                           .kind = MOT_LOSS_POLYNOMIAL,
                           .dc_voltage_v = 356.16},
                 .inverter = {.model = INV_IDEAL},
                 .gearbox = {1.0, 1.0, 0.0, 0.0, false, 0.0},
                 .wheel_radius_m = R_W};
    s.motor.poly.n = n;
    for (size_t k = 0; k < n; k++) {
        s.motor.poly.i[k] = (int)terms[k][0];
        s.motor.poly.j[k] = (int)terms[k][1];
        s.motor.poly.k[k] = terms[k][2];
    }
    s.motor.poly.n_idle = n_idle;
    for (size_t k = 0; k < n_idle; k++) {
        s.motor.poly.idle_i[k] = (int)idle[k][0];
        s.motor.poly.idle_k[k] = idle[k][1];
    }
    return dt_model_create(&s, NULL);
}

static alloc_vehicle pair(const dt_model *f, const dt_model *r)
{
    return (alloc_vehicle){.front = {f, false},
                           .rear = {r, false},
                           .primary = ALLOC_FRONT,
                           .front_ratio_min = 0.5,
                           .front_ratio_max = 1.0,
                           .braking = ALLOC_BRAKING_FRONT_FIRST,
                           .regen_full_m_s = 10 / 3.6,
                           .regen_min_m_s = 3 / 3.6,
                           .stability_b_over_l = 1.36 / 2.66,
                           .stability_h_over_l = 0.6 / 2.66};
}

static void cubic_loss_switches_at_minus_2_a2_over_3_a3(void)
{
    static const double cubic[][3] = {
        {0, 0, 200}, {1, 0, 0.2}, {0, 1, 0.5}, {0, 2, -1e-3}, {0, 3, 2e-6}};
    dt_model *d = poly_dt(cubic, 5, NULL, 0);
    const alloc_vehicle v = pair(d, d);
    for (double s = 2.0; s < 40.0; s += 3.7) {
        double tau;
        CHECK(alloc_switching_torque(&v, s, false, &tau) == ALLOC_SWITCH);
        CHECK_NEAR_REL(tau, 2e-3 / (3 * 2e-6), 1e-8); /* 333.33 N m */
    }
    dt_model_free(d);
}

static void idle_discount_switches_at_sqrt_2_dp0_over_a2(void)
{
    static const double quad[][3] = {{0, 0, 300}, {1, 0, 1.0}, {0, 2, 0.01}};
    static const double idle[][2] = {{0, 50}, {1, 0.2}};
    dt_model *d = poly_dt(quad, 3, idle, 2);
    const alloc_vehicle v = pair(d, d);
    for (double s = 2.0; s < 40.0; s += 3.7) {
        const double w = s / R_W, dp0 = (300 + w) - (50 + 0.2 * w);
        double tau;
        CHECK(alloc_switching_torque(&v, s, false, &tau) == ALLOC_SWITCH);
        CHECK_NEAR_REL(tau, sqrt(2 * dp0 / 0.01), 1e-8);
        /* SA below, ED above, in the map's optimum too */
        double r;
        CHECK(alloc_optimum(&v, s, 0.9 * tau, 0.0, &r, NULL, NULL) == EV_OK && r == 1.0);
        CHECK(alloc_optimum(&v, s, 1.1 * tau, 0.0, &r, NULL, NULL) == EV_OK);
        CHECK_NEAR_ABS(r, 0.5, 1e-5);
    }
    dt_model_free(d);
}

static void convex_identical_drivetrains_split_evenly_everywhere(void)
{
    static const double quad[][3] = {{0, 0, 300}, {1, 0, 1.0}, {0, 2, 0.01}};
    dt_model *d = poly_dt(quad, 3, NULL, 0);
    const alloc_vehicle v = pair(d, d);
    alloc_map *m = alloc_map_create(&v, 21, 21, NULL);
    int off = 0, switched = 0, cells = 0;
    for (size_t i = 0; i < m->n_speed; i++) {
        CHECK(m->regime_traction[i] == ALLOC_ED_ALWAYS || m->regime_traction[i] == ALLOC_NO_DRIVE);
        CHECK(isnan(m->tau_sw_traction_nm[i]));
        for (size_t j = 0; j < m->n_torque; j++) { /* j = 0: r at a vanishing torque */
            const double r = m->r_traction[i * m->n_torque + j];
            if (isnan(r))
                continue;
            cells++;
            off += fabs(r - 0.5) > 1e-5;
            switched += alloc_map_ca_single_axle(m, m->speed_m_s[i], m->traction_nm[j]);
        }
    }
    CHECK(cells > 300 && off == 0 && switched == 0);
    alloc_result res;
    const alloc_request req = rq(20.0, 400.0, 0.0, HUGE_VAL);
    CHECK(alloc_side(&v, m, ALLOC_CA, &req, &res, NULL) == EV_OK && res.r == 0.5);
    alloc_map_free(m);
    dt_model_free(d);
}

/* PMSM-like drivetrains with a real idle loss and a table-free physical model. */
static dt_model *physical_dt(mot_tech tech)
{
    const dt_spec s = {
        .motor = {.tech = tech,
                  .ratings = {200, 80000, (tech == MOT_IM ? 15000 : 16000) * 2 * EV_PI / 60, 100,
                              40000, 1.0},
                  .kind = MOT_LOSS_PHYSICAL,
                  .dc_voltage_v = 356.16},
        .inverter = {INV_IGBT, 0.8, 0.001, 0.9, 0.0008, 0.040, 0.008, 400, 450, 10000, 30, 0},
        .gearbox = {10.5, 0.98, 0.04, 3.5e-5, false, 0.005},
        .wheel_radius_m = R_W};
    return dt_model_create(&s, NULL);
}

/* The side's traction limit never rises with speed, rounding included (the forward model's
 * driver reads a floor under it from its bins' upper edges: sim.c traction_floor): every
 * technology, a shared axle, one drivetrain, r held from both ends. At standstill it is the
 * ratings' through the gearbox, 2 x 200 N m x 0.98 x 10.5 with r >= 0.5; braking, the
 * gearbox's spin adds to the generating torque, 2 x (200 + 0.04) x 10.5 / 0.98 just above
 * standstill, so that limit rises (and is not floored). */
static void the_side_traction_limit_does_not_rise_with_speed(void)
{
    dt_model *pm = physical_dt(MOT_PMSM), *im = physical_dt(MOT_IM), *sr = physical_dt(MOT_SRM);
    alloc_vehicle cars[5] = {pair(pm, pm), pair(im, pm), pair(sr, im), pair(pm, NULL),
                             pair(im, sr)};
    cars[1].rear.shared = true;
    cars[3].front_ratio_min = 0.0;
    cars[4].front_ratio_min = 0.2;
    cars[4].front_ratio_max = 0.7;
    CHECK_NEAR_REL(alloc_side_torque_max_nm(&cars[0], 0.0), 2 * 200 * 0.98 * 10.5, 1e-12);
    CHECK_NEAR_REL(alloc_side_torque_min_nm(&cars[0], 1e-6), 2 * 200.04 * 10.5 / 0.98, 1e-9);
    CHECK(alloc_side_torque_min_nm(&cars[0], 1e-6) > alloc_side_torque_min_nm(&cars[0], 0.0));
    int rises = 0;
    const double v_top = 1.1 * dt_speed_max_m_s(pm); /* beyond every car's speed limit */
    for (int c = 0; c < 5; c++) {
        double last = HUGE_VAL;
        for (int k = 0; k <= 200000; k++) {
            const double v = v_top * k / 200000.0;
            const double t = alloc_side_torque_max_nm(&cars[c], v);
            rises += t > last;
            last = t;
        }
        CHECK(last == 0.0); /* beyond the speed limit */
    }
    CHECK(rises == 0);
    dt_model_free(pm);
    dt_model_free(im);
    dt_model_free(sr);
}

static void map_matches_a_brute_force_search_in_r(void)
{
    dt_model *pm = physical_dt(MOT_PMSM), *im = physical_dt(MOT_IM);
    const alloc_vehicle cars[2] = {pair(pm, pm), pair(im, pm)};
    for (int c = 0; c < 2; c++) {
        alloc_map *m = alloc_map_create(&cars[c], 21, 21, NULL);
        double worst = 0.0;
        int n = 0;
        for (size_t i = 1; i < m->n_speed; i++)
            for (size_t j = 1; j < m->n_torque; j++)
                for (int b = 0; b < 2; b++) {
                    const double tau = b ? m->braking_nm[j] : m->traction_nm[j];
                    const double r = (b ? m->r_braking : m->r_traction)[i * m->n_torque + j];
                    if (isnan(r))
                        continue;
                    double best = HUGE_VAL, l;
                    for (int k = 0; k <= 1000; k++) { /* r from 0.5 to 1 in steps of 0.0005 */
                        if (alloc_side_loss(&cars[c], m->speed_m_s[i], tau, 0.5 + 0.0005 * k, &l,
                                            NULL) == EV_OK)
                            best = fmin(best, l);
                    }
                    CHECK(alloc_side_loss(&cars[c], m->speed_m_s[i], tau, r, &l, NULL) == EV_OK);
                    if (isfinite(best)) {
                        worst = fmax(worst, (l - best) / best);
                        n++;
                    }
                }
        printf("  car %d: %d map cells, worst excess over brute force %.2e\n", c, n, worst);
        CHECK(n > 400 && worst <= 1e-3);
        alloc_map_free(m);
    }
    dt_model_free(pm);
    dt_model_free(im);
}

static void a_single_axle_car_has_one_strategy(void)
{
    dt_model *pm = physical_dt(MOT_PMSM);
    const alloc_vehicle v = {.front = {NULL, false},
                             .rear = {pm, true},
                             .front_ratio_min = 0.5,
                             .regen_full_m_s = 10 / 3.6,
                             .regen_min_m_s = 3 / 3.6,
                             .stability_b_over_l = 0.5,
                             .stability_h_over_l = 0.2};
    alloc_map *m = alloc_map_create(&v, 11, 11, NULL);
    const alloc_request req = rq(15.0, 600.0, 0.0, HUGE_VAL);
    double loss[5];
    for (int s = ALLOC_ED; s < ALLOC_STRATEGY_COUNT; s++) {
        alloc_result r;
        CHECK(alloc_side(&v, m, (alloc_strategy)s, &req, &r, NULL) == EV_OK);
        CHECK(r.r == 0.0 && r.front_nm == 0.0 && r.rear_nm == 600.0);
        loss[s] = r.loss_w;
    }
    CHECK(loss[0] == loss[1] && loss[1] == loss[2] && loss[2] == loss[3] && loss[3] == loss[4]);
    CHECK(m->regime_traction[3] == ALLOC_NO_DRIVE);
    alloc_map_free(m);
    dt_model_free(pm);
}

/* One drivetrain, front or rear, shared by its axle's two wheels: a side's torque is its axle's
 * share, within the envelope and the wheel cap, faded below regen_full braking; the loss is the
 * drivetrain's at twice the side torque, halved (dt_eval, the same bits); what is left braking
 * goes to the friction brakes; capped and cap_bound as the demand and the cap say. A binding
 * charge limit holds regeneration to it. */
static void one_drivetrain_takes_the_side_torque_within_envelope_and_cap(void)
{
    dt_model *pm = physical_dt(MOT_PMSM);
    for (int front = 0; front < 2; front++) {
        const alloc_vehicle v = {.front = {front ? pm : NULL, true},
                                 .rear = {front ? NULL : pm, true},
                                 .front_ratio_min = 0.5,
                                 .front_ratio_max = 1.0,
                                 .braking = ALLOC_BRAKING_FRONT_FIRST,
                                 .regen_full_m_s = 10 / 3.6,
                                 .regen_min_m_s = 3 / 3.6,
                                 .stability_b_over_l = 0.5,
                                 .stability_h_over_l = 0.2};
        int bad = 0;
        for (double speed = 0.5; speed < 40.0; speed += 2.9)
            for (double tau = -1400.0; tau <= 1400.0; tau += 175.0)
                for (int c = 0; c < 2; c++) {
                    const double cap = c ? 300.0 : HUGE_VAL;
                    alloc_request q = rq(speed, tau, 2.0, HUGE_VAL);
                    q.front_cap_nm = front ? cap : HUGE_VAL;
                    q.rear_cap_nm = front ? HUGE_VAL : cap;
                    const double env = 0.5 * (tau < 0.0 ? dt_wheel_torque_min_nm(pm, speed)
                                                        : dt_wheel_torque_max_nm(pm, speed));
                    const double lim = env < cap ? env : cap;
                    const double fade = speed >= 10 / 3.6  ? 1.0
                                        : speed <= 3 / 3.6 ? 0.0
                                                           : (speed - 3 / 3.6) / (7 / 3.6);
                    const double want = tau >= 0.0 ? (tau < lim ? tau : lim)
                                                   : (fade * tau > -lim ? fade * tau : -lim);
                    dt_point p;
                    alloc_result r;
                    const bool ok = alloc_side(&v, NULL, ALLOC_ED, &q, &r, NULL) == EV_OK &&
                                    dt_eval(pm, speed, 2.0 * want,
                                            want == 0.0 ? DT_IDLE : DT_ACTIVE, &p, NULL) == EV_OK;
                    const double mine = front ? r.front_nm : r.rear_nm;
                    const double other = front ? r.rear_nm : r.front_nm;
                    bad += !ok || r.delivered_nm != want || mine != want || other != 0.0 ||
                           r.r != (want != 0.0 ? (front ? 1.0 : 0.0) : 0.5) ||
                           r.loss_w != 0.5 * p.loss_w || r.power_elec_w != 0.5 * p.power_elec_w ||
                           r.friction_nm != (tau < 0.0 ? tau - want : 0.0) ||
                           r.capped != (tau > lim * (1 + 1e-12)) ||
                           r.cap_bound != (r.capped && cap < env) || r.regen_limited;
                }
        CHECK(bad == 0);
        /* a charge limit that binds: regeneration held to it, the rest to friction */
        alloc_result r;
        const alloc_request lim = rq(20.0, -600.0, 2.0, 3000.0);
        CHECK(alloc_side(&v, NULL, ALLOC_SA, &lim, &r, NULL) == EV_OK);
        CHECK(r.regen_limited && -r.power_elec_w <= 3000.0 &&
              -r.power_elec_w >= 3000.0 * (1 - 1e-8));
        CHECK(r.friction_nm < 0.0);
        CHECK_NEAR_ABS(r.delivered_nm + r.friction_nm, -600.0, 1e-9);
    }
    dt_model_free(pm);
}

static void braking_respects_stability_envelopes_battery_and_fade(void)
{
    dt_model *pm = physical_dt(MOT_PMSM);
    const alloc_vehicle v = pair(pm, pm);
    alloc_map *m = alloc_map_create(&v, 21, 21, NULL);
    const double decel = 4.0, r_stab = 1.36 / 2.66 + 0.6 / 2.66 * decel / EV_G_M_S2;
    for (int s = ALLOC_ED; s < ALLOC_STRATEGY_COUNT; s++) {
        alloc_result r;
        const alloc_request req = rq(20.0, -1500.0, decel, HUGE_VAL);
        CHECK(alloc_side(&v, m, (alloc_strategy)s, &req, &r, NULL) == EV_OK);
        CHECK(r.r >= r_stab - 1e-12); /* front axle locks first */
        CHECK(-r.front_nm <= dt_wheel_torque_min_nm(pm, 20.0) * (1 + 1e-9));
        CHECK(-r.rear_nm <= dt_wheel_torque_min_nm(pm, 20.0) * (1 + 1e-9));
        CHECK_NEAR_ABS(r.delivered_nm + r.friction_nm, -1500.0, 1e-9);
        CHECK(r.power_elec_w < 0.0);
        const alloc_request lim = rq(20.0, -1500.0, decel, 5000.0);
        CHECK(alloc_side(&v, m, (alloc_strategy)s, &lim, &r, NULL) == EV_OK);
        CHECK(r.regen_limited && -r.power_elec_w <= 5000.0); /* within, and close to, the limit */
        CHECK(-r.power_elec_w >= 5000.0 * (1 - 1e-8));
        CHECK(-r.power_elec_w > 4900.0 && r.friction_nm < 0.0);
    }
    alloc_result r;
    const alloc_request slow = rq(2.0 / 3.6, -800.0, 2.0, HUGE_VAL),
                        mid = rq(6.5 / 3.6, -800.0, 2.0, HUGE_VAL);
    CHECK(alloc_side(&v, m, ALLOC_ED, &slow, &r, NULL) == EV_OK);
    CHECK(r.delivered_nm == 0.0 && r.friction_nm == -800.0); /* no regen below 3 km/h */
    CHECK(alloc_side(&v, m, ALLOC_ED, &mid, &r, NULL) == EV_OK);
    CHECK_NEAR_REL(r.delivered_nm, -800.0 * (6.5 - 3.0) / 7.0, 1e-9); /* faded in between */
    alloc_map_free(m);
    dt_model_free(pm);
}

static void traction_beyond_the_envelopes_is_capped(void)
{
    dt_model *pm = physical_dt(MOT_PMSM);
    const alloc_vehicle v = pair(pm, pm);
    const double t_max = alloc_side_torque_max_nm(&v, 10.0);
    CHECK_NEAR_REL(t_max, 2 * dt_wheel_torque_max_nm(pm, 10.0), 1e-12);
    alloc_result r;
    const alloc_request req = rq(10.0, 2 * t_max, 0.0, HUGE_VAL);
    CHECK(alloc_side(&v, NULL, ALLOC_OPT, &req, &r, NULL) == EV_OK);
    CHECK(r.capped && r.delivered_nm == t_max);
    CHECK(alloc_side(&v, NULL, ALLOC_CA, &req, &r, NULL) == EV_EINVAL); /* CA needs its map */
    dt_model_free(pm);
}

static void maps_store_and_reload_byte_exactly(void)
{
    dt_model *pm = physical_dt(MOT_PMSM), *im = physical_dt(MOT_IM);
    const alloc_vehicle v = pair(im, pm);
    alloc_map *m = alloc_map_create(&v, 21, 17, NULL);
    const size_t n = alloc_map_serialize(m, NULL, 0);
    unsigned char *a = malloc(n), *b = malloc(n);
    CHECK(alloc_map_serialize(m, a, n) == n);
    alloc_map *back = alloc_map_deserialize(a, n, NULL);
    CHECK(back != NULL);
    CHECK(alloc_map_serialize(back, b, n) == n && memcmp(a, b, n) == 0);
    int same = 0;
    for (int k = 0; k < 200; k++) {
        const double s = 0.2 * k, t = 40.0 * k - 4000.0;
        const double x = alloc_map_r(m, s, t), y = alloc_map_r(back, s, t);
        same += (x == y) || (isnan(x) && isnan(y));
        same += alloc_map_ca_single_axle(m, s, t) == alloc_map_ca_single_axle(back, s, t);
    }
    CHECK(same == 400);
    ev_err e;
    CHECK(alloc_map_deserialize(a, n - 1, &e) == NULL); /* truncated */
    a[0] ^= 0xff;
    CHECK(alloc_map_deserialize(a, n, &e) == NULL); /* not a map */
    free(a);
    free(b);
    alloc_map_free(back);
    alloc_map_free(m);
    dt_model_free(pm);
    dt_model_free(im);
}

static void a_yaw_moment_shifts_torque_between_the_sides(void)
{
    dt_model *pm = physical_dt(MOT_PMSM);
    const alloc_vehicle v = pair(pm, pm);
    double l, r;
    /* M_z = (F_right - F_left) track / 2  =>  tau_right - tau_left = 2 M_z r_d / track */
    CHECK(alloc_sides_for_yaw(&v, 2000.0, 500.0, 1.62, R_W, &l, &r, NULL) == EV_OK);
    CHECK_NEAR_REL(l + r, 2000.0, 1e-15);
    CHECK_NEAR_REL((r - l) / R_W * 1.62 / 2.0, 500.0, 1e-12);
    alloc_vehicle diff = v;
    diff.rear.shared = true;
    CHECK(alloc_sides_for_yaw(&diff, 2000.0, 500.0, 1.62, R_W, &l, &r, NULL) == EV_EINVAL);
    CHECK(alloc_sides_for_yaw(&diff, 2000.0, 0.0, 1.62, R_W, &l, &r, NULL) == EV_OK && l == r);
    dt_model_free(pm);
}

/* Asymmetric quadratic losses a_f T_f^2 and a_r T_r^2 at the wheel, no idle loss (MODEL.md 4):
 * the optimum front share is a_r / (a_f + a_r) = 1/6 for a_f = 0.05, a_r = 0.01, and the loss
 * against ED is (a_f r*^2 + a_r (1 - r*)^2) / (0.25 (a_f + a_r)) = 5/9. */
static void asymmetric_quadratic_losses_split_at_a_r_over_the_sum(void)
{
    static const double lossy[][3] = {{0, 2, 0.05}}, good[][3] = {{0, 2, 0.01}};
    static const double no_idle[][2] = {{0, 0.0}};
    dt_model *f = poly_dt(lossy, 1, no_idle, 1), *r = poly_dt(good, 1, no_idle, 1);
    alloc_vehicle v = pair(f, r);
    v.front_ratio_min = 0.0;
    CHECK(alloc_primary_auto(&v) == ALLOC_REAR); /* the rear loses less alone */
    v.primary = ALLOC_REAR;
    const double r_opt = 0.01 / 0.06,
                 ratio = (0.05 * r_opt * r_opt + 0.01 * (1 - r_opt) * (1 - r_opt)) / (0.25 * 0.06);
    CHECK_NEAR_REL(ratio, 5.0 / 9.0, 1e-12);
    alloc_map *m = alloc_map_create(&v, 21, 21, NULL);
    for (double s = 2.0; s < 40.0; s += 5.3)
        for (double tau = 20.0; tau < 500.0; tau *= 1.7) {
            double ropt, lopt, led;
            CHECK(alloc_optimum(&v, s, tau, 0.0, &ropt, &lopt, NULL) == EV_OK);
            CHECK_NEAR_ABS(ropt, r_opt, 1e-4);
            CHECK(alloc_side_loss(&v, s, tau, 0.5, &led, NULL) == EV_OK);
            CHECK_NEAR_REL(lopt / led, ratio, 1e-6);
            CHECK_NEAR_ABS(alloc_map_r(m, s, tau), r_opt, 1e-4); /* the map knows it too */
            alloc_result res;
            const alloc_request q = rq(s, tau, 0.0, HUGE_VAL);
            CHECK(alloc_side(&v, m, ALLOC_SA, &q, &res, NULL) == EV_OK && res.r == 0.0);
            CHECK(alloc_side(&v, m, ALLOC_OPT, &q, &res, NULL) == EV_OK);
            CHECK_NEAR_ABS(res.r, r_opt, 1e-4);
        }
    /* pinned to the front, SA drives the front; the thesis' r >= 0.5 puts OPT on that bound */
    v.primary = ALLOC_FRONT;
    alloc_result res;
    const alloc_request q = rq(20.0, 300.0, 0.0, HUGE_VAL);
    CHECK(alloc_side(&v, m, ALLOC_SA, &q, &res, NULL) == EV_OK && res.r == 1.0);
    v.front_ratio_min = 0.5;
    CHECK(alloc_side(&v, m, ALLOC_OPT, &q, &res, NULL) == EV_OK);
    CHECK_NEAR_ABS(res.r, 0.5, 1e-6);
    alloc_map_free(m);
    dt_model_free(f);
    dt_model_free(r);
}

/* An optimum inside the scan's cell at an end of [0, 1] (the scan's best point is that end):
 * a_f = 0.24, a_r = 0.01 put it at r* = a_r / (a_f + a_r) = 0.04 (the first cell is [0, 1/12]),
 * losing a_f a_r / (a_f + a_r) T^2 = 0.0096 T^2 against the rear alone's 0.01 T^2; the
 * drivetrains swapped, at 0.96 in the last cell. */
static void an_optimum_in_the_end_cell_of_the_scan_is_found(void)
{
    static const double lossy[][3] = {{0, 2, 0.24}}, good[][3] = {{0, 2, 0.01}};
    static const double no_idle[][2] = {{0, 0.0}};
    dt_model *a = poly_dt(lossy, 1, no_idle, 1), *b = poly_dt(good, 1, no_idle, 1);
    for (int swap = 0; swap < 2; swap++) {
        alloc_vehicle v = swap ? pair(b, a) : pair(a, b);
        v.front_ratio_min = 0.0;
        v.primary = alloc_primary_auto(&v);
        CHECK(v.primary == (swap ? ALLOC_FRONT : ALLOC_REAR));
        const double r_opt = swap ? 0.96 : 0.04;
        for (double tau = 30.0; tau < 500.0; tau *= 1.9) {
            double r, l, l_alone;
            CHECK(alloc_optimum(&v, 12.0, tau, 0.0, &r, &l, NULL) == EV_OK);
            CHECK_NEAR_ABS(r, r_opt, 1e-4);
            CHECK(alloc_side_loss(&v, 12.0, tau, swap ? 1.0 : 0.0, &l_alone, NULL) == EV_OK);
            CHECK_NEAR_REL(l / l_alone, 0.96, 1e-7);
        }
    }
    dt_model_free(a);
    dt_model_free(b);
}

/* A plain cell (alloc_map.plain_traction) takes the plain bilinear blend of its corners: the
 * bits of the regime-aware blend, which a copy with no plain cell takes everywhere; at a cell's
 * middle, the mean of its four corners. */
static void a_plain_cell_gives_the_blend_of_its_corners(void)
{
    dt_model *pm = physical_dt(MOT_PMSM), *im = physical_dt(MOT_IM);
    const alloc_vehicle v = pair(im, pm);
    alloc_map *m = alloc_map_create(&v, 21, 17, NULL);
    const size_t n = alloc_map_serialize(m, NULL, 0), ns = m->n_speed, nt = m->n_torque;
    unsigned char *a = malloc(n);
    alloc_map_serialize(m, a, n);
    alloc_map *general = alloc_map_deserialize(a, n, NULL);
    CHECK(general != NULL);
    /* read back, the flags are derived again */
    CHECK(memcmp(general->plain_traction, m->plain_traction, 2 * ns * nt) == 0);
    int plain = 0, not_plain = 0;
    for (size_t i = 0; i + 1 < ns; i++)
        for (size_t j = 0; j + 1 < nt; j++) {
            plain += m->plain_traction[i * nt + j] + m->plain_braking[i * nt + j];
            not_plain += !m->plain_traction[i * nt + j] + !m->plain_braking[i * nt + j];
        }
    CHECK(plain > 100 && not_plain > 10);
    memset(general->plain_traction, 0, 2 * ns * nt); /* plain_braking follows it */
    const double v_end = m->speed_m_s[ns - 1];
    int same = 0, total = 0;
    for (int k = 0; k <= 400; k++)
        for (int q = -60; q <= 60; q++) {
            const double s = v_end * k / 400.0;
            const double t = (q < 0 ? -m->braking_nm[nt - 1] : m->traction_nm[nt - 1]) * q / 60.0;
            const double x = alloc_map_r(m, s, t), y = alloc_map_r(general, s, t);
            same += memcmp(&x, &y, sizeof x) == 0;
            total++;
        }
    CHECK(same == total);
    /* the middle of a plain cell: u = w = 1/2 */
    int middles = 0;
    for (size_t i = 0; i + 1 < ns; i += 3)
        for (size_t j = 1; j + 1 < nt; j += 2) {
            if (!m->plain_traction[i * nt + j])
                continue;
            const double *r = m->r_traction;
            const double mean = 0.25 * (r[i * nt + j] + r[i * nt + j + 1] + r[(i + 1) * nt + j] +
                                        r[(i + 1) * nt + j + 1]);
            const double s = 0.5 * (m->speed_m_s[i] + m->speed_m_s[i + 1]);
            const double t = 0.5 * (m->traction_nm[j] + m->traction_nm[j + 1]);
            CHECK_NEAR_ABS(alloc_map_r(m, s, t), mean, 1e-12);
            middles++;
        }
    CHECK(middles > 10);
    free(a);
    alloc_map_free(general);
    alloc_map_free(m);
    dt_model_free(pm);
    dt_model_free(im);
}

/* Identical drivetrains with an idle discount: r* jumps from 1 to 0.5 at tau_sw. The lookup
 * interpolates within a regime only, so just below tau_sw it says 1 and just above 0.5, where a
 * bilinear blend across the jump would give something in between. */
static void the_map_lookup_does_not_interpolate_across_the_switching_line(void)
{
    static const double quad[][3] = {{0, 0, 300}, {1, 0, 1.0}, {0, 2, 0.01}};
    static const double idle[][2] = {{0, 50}, {1, 0.2}};
    dt_model *d = poly_dt(quad, 3, idle, 2);
    const alloc_vehicle v = pair(d, d);
    alloc_map *m = alloc_map_create(&v, 21, 21, NULL);
    int checked = 0;
    for (double s = 3.0; s < 38.0; s += 4.1) {
        double tau;
        CHECK(alloc_switching_torque(&v, s, false, &tau) == ALLOC_SWITCH);
        const double below = alloc_map_r(m, s, 0.97 * tau), above = alloc_map_r(m, s, 1.03 * tau);
        CHECK(below == 1.0);
        CHECK_NEAR_ABS(above, 0.5, 1e-4);
        checked++;
    }
    CHECK(checked >= 8);
    alloc_map_free(m);
    dt_model_free(d);
}

/* R13-H Annex 5's bounds on the braking force of each axle, worked out by hand. */
static void braking_caps_follow_r13h_annex_5(void)
{
    double f, r;
    /* z = 0.05: only the k <= 0.2 bound of the low-adhesion end */
    alloc_braking_caps(ALLOC_BRAKING_R13H, 0.05, 12000, 8000, 1000, &f, &r);
    CHECK_NEAR_REL(f, 0.2 * 12000, 1e-14);
    CHECK_NEAR_REL(r, 0.2 * 8000, 1e-14);
    /* z = 0.2: k <= (0.2 + 0.04) / 0.7, and the rear not above the front: 4000 x 8000 / 20000 */
    alloc_braking_caps(ALLOC_BRAKING_R13H, 0.2, 12000, 8000, 4000, &f, &r);
    CHECK_NEAR_REL(f, 0.24 / 0.7 * 12000, 1e-14);
    CHECK_NEAR_REL(r, 1600, 1e-14);
    /* z = 0.35: the inversion up to k_r = z + 0.05 is allowed: max(2450, 0.4 x 7000) */
    alloc_braking_caps(ALLOC_BRAKING_R13H, 0.35, 13000, 7000, 7000, &f, &r);
    CHECK_NEAR_REL(r, 2800, 1e-14);
    /* z = 0.6: beyond the k bound, the ideal share only; z = 0.9: nothing but adhesion */
    alloc_braking_caps(ALLOC_BRAKING_R13H, 0.6, 14000, 6000, 12000, &f, &r);
    CHECK(f == HUGE_VAL);
    CHECK_NEAR_REL(r, 12000 * 6000 / 20000.0, 1e-14);
    alloc_braking_caps(ALLOC_BRAKING_R13H, 0.9, 14000, 6000, 18000, &f, &r);
    CHECK(f == HUGE_VAL && r == HUGE_VAL);
    alloc_braking_caps(ALLOC_BRAKING_ADHESION, 0.2, 12000, 8000, 4000, &f, &r);
    CHECK(f == HUGE_VAL && r == HUGE_VAL);
}

/* A cap on the primary wheel moves the rest to the other axle and says so. */
static void a_wheel_cap_moves_torque_to_the_other_axle(void)
{
    static const double quad[][3] = {{0, 2, 0.01}};
    dt_model *d = poly_dt(quad, 1, NULL, 0);
    alloc_vehicle v = pair(d, d);
    v.front_ratio_min = 0.0;
    alloc_request q = rq(20.0, 400.0, 0.0, HUGE_VAL);
    q.front_cap_nm = 150.0;
    alloc_result res;
    CHECK(alloc_side(&v, NULL, ALLOC_SA, &q, &res, NULL) == EV_OK);
    CHECK_NEAR_REL(res.front_nm, 150.0, 1e-12);
    CHECK_NEAR_REL(res.rear_nm, 250.0, 1e-12);
    CHECK(res.cap_bound && !res.capped);
    q.rear_cap_nm = 200.0; /* 350 N m is all the side can take */
    CHECK(alloc_side(&v, NULL, ALLOC_ED, &q, &res, NULL) == EV_OK);
    CHECK(res.capped && res.cap_bound);
    CHECK_NEAR_REL(res.delivered_nm, 350.0, 1e-12);
    dt_model_free(d);
}

int main(void)
{
    maps_store_and_reload_byte_exactly();
    a_plain_cell_gives_the_blend_of_its_corners();
    a_yaw_moment_shifts_torque_between_the_sides();
    cubic_loss_switches_at_minus_2_a2_over_3_a3();
    idle_discount_switches_at_sqrt_2_dp0_over_a2();
    convex_identical_drivetrains_split_evenly_everywhere();
    map_matches_a_brute_force_search_in_r();
    the_side_traction_limit_does_not_rise_with_speed();
    a_single_axle_car_has_one_strategy();
    one_drivetrain_takes_the_side_torque_within_envelope_and_cap();
    braking_respects_stability_envelopes_battery_and_fade();
    traction_beyond_the_envelopes_is_capped();
    asymmetric_quadratic_losses_split_at_a_r_over_the_sum();
    an_optimum_in_the_end_cell_of_the_scan_is_found();
    the_map_lookup_does_not_interpolate_across_the_switching_line();
    braking_caps_follow_r13h_annex_5();
    a_wheel_cap_moves_torque_to_the_other_axle();
    return CHECK_DONE();
}
