/*
 * test_veh.c - road load, mass factor and load transfer (MODEL.md 1) against values worked
 * out by hand from the equations, written out term by term.
 */
#include "check.h"
#include "veh.h"

static veh_params suv(void)
{
    return (veh_params){.mass_kg = 2250,
                        .wheel_radius_m = 0.36,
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

static void rolling_resistance_is_f_m_g_and_zero_at_standstill(void)
{
    const veh_params p = suv();
    veh_road_load rl;
    veh_road_load_eval(&p, 20.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.roll_n, 0.010 * 2250 * 9.80665, 1e-12); /* 220.649625 N */
    CHECK_NEAR_REL(rl.roll_n, 220.649625, 1e-12);
    veh_road_load_eval(&p, 0.0, 0.0, &rl);
    CHECK(rl.roll_n == 0.0);
    CHECK(rl.aero_n == 0.0);
}

static void aero_drag_is_half_rho_cd_a_v_squared_with_wind(void)
{
    veh_params p = suv();
    veh_road_load rl;
    veh_road_load_eval(&p, 20.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.aero_n, 214.2, 1e-12); /* 0.5 * 1.2 * 0.35 * 2.55 * 400 */
    p.wind_speed_m_s = 5.0;                  /* tail wind: air speed 15 m/s */
    veh_road_load_eval(&p, 20.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.aero_n, 120.4875, 1e-12);
    p.wind_speed_m_s = -5.0; /* head wind: 25 m/s */
    veh_road_load_eval(&p, 20.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.aero_n, 334.6875, 1e-12);
    p.wind_speed_m_s = 30.0; /* tail wind faster than the car pushes it */
    veh_road_load_eval(&p, 20.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.aero_n, -0.5 * 1.2 * 0.35 * 2.55 * 100.0, 1e-12);
}

static void rolling_speed_term_adds_f2_v_squared(void)
{
    veh_params p = suv();
    p.rolling_f2_s2_m2 = 1e-5;
    veh_road_load rl;
    veh_road_load_eval(&p, 30.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.roll_n, 0.019 * 2250 * 9.80665, 1e-12);
}

static void grade_ten_percent_uses_sin_and_cos_of_atan(void)
{
    const veh_params p = suv();
    veh_road_load rl;
    const double alpha = ev_grade_pct_to_rad(10.0);
    veh_road_load_eval(&p, 20.0, alpha, &rl);
    const double s = 0.1 / sqrt(1.01), c = 1.0 / sqrt(1.01); /* tan = 0.1 */
    CHECK_NEAR_REL(rl.grade_n, 2250 * 9.80665 * s, 1e-12);
    CHECK_NEAR_REL(rl.roll_n, 0.010 * 2250 * 9.80665 * c, 1e-12);
    CHECK_NEAR_REL(rl.aero_n, 214.2, 1e-12);
    CHECK_NEAR_REL(veh_road_load_total_n(&rl), 2250 * 9.80665 * (s + 0.01 * c) + 214.2, 1e-12);
    CHECK_NEAR_REL(ev_grade_rad_to_pct(alpha), 10.0, 1e-12);
}

static void coast_down_coefficients_give_a_plus_b_v_and_c_v_squared(void)
{
    veh_params p = suv();
    p.road_model = VEH_ROAD_COASTDOWN;
    p.coast_a_n = 156.0;
    p.coast_b_n_s_m = 0.86;
    p.coast_c_n_s2_m2 = 0.329;
    veh_road_load rl;
    veh_road_load_eval(&p, 30.0, 0.0, &rl);
    CHECK_NEAR_REL(rl.roll_n, 181.8, 1e-12);
    CHECK_NEAR_REL(rl.aero_n, 296.1, 1e-12);
    CHECK(rl.grade_n == 0.0);
    /* On a grade the A + B V part scales with cos(alpha) and m g sin(alpha) adds. */
    veh_road_load_eval(&p, 30.0, ev_grade_pct_to_rad(10.0), &rl);
    CHECK_NEAR_REL(rl.roll_n, 181.8 / sqrt(1.01), 1e-12);
    CHECK_NEAR_REL(rl.grade_n, 2250 * 9.80665 * 0.1 / sqrt(1.01), 1e-12);
}

static void effective_mass_adds_inertia_over_radius_squared(void)
{
    const veh_params p = suv();
    CHECK_NEAR_REL(veh_mass_eff_kg(&p), 2250 + 4.4 / (0.36 * 0.36), 1e-12); /* 2283.95 kg */
}

static void static_loads_split_by_cg_position(void)
{
    const veh_params p = suv();
    double wf, wr;
    veh_normal_loads(&p, 0.0, 0.0, &wf, &wr);
    const double mg = 2250 * 9.80665;
    CHECK_NEAR_REL(wf, mg * 1.36 / 2.66, 1e-12); /* 11281.33 N */
    CHECK_NEAR_REL(wr, mg * 1.30 / 2.66, 1e-12);
}

static void acceleration_moves_load_to_the_rear_eq_3_12(void)
{
    const veh_params p = suv();
    const double mg = 2250 * 9.80665;
    double wf, wr;
    veh_normal_loads(&p, 3.0, 0.0, &wf, &wr);
    /* W_f = m g (b - h a / g) / L: 3 m/s^2 moves m a h / L = 1522.56 N to the rear. */
    CHECK_NEAR_REL(wf, mg * 1.36 / 2.66 - 2250 * 3.0 * 0.6 / 2.66, 1e-12);
    CHECK_NEAR_REL(wr, mg * 1.30 / 2.66 + 2250 * 3.0 * 0.6 / 2.66, 1e-12);
}

static void braking_moves_load_to_the_front_eq_3_20(void)
{
    const veh_params p = suv();
    const double mg = 2250 * 9.80665;
    double wf, wr;
    veh_normal_loads(&p, -7.0, 0.0, &wf, &wr);
    CHECK_NEAR_REL(wf, mg * 1.36 / 2.66 + 2250 * 7.0 * 0.6 / 2.66, 1e-12);
    CHECK_NEAR_REL(wf + wr, mg, 1e-12);
}

static void grade_loads_follow_cos_and_sin(void)
{
    const veh_params p = suv();
    const double mg = 2250 * 9.80665, s = 0.3 / sqrt(1.09), c = 1.0 / sqrt(1.09);
    double wf, wr;
    veh_normal_loads(&p, 0.0, ev_grade_pct_to_rad(30.0), &wf, &wr);
    CHECK_NEAR_REL(wf, mg * (1.36 * c - 0.6 * s) / 2.66, 1e-12);
    CHECK_NEAR_REL(wr, mg * c - wf, 1e-12);
}

static void loads_are_clamped_when_a_wheel_would_lift(void)
{
    const veh_params p = suv();
    double wf, wr;
    veh_normal_loads(&p, 50.0, 0.0, &wf, &wr);
    CHECK(wf == 0.0);
    CHECK_NEAR_REL(wr, 2250 * 9.80665, 1e-12);
}

static void validation_refuses_absurd_values(void)
{
    veh_params p = suv();
    CHECK(veh_params_validate(&p, NULL) == EV_OK);
    ev_err e;
    p.mass_kg = 0.0;
    CHECK(veh_params_validate(&p, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "mass_kg") == 0);
    p = suv();
    p.wheel_radius_m = 50.0;
    CHECK(veh_params_validate(&p, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "wheel_radius_m") == 0);
    p = suv();
    p.adhesion = NAN;
    CHECK(veh_params_validate(&p, &e) == EV_EINVAL);
    p = suv();
    p.cg_height_m = 3.0; /* mu h >= L: it would tip before it slips */
    CHECK(veh_params_validate(&p, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "cg_height_m") == 0);
}

int main(void)
{
    rolling_resistance_is_f_m_g_and_zero_at_standstill();
    aero_drag_is_half_rho_cd_a_v_squared_with_wind();
    rolling_speed_term_adds_f2_v_squared();
    grade_ten_percent_uses_sin_and_cos_of_atan();
    coast_down_coefficients_give_a_plus_b_v_and_c_v_squared();
    effective_mass_adds_inertia_over_radius_squared();
    static_loads_split_by_cg_position();
    acceleration_moves_load_to_the_rear_eq_3_12();
    braking_moves_load_to_the_front_eq_3_20();
    grade_loads_follow_cos_and_sin();
    loads_are_clamped_when_a_wheel_would_lift();
    validation_refuses_absurd_values();
    return CHECK_DONE();
}
