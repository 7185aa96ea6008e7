/*
 * test_inv.c - inverter losses (MODEL.md 2.2) against a hand-computed point: I = 300 A,
 * m = 0.9, cos(phi) = +/-0.85, V_dc = 400 V, the IGBT defaults. Per switch position, by hand:
 * P_T = 0.8*300*(1/(2 pi) + 0.765/8) + 0.001*300^2*(1/8 + 0.765/(3 pi)) = 79.7024 W,
 * P_D = 0.9*300*(1/(2 pi) - 0.765/8) + 0.0008*300^2*(1/8 - 0.765/(3 pi)) = 20.3089 W,
 * P_sw = 10 kHz * 48 mJ * 300/(pi 450) * 400/400 = 101.8592 W; six positions + 30 W standby.
 */
#include "check.h"
#include "inv.h"

static const inv_params igbt = {INV_IGBT, 0.8, 0.001, 0.9,   0.0008, 0.040,
                                0.008,    400, 450,   10000, 30,     0};

static void igbt_motoring_point_by_hand(void)
{
    const inv_point pt = {300, 0.9, 0.85, 400, 0};
    double loss;
    CHECK(inv_loss_eval(&igbt, &pt, &loss, NULL) == EV_OK);
    CHECK_NEAR_REL(loss, 6 * (79.70239822997287 + 20.30891512447735 + 101.85916357881302) + 30,
                   1e-12);
    CHECK_NEAR_REL(loss, 1241.2228615995796, 1e-12);
}

/* The loss in two parts (inv_prepare once at I = 300 A, cos(phi) = 0.85, then
 * inv_prepared_loss at several modulation indices and DC links) is the formula's at each: by
 * hand as above, m = 0.9 at 400 V 1241.2229 W, m = 0.6 at 320 V 1121.8073 W, m = 1.2 at
 * 280 V 1055.0610 W; a DC link of 0 V or a modulation index past 1.2 is refused. */
static void prepared_once_then_each_dc_link_by_hand(void)
{
    inv_prepared q;
    CHECK(inv_prepare(&igbt, 300, 0.85, 0, &q, NULL) == EV_OK);
    const double m[] = {0.9, 0.6, 1.2}, v[] = {400, 320, 280};
    const double want[] = {1241.2228615995796, 1121.8072805498366, 1055.0609519128832};
    for (int k = 0; k < 3; k++) {
        double loss;
        CHECK(inv_prepared_loss(&q, m[k], v[k], &loss, NULL) == EV_OK);
        CHECK_NEAR_REL(loss, want[k], 1e-12);
    }
    double loss;
    CHECK(inv_prepared_loss(&q, 0.9, 0.0, &loss, NULL) == EV_ERANGE);
    CHECK(inv_prepared_loss(&q, 1.25, 400, &loss, NULL) == EV_ERANGE);
    CHECK(inv_prepare(&igbt, -1, 0.85, 0, &q, NULL) == EV_ERANGE);
    CHECK(inv_prepare(&igbt, 300, 1.5, 0, &q, NULL) == EV_ERANGE);
}

/* inv_factors_of's quotients are those inv_prepare divided out at each point before: the
 * switching loss per ampere and volt, 10 kHz x 48 mJ / (pi 450 A 400 V) = 8.4883e-4 W/(A V),
 * and 1 / 0.95 - 1 for a constant efficiency of 95 %; the prepared terms are the same to the
 * bit at many currents, both ways. */
static void the_quotients_give_the_prepared_terms_to_the_bit(void)
{
    const inv_factors f = inv_factors_of(&igbt);
    CHECK_NEAR_REL(f.sw_per_a_v, 10000 * 0.048 / (EV_PI * 450 * 400), 1e-15);
    inv_params k = igbt;
    k.model = INV_CONSTANT;
    k.efficiency = 0.95;
    const inv_factors fk = inv_factors_of(&k);
    CHECK_NEAR_REL(fk.loss_per_w_motoring, 1 / 0.95 - 1, 1e-15);
    int differ = 0;
    for (int j = 0; j <= 400; j++) {
        const double i = 1.3 * j, ac = 250.0 * (j - 200);
        inv_prepared a, c;
        CHECK(inv_prepare_by(&igbt, &f, i, 0.85, ac, &a, NULL) == EV_OK);
        CHECK(inv_prepare_by(&k, &fk, i, 0.85, ac, &c, NULL) == EV_OK);
        const double k_v = igbt.switching_frequency_hz * (igbt.e_on_off_j + igbt.e_rr_j) /
                           (EV_PI * igbt.i_ref_a * igbt.v_ref_v) * i;
        const double fixed = k.standby_w + (ac >= 0.0 ? fabs(ac) * (1.0 / k.efficiency - 1.0)
                                                      : fabs(ac) * (1.0 - k.efficiency));
        differ += a.k_v != k_v || c.fixed_w != fixed;
    }
    CHECK(differ == 0);
}

static void generating_moves_conduction_to_the_diodes(void)
{
    const inv_point pt = {300, 0.9, -0.85, 400, 0};
    double loss;
    CHECK(inv_loss_eval(&igbt, &pt, &loss, NULL) == EV_OK);
    /* P_T = 19.1920 W, P_D = 83.6348 W by the same formulas with m cos(phi) = -0.765 */
    CHECK_NEAR_REL(loss, 6 * (19.191974454136886 + 83.63475414514613 + 101.85916357881302) + 30,
                   1e-12);
}

static void switching_loss_scales_with_dc_voltage(void)
{
    const inv_point a = {300, 0.9, 0.85, 400, 0}, b = {300, 0.9, 0.85, 800, 0};
    double la, lb;
    inv_loss_eval(&igbt, &a, &la, NULL);
    inv_loss_eval(&igbt, &b, &lb, NULL);
    CHECK_NEAR_REL(lb - la, 6 * 101.85916357881302, 1e-12);
}

static void sic_conduction_is_r_i_squared_over_four_per_position(void)
{
    const inv_params sic = {INV_SIC, 0.0, 0.003, 0.0, 0.003, 0.0, 0.0, 800, 400, 10000, 0, 0};
    const inv_point pt = {300, 0.9, 0.85, 800, 0};
    double loss;
    CHECK(inv_loss_eval(&sic, &pt, &loss, NULL) == EV_OK);
    /* r I^2 (1/8 + x) + r I^2 (1/8 - x) = r I^2 / 4 per position, whatever m and cos(phi) */
    CHECK_NEAR_REL(loss, 6 * 0.003 * 300.0 * 300.0 / 4.0, 1e-12); /* 405 W */
}

static void constant_and_ideal_models(void)
{
    const inv_params c = {INV_CONSTANT, 0, 0, 0, 0, 0, 0, 0, 0, 0, 5.0, 0.97};
    const inv_params ideal = {INV_IDEAL, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    inv_point pt = {100, 0.5, 0.9, 400, 10000};
    double loss;
    CHECK(inv_loss_eval(&c, &pt, &loss, NULL) == EV_OK);
    CHECK_NEAR_REL(loss, 10000 * (1 / 0.97 - 1) + 5.0, 1e-12);
    pt.ac_power_w = -10000;
    CHECK(inv_loss_eval(&c, &pt, &loss, NULL) == EV_OK);
    CHECK_NEAR_REL(loss, 10000 * 0.03 + 5.0, 1e-12);
    CHECK(inv_loss_eval(&ideal, &pt, &loss, NULL) == EV_OK && loss == 0.0);
}

static void bad_points_and_parameters_are_refused(void)
{
    double loss = -1;
    const inv_point neg = {-1, 0.5, 0.9, 400, 0}, pf = {10, 0.5, 1.5, 400, 0};
    CHECK(inv_loss_eval(&igbt, &neg, &loss, NULL) == EV_ERANGE && loss == -1);
    CHECK(inv_loss_eval(&igbt, &pf, &loss, NULL) == EV_ERANGE);
    inv_params b = igbt;
    b.r_ce_ohm = -0.1;
    CHECK(inv_params_validate(&b, NULL) == EV_EINVAL);
    b = igbt;
    b.i_ref_a = 0;
    CHECK(inv_params_validate(&b, NULL) == EV_EINVAL);
    CHECK(inv_params_validate(&igbt, NULL) == EV_OK);
}

int main(void)
{
    igbt_motoring_point_by_hand();
    prepared_once_then_each_dc_link_by_hand();
    the_quotients_give_the_prepared_terms_to_the_bit();
    generating_moves_conduction_to_the_diodes();
    switching_loss_scales_with_dc_voltage();
    sic_conduction_is_r_i_squared_over_four_per_position();
    constant_and_ideal_models();
    bad_points_and_parameters_are_refused();
    return CHECK_DONE();
}
