/*
 * test_perf.c - performance figures (MODEL.md 1, thesis 3.1.3) against closed forms and
 * against an independent explicit time integration (RK4 at 0.1 ms) of the same physics
 * written out here from the equations, not from the code under test.
 */
#include "check.h"
#include "veh.h"

static const double G = 9.80665;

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
                        .inertia_rear_kg_m2 = 7.06,
                        .adhesion = 0.9};
}

/* Rear-wheel drive: two 300 N m / 100 kW motors, ratio 9: adhesion-limited off the line. */
static const veh_simple_drive rwd = {2, 300.0, 100000.0, 1675.5160819145563, 9.0, 1.0, 0.36};

static double road_n(const veh_params *p, double v)
{
    const double roll = v > 0.0 ? p->rolling_f0 * p->mass_kg * G : 0.0;
    return roll + 0.5 * p->air_density_kg_m3 * p->drag_coefficient * p->frontal_area_m2 * v * v;
}

/* Wheel torque of the rear drive from its ratings, written out again. */
static double rwd_torque(double v)
{
    const double w = v * 9.0 / 0.36;
    if (w >= 1675.5160819145563)
        return 0.0;
    return 2.0 * 9.0 * fmin(300.0, 100000.0 / w);
}

/* a(v) for rear drive: the smaller of the drive-limited and grip-limited solutions of
 * m a + F_road = F_rear - J_f a / r^2 with F_rear = T/r - J_r a/r^2 or mu W_r(a). */
static double rwd_accel(const veh_params *p, double v)
{
    const double r2 = p->wheel_radius_m * p->wheel_radius_m, m = p->mass_kg;
    const double L = p->wheelbase_m, mu = p->adhesion;
    const double a_drive = (rwd_torque(v) / p->wheel_radius_m - road_n(p, v)) /
                           (m + (p->inertia_front_kg_m2 + p->inertia_rear_kg_m2) / r2);
    const double a_grip = (mu * m * G * p->cg_to_front_m / L - road_n(p, v)) /
                          (m + p->inertia_front_kg_m2 / r2 - mu * m * p->cg_height_m / L);
    return fmin(a_drive, a_grip);
}

/* True when the grip limit, not the drive, sets the acceleration at v. */
static bool rwd_grip_limited(const veh_params *p, double v)
{
    const double r2 = p->wheel_radius_m * p->wheel_radius_m, m = p->mass_kg;
    const double a_drive = (rwd_torque(v) / p->wheel_radius_m - road_n(p, v)) /
                           (m + (p->inertia_front_kg_m2 + p->inertia_rear_kg_m2) / r2);
    return rwd_accel(p, v) < a_drive;
}

/* RK4 in time from v0 until v1, linear interpolation of the crossing; returns t and x, and
 * the time spent on the grip limit. */
static void integrate(const veh_params *p, double v0, double v1, double *t_out, double *x_out,
                      double *t_grip_out)
{
    const double dt = 1e-4;
    double t = 0.0, v = v0, x = 0.0, t_grip = 0.0;
    while (v < v1) {
        t_grip += rwd_grip_limited(p, v) ? dt : 0.0;
        const double k1 = rwd_accel(p, v), k2 = rwd_accel(p, v + 0.5 * dt * k1);
        const double k3 = rwd_accel(p, v + 0.5 * dt * k2), k4 = rwd_accel(p, v + dt * k3);
        const double dv = dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
        const double dx =
            dt / 6.0 * (v + 2 * (v + 0.5 * dt * k1) + 2 * (v + 0.5 * dt * k2) + v + dt * k3);
        if (v + dv >= v1) {
            const double u = (v1 - v) / dv;
            t += u * dt;
            x += u * dx;
            break;
        }
        v += dv;
        x += dx;
        t += dt;
    }
    *t_out = t;
    *x_out = x;
    *t_grip_out = t_grip;
}

static veh_envelope rear_only(const veh_simple_drive *d)
{
    return (veh_envelope){NULL, NULL, veh_simple_drive_torque_nm, d,
                          veh_simple_drive_speed_max_m_s(d)};
}

static void zero_to_100_matches_an_independent_time_integration_eq_3_18(void)
{
    const veh_params p = suv();
    const veh_envelope env = rear_only(&rwd);
    veh_accel_run run;
    CHECK(veh_accel_time(&p, &env, 0.0, 100.0 / 3.6, &run, NULL) == EV_OK);
    double t, x, t_grip;
    integrate(&p, 0.0, 100.0 / 3.6, &t, &x, &t_grip);
    CHECK(run.reached);
    CHECK_NEAR_REL(run.time_s, t, 2e-5);
    CHECK_NEAR_REL(run.distance_m, x, 2e-5);
    CHECK(t_grip > 0.1 * t);
    CHECK(run.limit == (t_grip > 0.5 * t ? VEH_LIMIT_ADHESION : VEH_LIMIT_DRIVETRAIN));
}

static void eighty_to_120_matches_the_time_integration(void)
{
    const veh_params p = suv();
    const veh_envelope env = rear_only(&rwd);
    veh_accel_run run;
    CHECK(veh_accel_time(&p, &env, 80.0 / 3.6, 120.0 / 3.6, &run, NULL) == EV_OK);
    double t, x, t_grip;
    integrate(&p, 80.0 / 3.6, 120.0 / 3.6, &t, &x, &t_grip);
    CHECK_NEAR_REL(run.time_s, t, 2e-5);
    CHECK_NEAR_REL(run.distance_m, x, 2e-5);
    CHECK(t_grip == 0.0);
    CHECK(run.limit == VEH_LIMIT_DRIVETRAIN);
}

static void unreachable_speed_is_reported_not_computed(void)
{
    const veh_params p = suv();
    const veh_simple_drive slow = {2, 300.0, 100000.0, 300.0, 9.0, 1.0, 0.36}; /* 43 km/h */
    const veh_envelope env = rear_only(&slow);
    veh_accel_run run;
    CHECK(veh_accel_time(&p, &env, 0.0, 100.0 / 3.6, &run, NULL) == EV_OK);
    CHECK(!run.reached);
    CHECK(run.limit == VEH_LIMIT_UNREACHABLE);
}

static void top_speed_power_limited_solves_p_equals_v_times_road_load(void)
{
    const veh_params p = suv();
    const veh_simple_drive d = {2, 300.0, 50000.0, 1675.5160819145563, 9.0, 1.0, 0.36};
    const veh_envelope env = rear_only(&d);
    double v, lo = 1.0, hi = 100.0;
    for (int i = 0; i < 200; i++) { /* 100 kW = v (f m g + 1/2 rho Cd A v^2) */
        const double m = 0.5 * (lo + hi);
        *(m * road_n(&p, m) < 100000.0 ? &lo : &hi) = m;
    }
    veh_limit lim;
    CHECK(veh_top_speed(&p, &env, &v, &lim, NULL) == EV_OK);
    CHECK_NEAR_REL(v, lo, 1e-9);
    CHECK(lim == VEH_LIMIT_ROAD_LOAD);
}

static void top_speed_motor_limited_is_w_max_r_over_i_eq_3_15(void)
{
    const veh_params p = suv();
    const veh_simple_drive d = {2, 300.0, 300000.0, 1000.0, 9.0, 1.0, 0.36};
    const veh_envelope env = rear_only(&d);
    double v;
    veh_limit lim;
    CHECK(veh_top_speed(&p, &env, &v, &lim, NULL) == EV_OK);
    CHECK_NEAR_REL(v, 1000.0 * 0.36 / 9.0, 1e-12); /* 40 m/s */
    CHECK(lim == VEH_LIMIT_MOTOR_SPEED);
}

static void gradeability_torque_limited_solves_eq_3_16_exactly(void)
{
    const veh_params p = suv();
    const veh_simple_drive fwd = {2, 100.0, 80000.0, 1675.5, 9.0, 1.0, 0.36};
    const veh_envelope env = {veh_simple_drive_torque_nm, &fwd, NULL, NULL,
                              veh_simple_drive_speed_max_m_s(&fwd)};
    /* 1800 N m / 0.36 m = 5000 N = m g (f cos a + sin a) + F_aero(10 m/s) */
    const double c = 5000.0 - 0.5 * 1.2 * 0.35 * 2.55 * 100.0;
    const double f = 0.010, mg = 2250 * G;
    const double want = asin(c / (mg * sqrt(1 + f * f))) - atan(f);
    double grade;
    veh_limit lim;
    CHECK(veh_gradeability(&p, &env, 10.0, &grade, &lim, NULL) == EV_OK);
    CHECK_NEAR_REL(grade, want, 1e-9);
    CHECK(lim == VEH_LIMIT_DRIVETRAIN);
}

static void start_grade_adhesion_limited_rear_drive(void)
{
    const veh_params p = suv();
    const veh_envelope env = rear_only(&rwd);
    /* mu m g (a cos + h sin) / L = m g (f cos + sin)  =>  tan = (mu a / L - f) / (1 - mu h / L) */
    const double mu = 0.9, L = 2.66;
    const double want = atan((mu * 1.30 / L - 0.010) / (1.0 - mu * 0.60 / L));
    double grade;
    veh_limit lim;
    CHECK(veh_gradeability(&p, &env, 0.0, &grade, &lim, NULL) == EV_OK);
    CHECK_NEAR_REL(grade, want, 1e-9);
    CHECK(lim == VEH_LIMIT_ADHESION);
}

static void no_grade_above_top_speed(void)
{
    const veh_params p = suv();
    const veh_envelope env = rear_only(&rwd);
    double grade;
    veh_limit lim;
    CHECK(veh_gradeability(&p, &env, 80.0, &grade, &lim, NULL) == EV_OK);
    CHECK(grade == 0.0);
    CHECK(lim == VEH_LIMIT_ROAD_LOAD);
}

static void braking_without_road_load_is_v_squared_over_2_mu_g(void)
{
    veh_params p = suv();
    p.rolling_f0 = 0.0;
    p.drag_coefficient = 0.0;
    double d;
    CHECK(veh_braking_distance(&p, 100.0 / 3.6, &d, NULL) == EV_OK);
    CHECK_NEAR_REL(d, (100.0 / 3.6) * (100.0 / 3.6) / (2 * 0.9 * G), 1e-9); /* 43.70 m */
}

static void braking_with_aero_has_a_logarithmic_closed_form(void)
{
    veh_params p = suv();
    p.rolling_f0 = 0.0;
    const double k = 0.5 * 1.2 * 0.35 * 2.55 / 2250, v0 = 100.0 / 3.6;
    double d;
    CHECK(veh_braking_distance(&p, v0, &d, NULL) == EV_OK);
    CHECK_NEAR_REL(d, log(1.0 + k * v0 * v0 / (0.9 * G)) / (2.0 * k), 1e-9);
}

static void accel_without_adhesion_limit_is_force_over_effective_mass(void)
{
    veh_params p = suv();
    p.adhesion = 1.5;
    const veh_simple_drive d = {2, 100.0, 80000.0, 1675.5, 9.0, 1.0, 0.36};
    const veh_envelope env = rear_only(&d);
    bool adh = true;
    const double a = veh_accel_max_m_s2(&p, &env, 10.0, 0.0, &adh);
    CHECK(!adh);
    CHECK_NEAR_REL(a, (5000.0 - road_n(&p, 10.0)) / veh_mass_eff_kg(&p), 1e-12);
}

int main(void)
{
    zero_to_100_matches_an_independent_time_integration_eq_3_18();
    eighty_to_120_matches_the_time_integration();
    unreachable_speed_is_reported_not_computed();
    top_speed_power_limited_solves_p_equals_v_times_road_load();
    top_speed_motor_limited_is_w_max_r_over_i_eq_3_15();
    gradeability_torque_limited_solves_eq_3_16_exactly();
    start_grade_adhesion_limited_rear_drive();
    no_grade_above_top_speed();
    braking_without_road_load_is_v_squared_over_2_mu_g();
    braking_with_aero_has_a_logarithmic_closed_form();
    accel_without_adhesion_limit_is_force_over_effective_mass();
    return CHECK_DONE();
}
