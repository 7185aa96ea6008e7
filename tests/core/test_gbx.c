/*
 * test_gbx.c - gearbox loss (MODEL.md 2.3) against hand values.
 */
#include "check.h"
#include "gbx.h"

static const gbx_params g = {10.0, 0.98, 0.04, 3.5e-5, false, 0.005};

static void motoring_loss_is_mesh_share_plus_spin(void)
{
    double t_in, loss;
    gbx_input_torque(&g, 200.0, 50.0, &t_in, &loss);                        /* w_in = 500 rad/s */
    CHECK_NEAR_REL(t_in, 200.0 / (10 * 0.98) + 0.04 + 3.5e-5 * 500, 1e-14); /* 20.46566 N m */
    CHECK_NEAR_REL(loss, (1 / 0.98 - 1) * 200 * 50 + (0.04 + 0.0175) * 500, 1e-12); /* 232.83 W */
}

static void generating_loss_takes_the_mesh_share_from_the_wheel_side(void)
{
    double t_in, loss;
    gbx_input_torque(&g, -200.0, 50.0, &t_in, &loss);
    CHECK_NEAR_REL(t_in, -0.98 * 20.0 + 0.0575, 1e-14);
    CHECK_NEAR_REL(loss, 0.02 * 200 * 50 + 0.0575 * 500, 1e-12); /* 228.75 W */
}

static void zero_torque_costs_the_spin_loss_on_either_side(void)
{
    double t_a, l_a, t_b, l_b;
    gbx_input_torque(&g, 1e-9, 50.0, &t_a, &l_a);
    gbx_input_torque(&g, -1e-9, 50.0, &t_b, &l_b);
    CHECK_NEAR_ABS(l_a, 28.75, 1e-6);
    CHECK_NEAR_ABS(l_b, 28.75, 1e-6);
    CHECK_NEAR_REL(gbx_spin_loss_w(&g, 50.0), 28.75, 1e-12);
    /* MODEL.md: about 80 W at 10 000 rpm input with the default coefficients */
    const double w_in = 10000 * 2 * EV_PI / 60;
    CHECK_NEAR_REL(gbx_spin_loss_w(&g, w_in / 10.0), (0.04 + 3.5e-5 * w_in) * w_in, 1e-12);
    CHECK(fabs(gbx_spin_loss_w(&g, w_in / 10.0) - 80.0) < 1.0);
    CHECK(gbx_spin_loss_w(&g, 0.0) == 0.0);
}

/* gbx_factors_of's quotients are those gbx_input_torque divided out before (the mesh's share
 * over the ratio, 1 / (i eta) and eta / i): the input torque is the same to the bit, for
 * several gearboxes both ways. */
static void the_quotients_give_the_input_torque_to_the_bit(void)
{
    const double ratios[] = {9.0, 10.5, 10.65, 7.0}, etas[] = {0.97, 0.98, 1.0, 0.955};
    int differ = 0;
    for (int k = 0; k < 4; k++) {
        const gbx_params q = {ratios[k], etas[k], 0.04, 3.5e-5, false, 0.005};
        const gbx_factors f = gbx_factors_of(&q);
        CHECK_NEAR_REL(f.motoring, 1.0 / (ratios[k] * etas[k]), 1e-15);
        CHECK_NEAR_REL(f.generating, etas[k] / ratios[k], 1e-15);
        for (int j = -200; j <= 200; j++) {
            const double t = 1.37 * j, w = 3.1 * (j + 200);
            double t_in, loss;
            gbx_input_torque_by(&q, &f, t, w, &t_in, &loss);
            const double mesh = t >= 0.0 ? 1.0 / etas[k] : etas[k];
            const double w_in = ratios[k] * w, spin = w_in > 0.0 ? 0.04 + 3.5e-5 * w_in : 0.0;
            const double want = t * (mesh / ratios[k]) + spin;
            differ += t_in != want || loss != want * w_in - t * w;
        }
    }
    CHECK(differ == 0);
}

static void invalid_gearboxes_are_refused(void)
{
    gbx_params b = g;
    ev_err e;
    b.ratio = 0.0;
    CHECK(gbx_params_validate(&b, &e) == EV_EINVAL && !strcmp(e.field, "ratio"));
    b = g;
    b.mesh_efficiency = 1.2;
    CHECK(gbx_params_validate(&b, &e) == EV_EINVAL && !strcmp(e.field, "mesh_efficiency"));
    b = g;
    b.spin_c1_nm_s_rad = -1.0;
    CHECK(gbx_params_validate(&b, &e) == EV_EINVAL);
    CHECK(gbx_params_validate(&g, &e) == EV_OK);
}

int main(void)
{
    motoring_loss_is_mesh_share_plus_spin();
    generating_loss_takes_the_mesh_share_from_the_wheel_side();
    zero_torque_costs_the_spin_loss_on_either_side();
    the_quotients_give_the_input_torque_to_the_bit();
    invalid_gearboxes_are_refused();
    return CHECK_DONE();
}
