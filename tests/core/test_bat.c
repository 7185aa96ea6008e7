/*
 * test_bat.c - battery pack (MODEL.md 3): current from power against the closed form at a hand
 * point, undeliverable power, limits, energy bookkeeping over a profile, the RC branch.
 */
#include "bat.h"
#include "check.h"

static bat_params pack(void)
{
    bat_params p = {.cells_series = 96,
                    .cells_parallel = 4,
                    .cell_capacity_ah = 50,
                    .n_ocv = 7,
                    .ocv_soc = {0, 0.1, 0.25, 0.5, 0.75, 0.9, 1},
                    .ocv_v = {3.50, 3.57, 3.63, 3.71, 3.93, 4.08, 4.19},
                    .n_r0 = 2,
                    .r0_soc = {0, 1},
                    .r0_ohm = {0.0012, 0.0012},
                    .max_discharge_current_a = 1000,
                    .max_charge_current_a = 400,
                    .voltage_min_v = 96 * 2.8,
                    .voltage_max_v = 96 * 4.25,
                    .soc_min = 0.05,
                    .soc_max = 1.0,
                    .charge_efficiency = 0.9};
    return p;
}

static void current_for_50_kw_by_hand(void)
{
    const bat_params p = pack();
    const bat_state s = bat_state_at(&p, 0.5, 0.0);
    CHECK_NEAR_REL(bat_ocv_v(&p, 0.5), 356.16, 1e-12);
    CHECK_NEAR_REL(bat_r0_ohm(&p, 0.5), 0.0288, 1e-12);
    bat_point pt;
    CHECK(bat_current_for_power(&p, &s, 50000, &pt, NULL, NULL) == EV_OK);
    /* I = (E - sqrt(E^2 - 4 R P)) / (2 R) = 142.01725 A, V_t = 352.06990 V */
    CHECK_NEAR_REL(pt.current_a, 142.0172515511522, 1e-12);
    CHECK_NEAR_REL(pt.terminal_v, 352.06990315532676, 1e-12);
    CHECK_NEAR_REL(pt.terminal_v * pt.current_a, 50000, 1e-12);
    CHECK_NEAR_REL(pt.loss_w, 0.0288 * pt.current_a * pt.current_a, 1e-12);
    CHECK(bat_current_for_power(&p, &s, -30000, &pt, NULL, NULL) == EV_OK);
    CHECK(pt.current_a < 0 && pt.terminal_v > 356.16);
    CHECK_NEAR_REL(pt.terminal_v * pt.current_a, -30000, 1e-12);
}

/* V_t = (E + sqrt(E^2 - 4 R P)) / 2 as bat_current_for_power finds it is E - R I, and V_t I is
 * P, from a few watts to near the pack's most, charging and discharging. */
static void terminal_voltage_is_the_ohmic_drop_at_every_power(void)
{
    const bat_params p = pack();
    const bat_state s = bat_state_at(&p, 0.5, 0.0);
    const double e = 356.16, r = 0.0288, most = e * e / (4.0 * r); /* 1.10 MW */
    const double powers[] = {1.0, 250.0, 5e3, 8e4, 0.5 * most, 0.99 * most, -1.0, -5e3, -1.5e5};
    for (size_t k = 0; k < sizeof powers / sizeof powers[0]; k++) {
        bat_point pt;
        CHECK(bat_current_for_power(&p, &s, powers[k], &pt, NULL, NULL) == EV_OK);
        CHECK_NEAR_REL(pt.terminal_v, e - r * pt.current_a, 1e-12);
        CHECK_NEAR_REL(pt.terminal_v * pt.current_a, powers[k], 1e-12);
    }
}

static void undeliverable_power_is_reported_with_the_maximum(void)
{
    const bat_params p = pack();
    const bat_state s = bat_state_at(&p, 0.5, 0.0);
    bat_point pt = {.current_a = -7};
    double p_max = 0;
    ev_err e;
    CHECK(bat_current_for_power(&p, &s, 2e6, &pt, &p_max, &e) == EV_ERANGE);
    CHECK_NEAR_REL(p_max, 356.16 * 356.16 / (4 * 0.0288), 1e-12); /* 1.101128 MW */
    CHECK(pt.current_a == -7);                                    /* nothing written */
    CHECK(strstr(e.message, "cannot deliver") != NULL);
    /* a state that is not finite (an RC voltage run to NaN) gives a message without NaN */
    const bat_state nan_rc = bat_state_at(&p, 0.5, NAN);
    CHECK(bat_current_for_power(&p, &nan_rc, 5e4, &pt, NULL, &e) == EV_ERANGE);
    CHECK(strstr(e.message, "nan") == NULL && strstr(e.message, "not a finite") != NULL);
    CHECK(bat_current_for_power(&p, &s, INFINITY, &pt, NULL, &e) == EV_ERANGE);
    CHECK(strstr(e.message, "inf") == NULL);
}

static void limits_at(const bat_params *p, double soc, double *dis, double *chg)
{
    const bat_state s = bat_state_at(p, soc, 0.0);
    bat_power_limits(p, &s, dis, chg);
}

static void power_limits_follow_current_voltage_and_soc(void)
{
    const bat_params p = pack();
    double dis, chg;
    limits_at(&p, 0.5, &dis, &chg);
    CHECK_NEAR_REL(dis, (356.16 - 0.0288 * 1000) * 1000, 1e-12); /* current-limited */
    CHECK_NEAR_REL(chg, (356.16 + 0.0288 * 400) * 400, 1e-12);
    limits_at(&p, 0.05, &dis, &chg);
    CHECK(dis == 0.0 && chg > 0.0);
    limits_at(&p, 1.0, &dis, &chg);
    CHECK(chg == 0.0 && dis > 0.0);
    bat_params q = p;
    q.voltage_max_v = 96 * 4.19 + 2.0; /* full pack: charging is voltage-limited */
    limits_at(&q, 0.999, &dis, &chg);
    const double e = bat_ocv_v(&q, 0.999), i = (q.voltage_max_v - e) / 0.0288;
    CHECK_NEAR_REL(chg, (e + 0.0288 * i) * i, 1e-12);
}

static void energy_bookkeeping_over_a_profile(void)
{
    const bat_params p = pack();
    bat_state s = bat_state_at(&p, 0.9, 0.0);
    static const double profile_w[] = {20000, 60000, -25000, 0, 80000, -40000, 5000};
    double e_ocv = 0, e_term = 0, e_loss = 0, charge = 0;
    for (int k = 0; k < 700; k++) {
        bat_point pt;
        const double pw = profile_w[k % 7];
        CHECK(bat_current_for_power(&p, &s, pw, &pt, NULL, NULL) == EV_OK);
        e_ocv += pt.ocv_v * pt.current_a;
        e_term += pw;
        e_loss += pt.loss_w;
        charge += pt.current_a;
        bat_state_step(&p, &s, pt.current_a, 1.0);
    }
    CHECK_NEAR_REL(e_ocv, e_term + e_loss, 1e-12); /* OCV I dt = terminal + R0 I^2 dt */
    CHECK_NEAR_REL(0.9 - s.soc, charge / (4 * 50 * 3600.0), 1e-12);
}

/* The state's OCV and R0 follow its SOC across every cell of the tables, down and back up
 * and past both ends: the same values as looking the SOC up afresh. */
static void state_tables_follow_the_soc(void)
{
    bat_params p = pack();
    const double r0_soc[] = {0.0, 0.3, 0.7, 1.0}, r0_ohm[] = {0.0015, 0.0012, 0.0012, 0.0018};
    memcpy(p.r0_soc, r0_soc, sizeof r0_soc);
    memcpy(p.r0_ohm, r0_ohm, sizeof r0_ohm);
    p.n_r0 = 4;
    bat_state s = bat_state_at(&p, 0.97, 0.0);
    const double amps[] = {600.0, -900.0, 300.0}; /* 0.97 -> -0.03 -> 1.47 -> 0.97 (720 kC) */
    for (int leg = 0; leg < 3; leg++)
        for (int k = 0; k < 1200; k++) {
            bat_state_step(&p, &s, amps[leg], 1.0);
            CHECK(s.ocv_v == bat_ocv_v(&p, s.soc) && s.r0_ohm == bat_r0_ohm(&p, s.soc));
        }
    CHECK_NEAR_REL(s.soc, 0.97, 1e-12);
}

static void rc_branch_follows_its_exponential(void)
{
    bat_params p = pack();
    p.rc_resistance_ohm = 0.0008;
    p.rc_capacitance_f = 25000; /* tau = 20 s, pack R = 0.0192 ohm */
    bat_state s = bat_state_at(&p, 0.5, 0.0);
    for (int k = 0; k < 20; k++)
        bat_state_step(&p, &s, 100.0, 1.0);
    CHECK_NEAR_REL(s.v_rc_v, 0.0192 * 100 * (1 - exp(-1.0)), 1e-12);
    bat_point pt;
    CHECK(bat_current_for_power(&p, &s, 30000, &pt, NULL, NULL) == EV_OK);
    CHECK_NEAR_REL(pt.terminal_v, bat_ocv_v(&p, s.soc) - s.v_rc_v - 0.0288 * pt.current_a, 1e-12);
    CHECK_NEAR_REL(pt.terminal_v * pt.current_a, 30000, 1e-12);
}

static void usable_energy_integrates_the_ocv(void)
{
    bat_params p = pack();
    p.n_ocv = 2;
    p.ocv_soc[0] = 0;
    p.ocv_soc[1] = 1;
    p.ocv_v[0] = 3.0;
    p.ocv_v[1] = 4.0;
    p.soc_min = 0.2;
    p.soc_max = 0.8;
    CHECK_NEAR_REL(bat_usable_energy_j(&p), 0.6 * 96 * 3.5 * 200 * 3600, 1e-12);
    const bat_params q = pack(); /* mean OCV over 0..1 by the trapezoid rule: 3.78025 V */
    bat_params r = q;
    r.soc_min = 0.0;
    CHECK_NEAR_REL(bat_usable_energy_j(&r), 96 * 3.78025 * 200 * 3600, 1e-12);
}

static void invalid_packs_are_refused(void)
{
    bat_params p = pack();
    CHECK(bat_params_validate(&p, NULL) == EV_OK);
    p.ocv_v[3] = NAN;
    CHECK(bat_params_validate(&p, NULL) == EV_EINVAL);
    p = pack();
    p.soc_min = 0.9;
    p.soc_max = 0.5;
    CHECK(bat_params_validate(&p, NULL) == EV_EINVAL);
    p = pack();
    p.rc_resistance_ohm = 0.001;
    CHECK(bat_params_validate(&p, NULL) == EV_EINVAL); /* R without C */
}

int main(void)
{
    current_for_50_kw_by_hand();
    terminal_voltage_is_the_ohmic_drop_at_every_power();
    undeliverable_power_is_reported_with_the_maximum();
    power_limits_follow_current_voltage_and_soc();
    energy_bookkeeping_over_a_profile();
    state_tables_follow_the_soc();
    rc_branch_follows_its_exponential();
    usable_energy_integrates_the_ocv();
    invalid_packs_are_refused();
    return CHECK_DONE();
}
