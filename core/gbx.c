/*
 * gbx.c - single-speed gearbox loss (MODEL.md 2.3), direction aware.
 * Units: SI. Thread-safety: pure.
 */
#include "gbx.h"

#include <math.h>

ev_status gbx_params_validate(const gbx_params *p, ev_err *err)
{
    if (!(isfinite(p->ratio) && p->ratio > 0.0 && p->ratio <= 40.0))
        return ev_err_set(err, EV_EINVAL, "ratio", "ratio %g outside (0, 40]", p->ratio);
    if (!(p->mesh_efficiency > 0.0 && p->mesh_efficiency <= 1.0))
        return ev_err_set(err, EV_EINVAL, "mesh_efficiency", "mesh_efficiency %g outside (0, 1]",
                          p->mesh_efficiency);
    if (!(p->spin_c0_nm >= 0.0 && p->spin_c1_nm_s_rad >= 0.0 && isfinite(p->spin_c0_nm) &&
          isfinite(p->spin_c1_nm_s_rad)))
        return ev_err_set(err, EV_EINVAL, "spin_c0_nm",
                          "spin loss coefficients %g, %g must be "
                          ">= 0",
                          p->spin_c0_nm, p->spin_c1_nm_s_rad);
    if (!(p->inertia_kg_m2 >= 0.0 && isfinite(p->inertia_kg_m2)))
        return ev_err_set(err, EV_EINVAL, "inertia_kg_m2", "inertia_kg_m2 %g must be >= 0",
                          p->inertia_kg_m2);
    return EV_OK;
}

static double spin_torque(const gbx_params *p, double speed_in_rad_s)
{
    return speed_in_rad_s > 0.0 ? p->spin_c0_nm + p->spin_c1_nm_s_rad * speed_in_rad_s : 0.0;
}

gbx_factors gbx_factors_of(const gbx_params *p)
{
    return (gbx_factors){(1.0 / p->mesh_efficiency) / p->ratio, p->mesh_efficiency / p->ratio};
}

void gbx_input_torque_by(const gbx_params *p, const gbx_factors *f, double torque_out_nm,
                         double speed_out_rad_s, double *torque_in_nm_out, double *loss_w_out)
{
    const double w_in = p->ratio * speed_out_rad_s;
    const double per_out = torque_out_nm >= 0.0 ? f->motoring : f->generating;
    const double t_in = torque_out_nm * per_out + spin_torque(p, w_in);
    *torque_in_nm_out = t_in;
    *loss_w_out = t_in * w_in - torque_out_nm * speed_out_rad_s;
}

void gbx_input_torque(const gbx_params *p, double torque_out_nm, double speed_out_rad_s,
                      double *torque_in_nm_out, double *loss_w_out)
{
    const gbx_factors f = gbx_factors_of(p);
    gbx_input_torque_by(p, &f, torque_out_nm, speed_out_rad_s, torque_in_nm_out, loss_w_out);
}

double gbx_spin_loss_w(const gbx_params *p, double speed_out_rad_s)
{
    const double w_in = p->ratio * speed_out_rad_s;
    return spin_torque(p, w_in) * w_in;
}
