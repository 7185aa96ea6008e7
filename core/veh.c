/*
 * veh.c - road load, mass factor, normal loads with load transfer (MODEL.md 1).
 * Units: SI. Thread-safety: pure.
 */
#include "veh.h"

#include "ev_num.h"

#include <math.h>

#define CHECK_RANGE(field, value, lo, hi)                                                          \
    do {                                                                                           \
        if (!(isfinite(value) && (value) >= (lo) && (value) <= (hi)))                              \
            return ev_err_set(err, EV_EINVAL, #field, #field " %g outside [%g, %g]",               \
                              (double)(value), (double)(lo), (double)(hi));                        \
    } while (0)

ev_status veh_params_validate(const veh_params *p, ev_err *err)
{
    CHECK_RANGE(mass_kg, p->mass_kg, 50.0, 100000.0);
    CHECK_RANGE(wheel_radius_m, p->wheel_radius_m, 0.1, 2.0);
    CHECK_RANGE(wheelbase_m, p->wheelbase_m, 0.5, 20.0);
    CHECK_RANGE(cg_to_front_m, p->cg_to_front_m, 0.0, p->wheelbase_m);
    CHECK_RANGE(cg_height_m, p->cg_height_m, 0.0, 5.0);
    CHECK_RANGE(track_m, p->track_m, 0.3, 5.0);
    CHECK_RANGE(drag_coefficient, p->drag_coefficient, 0.0, 3.0);
    CHECK_RANGE(frontal_area_m2, p->frontal_area_m2, 0.0, 30.0);
    CHECK_RANGE(rolling_f0, p->rolling_f0, 0.0, 0.1);
    CHECK_RANGE(rolling_f2_s2_m2, p->rolling_f2_s2_m2, 0.0, 1e-3);
    CHECK_RANGE(coast_a_n, p->coast_a_n, 0.0, 20000.0);
    CHECK_RANGE(coast_b_n_s_m, p->coast_b_n_s_m, -100.0, 1000.0);
    CHECK_RANGE(coast_c_n_s2_m2, p->coast_c_n_s2_m2, 0.0, 50.0);
    CHECK_RANGE(air_density_kg_m3, p->air_density_kg_m3, 0.5, 2.0);
    CHECK_RANGE(wind_speed_m_s, p->wind_speed_m_s, -60.0, 60.0);
    CHECK_RANGE(inertia_front_kg_m2, p->inertia_front_kg_m2, 0.0, 1000.0);
    CHECK_RANGE(inertia_rear_kg_m2, p->inertia_rear_kg_m2, 0.0, 1000.0);
    CHECK_RANGE(adhesion, p->adhesion, 0.05, 2.0);
    if (p->adhesion * p->cg_height_m >= p->wheelbase_m)
        return ev_err_set(err, EV_EINVAL, "cg_height_m",
                          "cg_height_m %g m times adhesion %g reaches wheelbase_m %g m: the "
                          "vehicle would tip over before the tyres slip",
                          p->cg_height_m, p->adhesion, p->wheelbase_m);
    return EV_OK;
}

void veh_road_load_eval(const veh_params *p, double speed_m_s, double grade_rad, veh_road_load *out)
{
    const double v = speed_m_s;
    const double v_air = v - p->wind_speed_m_s;
    const double moving = v > 0.0 ? 1.0 : 0.0;
    const double cos_a = grade_rad == 0.0 ? 1.0 : cos(grade_rad); /* the usual level road */
    if (p->road_model == VEH_ROAD_COASTDOWN) {
        out->roll_n = moving * (p->coast_a_n + p->coast_b_n_s_m * v) * cos_a;
        out->aero_n = p->coast_c_n_s2_m2 * v_air * fabs(v_air);
    } else {
        const double f_r = p->rolling_f0 + p->rolling_f2_s2_m2 * v * v;
        out->roll_n = moving * f_r * p->mass_kg * EV_G_M_S2 * cos_a;
        out->aero_n = 0.5 * p->air_density_kg_m3 * p->drag_coefficient * p->frontal_area_m2 *
                      v_air * fabs(v_air);
    }
    out->grade_n = grade_rad == 0.0 ? 0.0 : p->mass_kg * EV_G_M_S2 * sin(grade_rad);
}

double veh_road_load_total_n(const veh_road_load *rl)
{
    return rl->roll_n + rl->aero_n + rl->grade_n;
}

double veh_mass_eff_kg(const veh_params *p)
{
    const double r = p->wheel_radius_m;
    return p->mass_kg + (p->inertia_front_kg_m2 + p->inertia_rear_kg_m2) / (r * r);
}

void veh_normal_loads(const veh_params *p, double accel_m_s2, double grade_rad, double *front_n_out,
                      double *rear_n_out)
{
    const double mg = p->mass_kg * EV_G_M_S2;
    const double b = p->wheelbase_m - p->cg_to_front_m;
    const double c = grade_rad == 0.0 ? 1.0 : cos(grade_rad),
                 sn = grade_rad == 0.0 ? 0.0 : sin(grade_rad);
    const double w_total = mg * c;
    /* the divisors folded into factors known before the acceleration is */
    double w_f =
        (b * c - p->cg_height_m * (accel_m_s2 * (1.0 / EV_G_M_S2) + sn)) * (mg / p->wheelbase_m);
    w_f = ev_fmin(ev_fmax(w_f, 0.0), w_total);
    *front_n_out = w_f;
    *rear_n_out = w_total - w_f;
}

double veh_simple_drive_torque_nm(const void *ctx, double speed_m_s)
{
    const veh_simple_drive *d = ctx;
    const double w = fabs(speed_m_s) * d->gear_ratio / d->wheel_radius_m;
    if (w >= d->max_speed_rad_s)
        return 0.0;
    double t = d->peak_torque_nm;
    if (w * t > d->peak_power_w)
        t = d->peak_power_w / w;
    return d->n_motors * d->mesh_efficiency * d->gear_ratio * t;
}

double veh_simple_drive_speed_max_m_s(const veh_simple_drive *d)
{
    return d->max_speed_rad_s * d->wheel_radius_m / d->gear_ratio;
}
