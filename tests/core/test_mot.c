/*
 * test_mot.c - motor models (MODEL.md 2.1): envelope; polynomial and table losses by hand;
 * efficiency-table conversion; the PMSM against an independent MTPA and field-weakening
 * solution written out here; voltage and current limits over a dense grid; induction-machine
 * idle and loss-minimising flux; every technology's efficiency map against MODEL.md's ranges;
 * a table sampled from the physical model reproduces it; the tabulation error.
 */
#include "check.h"
#include "inv.h"
#include "mot.h"

#include <stdlib.h>

static const double W_MAX = 16000 * 2 * EV_PI / 60; /* 1675.5 rad/s */

static mot_spec physical(mot_tech tech)
{
    return (mot_spec){
        .tech = tech,
        .ratings = {200, 80000, tech == MOT_IM ? 15000 * 2 * EV_PI / 60 : W_MAX, 100, 40000, 1.0},
        .kind = MOT_LOSS_PHYSICAL,
        .dc_voltage_v = 356.16};
}

static void envelope_is_peak_torque_then_peak_power_then_zero(void)
{
    mot_spec s = physical(MOT_SRM);
    s.ratings.generating_scale = 0.8;
    mot_model *m = mot_model_create(&s, NULL);
    CHECK(mot_torque_max_nm(m, 100.0) == 200.0);
    CHECK_NEAR_REL(mot_torque_max_nm(m, 800.0), 100.0, 1e-15);
    CHECK(mot_torque_max_nm(m, W_MAX) == 0.0);
    CHECK_NEAR_REL(mot_torque_min_nm(m, 800.0), 80.0, 1e-15);
    mot_point p;
    CHECK(mot_eval(m, 800.0, 101.0, &p, NULL) == EV_ERANGE);
    CHECK(mot_eval(m, 800.0, -81.0, &p, NULL) == EV_ERANGE);
    CHECK(mot_eval(m, 2000.0, 0.0, &p, NULL) == EV_ERANGE);
    mot_model_free(m);
}

static void polynomial_loss_and_idle_terms(void)
{
    mot_spec s = physical(MOT_PMSM);
    s.kind = MOT_LOSS_POLYNOMIAL;
    s.poly = (mot_poly){.n = 3, .i = {0, 1, 0}, .j = {0, 0, 2}, .k = {150, 0.5, 0.02}};
    mot_model *m = mot_model_create(&s, NULL);
    mot_point p;
    CHECK(mot_eval(m, 300.0, -120.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 150 + 0.5 * 300 + 0.02 * 120 * 120, 1e-14); /* 588 W */
    CHECK(mot_eval_idle(m, 300.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 300.0, 1e-14); /* no idle terms: the loss at T = 0 */
    CHECK(!p.inverter_active);
    mot_model_free(m);
    s.poly.n_idle = 1;
    s.poly.idle_i[0] = 1;
    s.poly.idle_k[0] = 0.1;
    m = mot_model_create(&s, NULL);
    CHECK(mot_eval_idle(m, 300.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 30.0, 1e-14);
    mot_model_free(m);
}

static const double tw[] = {0, 500, 1000}, tt[] = {-100, 0, 100};

static void loss_table_interpolates_bilinearly(void)
{
    static const double loss[] = {500, 100, 600, 700, 200, 900, 1100, 400, 1500};
    mot_spec s = physical(MOT_PMSM);
    s.ratings.max_speed_rad_s = 1000;
    s.kind = MOT_LOSS_TABLE;
    s.table = (mot_table_spec){3, 3, tw, tt, loss, false, NULL};
    mot_model *m = mot_model_create(&s, NULL);
    mot_point p;
    CHECK(mot_eval(m, 250.0, 50.0, &p, NULL) == EV_OK);
    /* u = 0.5 between rows 0 and 1, v = 0.5 between columns 1 and 2 */
    CHECK_NEAR_REL(p.loss_w, 0.25 * (100 + 600 + 200 + 900), 1e-14);
    CHECK(mot_eval_idle(m, 750.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 0.5 * (200 + 400), 1e-14); /* the T = 0 column */
    mot_model_free(m);
}

static void efficiency_table_converts_with_care_at_zero(void)
{
    static const double eff[] = {0.5, 0.5, 0.5, 0.9, 0.5, 0.8, 0.9, 0.5, 0.95};
    mot_spec s = physical(MOT_PMSM);
    s.ratings.max_speed_rad_s = 1000;
    s.kind = MOT_LOSS_TABLE;
    s.table = (mot_table_spec){3, 3, tw, tt, eff, true, NULL};
    mot_model *m = mot_model_create(&s, NULL);
    mot_point p;
    CHECK(mot_eval(m, 500.0, 100.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 50000 * (1 / 0.8 - 1), 1e-12); /* motoring: P (1/eta - 1) */
    CHECK(mot_eval(m, 500.0, -100.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 50000 * (1 - 0.9), 1e-12); /* generating: |P| (1 - eta) */
    CHECK(mot_eval(m, 500.0, 0.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 0.5 * (5000 + 12500), 1e-12); /* T = 0: mean of its neighbours */
    CHECK(mot_eval(m, 0.0, 100.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 12500, 1e-12); /* w = 0: the next speed row */
    mot_model_free(m);
}

/* A measured map's holes (NaN: not measured) take the nearest measured loss, first along speed
 * at the same torque, then along torque; a table of holes only is refused. Worked by hand:
 *         T = -100   0    100
 *   w 0  [  -    -     -  ]     ->  [100   50  300]  (column: the next row; 300 two rows down)
 *   500  [ 100   50    -  ]     ->  [100   50  300]  (nearest in its column: row 1000)
 *  1000  [  -    80   300 ]     ->  [100   80  300]  (nearest in its column: row 500) */
static void loss_table_fills_its_holes_from_the_nearest_cells(void)
{
    const double nan = (double)NAN;
    const double loss[] = {nan, nan, nan, 100, 50, nan, nan, 80, 300};
    static const double want[] = {100, 50, 300, 100, 50, 300, 100, 80, 300};
    mot_spec s = physical(MOT_PMSM);
    s.ratings.max_speed_rad_s = 1200; /* 100 N m at 1000 rad/s inside the envelope */
    s.ratings.peak_power_w = 200000;
    s.kind = MOT_LOSS_TABLE;
    s.table = (mot_table_spec){3, 3, tw, tt, loss, false, NULL};
    mot_model *m = mot_model_create(&s, NULL);
    CHECK(m != NULL);
    mot_point p;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            ev_err pe;
            const ev_status st = mot_eval(m, tw[i], tt[j], &p, &pe);
            if (st != EV_OK)
                printf("  (%g, %g): %s\n", tw[i], tt[j], pe.message);
            CHECK(st == EV_OK);
            CHECK_NEAR_REL(p.loss_w, want[3 * i + j], 1e-14);
        }
    mot_model_free(m);
    const double none[] = {nan, nan, nan, nan, nan, nan, nan, nan, nan};
    s.table.values = none;
    ev_err e;
    CHECK(mot_model_create(&s, &e) == NULL && strstr(e.message, "no value"));
}

/* ---- an independent PMSM solution from the derived parameters ---- */

typedef struct pm {
    double p, r, psi, ld, lq, v_max, kh, ke, c1, c3;
} pm;

static double pm_iq(const pm *q, double te, double id)
{
    return te / (1.5 * q->p * (q->psi + (q->ld - q->lq) * id));
}

static double pm_vmag(const pm *q, double we, double id, double iq)
{
    return hypot(q->r * id - we * q->lq * iq, q->r * iq + we * (q->ld * id + q->psi));
}

/* MTPA: the i_d that minimises the current for air-gap torque te, by a fine scan and then
 * the MTPA condition written as a root: d|i|^2/d(i_d) = 0 (bisection on its sign). */
static double pm_mtpa(const pm *q, double te)
{
    double lo = -2000, hi = 0;
    for (int k = 0; k < 200; k++) {
        const double m = 0.5 * (lo + hi), h = 1e-7;
        const double a = m * m + pow(pm_iq(q, te, m), 2),
                     b = (m + h) * (m + h) + pow(pm_iq(q, te, m + h), 2);
        if (b > a)
            hi = m;
        else
            lo = m;
    }
    return 0.5 * (lo + hi);
}

/* Field weakening: the i_d between MTPA and -psi/L_d where |v| = V_max. */
static double pm_fw(const pm *q, double te, double we, double id_mtpa)
{
    double lo = -q->psi / q->ld, hi = id_mtpa;
    for (int k = 0; k < 200; k++) {
        const double m = 0.5 * (lo + hi);
        if (pm_vmag(q, we, m, pm_iq(q, te, m)) > q->v_max)
            hi = m;
        else
            lo = m;
    }
    return 0.5 * (lo + hi);
}

typedef struct pm_result {
    double id, iq, copper, iron, mech, v;
} pm_result;

static pm_result pm_solve(const pm *q, double w, double t)
{
    pm_result r = {0};
    const double we = q->p * w;
    r.mech = (q->c1 * w + q->c3 * w * w * w) * w;
    for (int it = 0; it < 30; it++) { /* fixed point: iron and friction add air-gap torque */
        const double te = t + (r.iron + r.mech) / w;
        r.id = pm_mtpa(q, te);
        if (pm_vmag(q, we, r.id, pm_iq(q, te, r.id)) > q->v_max)
            r.id = pm_fw(q, te, we, r.id);
        r.iq = pm_iq(q, te, r.id);
        const double psi = hypot(q->psi + q->ld * r.id, q->lq * r.iq), f = we / (2 * EV_PI);
        r.iron = (q->kh * f + q->ke * f * f) * psi * psi;
    }
    r.copper = 1.5 * q->r * (r.id * r.id + r.iq * r.iq);
    r.v = pm_vmag(q, we, r.id, r.iq);
    return r;
}

static pm pm_from(const mot_physical *ph)
{
    return (pm){ph->pole_pairs, ph->r_s_ohm, ph->psi_m_wb, ph->l_d_h,       ph->l_q_h,
                ph->v_max_v,    ph->k_h,     ph->k_e,      ph->c1_nm_s_rad, ph->c3_nm_s3_rad3};
}

static void pmsm_below_base_speed_is_mtpa_by_hand(void)
{
    const mot_spec s = physical(MOT_PMSM);
    mot_model *m = mot_model_create(&s, NULL);
    const pm q = pm_from(mot_model_physical(m));
    const double w = 200.0, t = 120.0; /* half the base speed, 60 % torque */
    const pm_result r = pm_solve(&q, w, t);
    mot_point p;
    CHECK(mot_model_physical_direct(m, w, t, &p) == EV_OK);
    CHECK(r.v < q.v_max); /* MTPA region: voltage below its limit */
    CHECK_NEAR_REL(p.copper_w, r.copper, 1e-5);
    CHECK_NEAR_REL(p.iron_w, r.iron, 1e-5);
    CHECK_NEAR_REL(p.mech_w, r.mech, 1e-12);
    CHECK_NEAR_REL(p.current_peak_a, hypot(r.id, r.iq), 1e-5);
    CHECK(r.id < 0.0); /* reluctance torque: MTPA uses negative d-axis current */
    mot_model_free(m);
}

static void pmsm_in_field_weakening_sits_on_the_voltage_limit(void)
{
    const mot_spec s = physical(MOT_PMSM);
    mot_model *m = mot_model_create(&s, NULL);
    const mot_physical *ph = mot_model_physical(m);
    const pm q = pm_from(ph);
    const double w = 1200.0, t = 0.8 * 80000 / 1200.0; /* three times base speed */
    const pm_result r = pm_solve(&q, w, t);
    mot_point p;
    CHECK(mot_model_physical_direct(m, w, t, &p) == EV_OK);
    CHECK_NEAR_REL(r.v, q.v_max, 1e-9);
    CHECK_NEAR_REL(p.modulation_index * s.dc_voltage_v / 2, q.v_max, 1e-6);
    CHECK_NEAR_REL(p.copper_w, r.copper, 1e-5);
    CHECK_NEAR_REL(p.iron_w, r.iron, 1e-5);
    CHECK(p.current_peak_a <= ph->i_max_a);
    CHECK(p.feasible);
    mot_model_free(m);
}

static void limits_are_never_exceeded_over_a_dense_grid(void)
{
    for (int tech = MOT_PMSM; tech <= MOT_IM; tech++) {
        const mot_spec s = physical((mot_tech)tech);
        mot_model *m = mot_model_create(&s, NULL);
        const mot_physical *ph = mot_model_physical(m);
        int bad = 0;
        for (int i = 0; i <= 100; i++)
            for (int j = -50; j <= 50; j++) {
                const double w = s.ratings.max_speed_rad_s * i / 100.0 * (1 - 1e-9);
                const double t =
                    (j >= 0 ? mot_torque_max_nm(m, w) : mot_torque_min_nm(m, w)) * j / 50.0;
                mot_point p;
                mot_model_physical_direct(m, w, t, &p);
                bad += p.modulation_index * s.dc_voltage_v / 2 > ph->v_max_v * (1 + 1e-6);
                bad += p.current_peak_a > ph->i_max_a * (1 + 1e-6);
                bad += !p.feasible;
            }
        if (bad)
            printf("  technology %d: %d grid points beyond a limit\n", tech, bad);
        CHECK(bad == 0);
        mot_model_free(m);
    }
}

static void induction_idle_is_mechanical_loss_only(void)
{
    const mot_spec s = physical(MOT_IM);
    mot_model *m = mot_model_create(&s, NULL);
    const mot_physical *ph = mot_model_physical(m);
    mot_point p;
    CHECK(mot_eval_idle(m, 1000.0, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, (ph->c1_nm_s_rad * 1000 + ph->c3_nm_s3_rad3 * 1e9) * 1000, 1e-12);
    CHECK(p.copper_w == 0.0 && p.iron_w == 0.0 && !p.inverter_active);
    mot_model_free(m);
}

/* Loss of the IM at rated flux (i_d = rated), from the equations, for comparison. */
static double im_rated_flux_loss(const mot_physical *ph, double w, double t)
{
    const double kr = ph->l_m_h / ph->l_r_h, id = ph->i_d_rated_a;
    const double te = t + (ph->c1_nm_s_rad * w + ph->c3_nm_s3_rad3 * w * w * w);
    const double iq = te / (1.5 * ph->pole_pairs * ph->l_m_h * kr * id);
    const double we = ph->pole_pairs * w + ph->r_r_ohm / ph->l_r_h * iq / id, f = we / (2 * EV_PI);
    const double psi = ph->l_m_h * id;
    return 1.5 * ph->r_s_ohm * (id * id + iq * iq) + 1.5 * ph->r_r_ohm * kr * kr * iq * iq +
           (ph->k_h * f + ph->k_e * f * f) * psi * psi +
           (ph->c1_nm_s_rad * w + ph->c3_nm_s3_rad3 * w * w * w) * w;
}

static void loss_minimising_flux_beats_rated_flux_at_light_load(void)
{
    const mot_spec s = physical(MOT_IM);
    mot_model *m = mot_model_create(&s, NULL);
    const mot_physical *ph = mot_model_physical(m);
    mot_point p;
    mot_model_physical_direct(m, 200.0, 20.0, &p);
    const double rated = im_rated_flux_loss(ph, 200.0, 20.0);
    printf("  IM at 200 rad/s, 20 N m: %.0f W with loss-minimising flux, %.0f W at rated flux\n",
           p.loss_w, rated);
    CHECK(p.loss_w < 0.7 * rated);
    mot_model_physical_direct(m, 200.0, 200.0, &p); /* at full torque the flux is rated */
    CHECK_NEAR_REL(p.loss_w, im_rated_flux_loss(ph, 200.0, 200.0), 0.02);
    mot_model_free(m);
}

static void efficiency_maps_lie_in_the_model_ranges(void)
{
    static const double lo[] = {0.95, 0.93, 0.90}, hi[] = {0.97, 0.95, 0.94};
    for (int tech = MOT_PMSM; tech <= MOT_SRM; tech++) {
        const mot_spec s = physical((mot_tech)tech);
        mot_model *m = mot_model_create(&s, NULL);
        double best = 0.0;
        int bad = 0;
        for (int i = 1; i <= 80; i++)
            for (int j = 1; j <= 40; j++) {
                const double w = s.ratings.max_speed_rad_s * i / 80.0 * (1 - 1e-9);
                const double t = mot_torque_max_nm(m, w) * j / 40.0;
                mot_point a, g;
                mot_eval(m, w, t, &a, NULL);
                mot_eval(m, w, -t, &g, NULL);
                const double eff = t * w / (t * w + a.loss_w);
                best = fmax(best, eff);
                bad += !(a.loss_w >= 0.0 && g.loss_w >= 0.0 && eff <= 1.0);
                /* generating returns less electrical power than the shaft gives */
                bad += !(t * w - g.loss_w < t * w);
            }
        printf("  technology %d: peak efficiency %.4f\n", tech, best);
        CHECK(best >= lo[tech] && best <= hi[tech]);
        CHECK(bad == 0);
        mot_model_free(m);
    }
}

static void pmsm_idles_with_magnet_loss_then_field_weakening(void)
{
    const mot_spec s = physical(MOT_PMSM);
    mot_model *m = mot_model_create(&s, NULL);
    const mot_physical *ph = mot_model_physical(m);
    const double w_emf = s.dc_voltage_v / sqrt(3.0) / (ph->pole_pairs * ph->psi_m_wb);
    mot_point a, b;
    CHECK(mot_eval_idle(m, 0.5 * w_emf, &a, NULL) == EV_OK);
    CHECK(!a.inverter_active && a.copper_w == 0.0 && a.iron_w > 0.0);
    CHECK(mot_model_physical_direct(m, 1.0, 0.0, &b) == EV_OK);
    CHECK(w_emf < s.ratings.max_speed_rad_s); /* the back-EMF passes the DC link below w_max */
    CHECK(mot_eval_idle(m, 0.5 * (w_emf + s.ratings.max_speed_rad_s), &b, NULL) == EV_OK);
    CHECK(b.inverter_active && b.copper_w > 0.0 && b.current_peak_a <= ph->i_max_a);
    mot_model_free(m);
}

static void a_table_sampled_from_the_physical_model_reproduces_it(void)
{
    const mot_spec s = physical(MOT_PMSM);
    mot_model *phys = mot_model_create(&s, NULL);
    enum { NW = 41, NT = 41 };
    static double w[NW], t[NT], loss[NW * NT];
    for (int i = 0; i < NW; i++)
        w[i] = W_MAX * i / (NW - 1);
    for (int j = 0; j < NT; j++)
        t[j] = -200.0 + 400.0 * j / (NT - 1);
    for (int i = 0; i < NW; i++)
        for (int j = 0; j < NT; j++) {
            mot_point p;
            mot_model_physical_direct(phys, w[i], t[j], &p);
            loss[i * NT + j] = p.loss_w;
        }
    mot_spec ts = s;
    ts.kind = MOT_LOSS_TABLE;
    ts.table = (mot_table_spec){NW, NT, w, t, loss, false, NULL};
    mot_model *tab = mot_model_create(&ts, NULL);
    int exact = 0, n = 0;
    for (int i = 0; i < NW; i++)
        for (int j = 0; j < NT; j++) {
            mot_point p;
            if (mot_eval(tab, w[i], t[j], &p, NULL) != EV_OK)
                continue;
            n++;
            exact += p.loss_w == loss[i * NT + j];
        }
    CHECK(n > 800 && exact == n);
    mot_model_free(tab);
    mot_model_free(phys);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The table at its own nodes is the direct solution: the grid's solver starts each node from
 * its neighbours' (the parabola through their iron losses, one pass where that pass moves it by
 * <= 1e-3), the direct solution from nothing (three passes). Measured: at most 1.5e-5
 * relative. The split too: the table keeps the iron loss per node and the mechanical per speed,
 * the copper loss is the total less both; the three add up to the total. */
static void tabulated_nodes_equal_the_direct_solution(void)
{
    const mot_spec s = physical(MOT_PMSM);
    mot_model *m = mot_model_create(&s, NULL);
    const double t_pk = s.ratings.peak_torque_nm, w_max = s.ratings.max_speed_rad_s;
    double worst = 0.0, worst_split = 0.0;
    int n = 0;
    for (int i = 1; i < 121; i++) { /* the grid: 121 speeds, 60 torques each side of zero */
        const double w = w_max * i / 120.0;
        for (int j = -60; j <= 60; j++) {
            const double t = t_pk * j / 60.0;
            mot_point a, b;
            if (j == 0 || t > mot_torque_max_nm(m, w) || -t > mot_torque_min_nm(m, w) ||
                mot_eval(m, w, t, &a, NULL) != EV_OK)
                continue;
            CHECK(mot_model_physical_direct(m, w, t, &b) == EV_OK);
            worst = fmax(worst, fabs(a.loss_w - b.loss_w) / b.loss_w);
            const double parts[3][2] = {
                {a.copper_w, b.copper_w}, {a.iron_w, b.iron_w}, {a.mech_w, b.mech_w}};
            for (int k = 0; k < 3; k++) /* each part against the total: a part may be ~0 */
                worst_split = fmax(worst_split, fabs(parts[k][0] - parts[k][1]) / b.loss_w);
            CHECK_NEAR_REL(a.copper_w + a.iron_w + a.mech_w, a.loss_w, 1e-12);
            CHECK(a.copper_w >= 0.0 && a.iron_w >= 0.0 && a.mech_w >= 0.0);
            n++;
        }
    }
    printf("  PMSM table at %d nodes: within %.2e of the direct solution (its split %.2e of "
           "the total)\n",
           n, worst, worst_split);
    CHECK(n > 8000);
    CHECK(worst < 1e-4);
    CHECK(worst_split < 1e-4);
    mot_model_free(m);
}

/* An IGBT inverter's loss at a motor point (the table's current, modulation index and power
 * factor, or the direct solution's). */
static double igbt_loss_w(const mot_point *p, double dc_v)
{
    static const inv_params igbt = {INV_IGBT, 0.8,   0.001, 0.9,   0.0008, 0.040,
                                    0.008,    400.0, 450.0, 10000, 30.0,   0.0};
    const inv_point pt = {p->current_peak_a, fmin(p->modulation_index, 1.2),
                          fmax(-1.0, fmin(1.0, p->power_factor)), dc_v, 0.0};
    double l = 0.0;
    CHECK(inv_loss_eval(&igbt, &pt, &l, NULL) == EV_OK);
    return l;
}

static void tabulation_error_stays_within_its_documented_bound(void)
{
    for (int tech = MOT_PMSM; tech <= MOT_IM; tech++) {
        const mot_spec s = physical((mot_tech)tech);
        mot_model *m = mot_model_create(&s, NULL);
        enum { N = 4000 };
        static double rel[N], rel_inv[N];
        double worst_abs = 0.0, worst_inv = 0.0;
        int n = 0;
        for (int k = 0; k < N; k++) {
            const double w = s.ratings.max_speed_rad_s * fmod(k * 0.6180339887, 1.0) * 0.999;
            const double t = mot_torque_max_nm(m, w) * (2 * fmod(k * 0.4142135624, 1.0) - 1);
            mot_point a, b;
            mot_eval(m, w, t, &a, NULL);
            mot_model_physical_direct(m, w, t, &b);
            worst_abs = fmax(worst_abs, fabs(a.loss_w - b.loss_w));
            rel[n] = fabs(a.loss_w - b.loss_w) / fmax(b.loss_w, 1e-9);
            /* the inverter's loss through the table's current, modulation and power factor */
            const double ia = igbt_loss_w(&a, s.dc_voltage_v), ib = igbt_loss_w(&b, s.dc_voltage_v);
            worst_inv = fmax(worst_inv, fabs(ia - ib));
            rel_inv[n++] = fabs(ia - ib) / fmax(ib, 1e-9);
        }
        qsort(rel, (size_t)n, sizeof rel[0], cmp_double);
        qsort(rel_inv, (size_t)n, sizeof rel_inv[0], cmp_double);
        printf("  technology %d tabulated: loss error median %.2e, 99th percentile %.2e, max "
               "%.2e relative; max %.1f W absolute\n",
               tech, rel[n / 2], rel[n * 99 / 100], rel[n - 1], worst_abs);
        printf("  technology %d tabulated: IGBT inverter loss through its current, modulation and "
               "power factor: median %.2e, 99th percentile %.2e, max %.2e relative; max %.1f W\n",
               tech, rel_inv[n / 2], rel_inv[n * 99 / 100], rel_inv[n - 1], worst_inv);
        /* measured: p99 4.5e-3 (PMSM), 3.7e-3 (IM on its 61 x 61 grid; 2.6e-3 on 121 x 121,
         * its table's zero column on the V's point at zero electromagnetic torque; 2.3e-2 with
         * the column at zero shaft torque); at most 19 W (PMSM), 20 W (IM) */
        CHECK(rel[n / 2] < 1e-3);
        CHECK(rel[n * 99 / 100] < 0.005); /* the speed issue's 0.5 % */
        CHECK(worst_abs <
              (tech == MOT_PMSM ? 0.0004 : 0.0003) * s.ratings.peak_power_w); /* 32, 24 W */
        /* the inverter's loss through the table's current, modulation index and power factor:
         * measured p99 5.8e-3, at most 14 W (PMSM), 2.3e-3 and 11 W (IM; 1.3e-3 and 2.2 W on
         * 121 x 121; p99 0.35 and 67 W when its table interpolated the current and modulation
         * index themselves: they grow as the square root of the torque from its zero column) */
        CHECK(rel_inv[n * 99 / 100] < 0.01);
        CHECK(worst_inv < 0.0003 * s.ratings.peak_power_w); /* 24 W */
        mot_model_free(m);
    }
}

int main(void)
{
    envelope_is_peak_torque_then_peak_power_then_zero();
    polynomial_loss_and_idle_terms();
    loss_table_interpolates_bilinearly();
    efficiency_table_converts_with_care_at_zero();
    loss_table_fills_its_holes_from_the_nearest_cells();
    pmsm_below_base_speed_is_mtpa_by_hand();
    pmsm_in_field_weakening_sits_on_the_voltage_limit();
    limits_are_never_exceeded_over_a_dense_grid();
    induction_idle_is_mechanical_loss_only();
    loss_minimising_flux_beats_rated_flux_at_light_load();
    efficiency_maps_lie_in_the_model_ranges();
    pmsm_idles_with_magnet_loss_then_field_weakening();
    a_table_sampled_from_the_physical_model_reproduces_it();
    tabulated_nodes_equal_the_direct_solution();
    tabulation_error_stays_within_its_documented_bound();
    return CHECK_DONE();
}
