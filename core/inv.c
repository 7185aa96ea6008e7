/*
 * inv.c - inverter conduction and switching losses (MODEL.md 2.2).
 * Units: SI. Thread-safety: pure.
 */
#include "inv.h"

#include "ev_num.h"

#include <math.h>

ev_status inv_params_validate(const inv_params *p, ev_err *err)
{
    const double v[] = {p->v_ce0_v,    p->r_ce_ohm, p->v_f0_v,   p->r_f_ohm,
                        p->e_on_off_j, p->e_rr_j,   p->standby_w};
    static const char *const names[] = {"v_ce0_v",    "r_ce_ohm", "v_f0_v",   "r_f_ohm",
                                        "e_on_off_j", "e_rr_j",   "standby_w"};
    for (int i = 0; i < 7; i++)
        if (!(isfinite(v[i]) && v[i] >= 0.0))
            return ev_err_set(err, EV_EINVAL, names[i], "%s %g must be >= 0", names[i], v[i]);
    if ((p->model == INV_IGBT || p->model == INV_SIC) &&
        !(p->v_ref_v > 0.0 && p->i_ref_a > 0.0 && p->switching_frequency_hz > 0.0))
        return ev_err_set(err, EV_EINVAL, "v_ref_v",
                          "v_ref_v %g, i_ref_a %g and "
                          "switching_frequency_hz %g must be > 0",
                          p->v_ref_v, p->i_ref_a, p->switching_frequency_hz);
    if (p->model == INV_CONSTANT && !(p->efficiency > 0.0 && p->efficiency <= 1.0))
        return ev_err_set(err, EV_EINVAL, "efficiency", "efficiency %g outside (0, 1]",
                          p->efficiency);
    return EV_OK;
}

inv_factors inv_factors_of(const inv_params *p)
{
    inv_factors f = {0.0, 0.0};
    if (p->model == INV_IGBT || p->model == INV_SIC)
        f.sw_per_a_v = p->switching_frequency_hz * (p->e_on_off_j + p->e_rr_j) /
                       (EV_PI * p->i_ref_a * p->v_ref_v);
    if (p->model == INV_CONSTANT)
        f.loss_per_w_motoring = 1.0 / p->efficiency - 1.0;
    return f;
}

ev_status inv_prepare(const inv_params *p, double current_peak_a, double power_factor,
                      double ac_power_w, inv_prepared *out, ev_err *err)
{
    const inv_factors f = inv_factors_of(p);
    return inv_prepare_by(p, &f, current_peak_a, power_factor, ac_power_w, out, err);
}

ev_status inv_prepare_by(const inv_params *p, const inv_factors *f, double current_peak_a,
                         double power_factor, double ac_power_w, inv_prepared *out, ev_err *err)
{
    if (!(current_peak_a >= 0.0 && isfinite(current_peak_a)))
        return ev_err_set(err, EV_ERANGE, "current_peak_a", "current_peak_a %g must be >= 0",
                          current_peak_a);
    if (!(fabs(power_factor) <= 1.0))
        return ev_err_set(err, EV_ERANGE, "power_factor", "power factor %g out of range",
                          power_factor);
    *out = (inv_prepared){.fixed_w = p->standby_w};
    switch (p->model) {
    case INV_IDEAL:
        out->fixed_w = 0.0;
        return EV_OK;
    case INV_CONSTANT: {
        const double pa = fabs(ac_power_w);
        out->fixed_w +=
            ac_power_w >= 0.0 ? pa * f->loss_per_w_motoring : pa * (1.0 - p->efficiency);
        return EV_OK;
    }
    case INV_IGBT:
    case INV_SIC: {
        /* the constant divisors as reciprocals: P_cond,T = t0 + t1 m and P_cond,D = d0 - d1 m
         * (inv.h) with the power factor in t1 and d1; the switching loss per DC volt */
        const double i = current_peak_a, i2 = i * i;
        const double c0 = 1.0 / (2.0 * EV_PI), c1 = 1.0 / (3.0 * EV_PI);
        out->t0 = p->v_ce0_v * i * c0 + p->r_ce_ohm * i2 * 0.125;
        out->t1 = power_factor * (p->v_ce0_v * i * 0.125 + p->r_ce_ohm * i2 * c1);
        out->d0 = p->v_f0_v * i * c0 + p->r_f_ohm * i2 * 0.125;
        out->d1 = power_factor * (p->v_f0_v * i * 0.125 + p->r_f_ohm * i2 * c1);
        out->k_v = f->sw_per_a_v * i;
        return EV_OK;
    }
    }
    return ev_err_set(err, EV_EINVAL, "model", "unknown inverter model %d", (int)p->model);
}

ev_status inv_prepared_loss(const inv_prepared *q, double modulation_index, double dc_voltage_v,
                            double *loss_w_out, ev_err *err)
{
    if (!(modulation_index >= 0.0 && modulation_index <= 1.2 && dc_voltage_v > 0.0))
        return ev_err_set(err, EV_ERANGE, "modulation_index",
                          "modulation index %g or DC voltage %g V out of range", modulation_index,
                          dc_voltage_v);
    const double m = modulation_index;
    *loss_w_out = 6.0 * (ev_max(q->t0 + q->t1 * m, 0.0) + ev_max(q->d0 - q->d1 * m, 0.0) +
                         q->k_v * dc_voltage_v) +
                  q->fixed_w;
    return EV_OK;
}

ev_status inv_loss_eval(const inv_params *p, const inv_point *pt, double *loss_w_out, ev_err *err)
{
    inv_prepared q;
    const ev_status st =
        inv_prepare(p, pt->current_peak_a, pt->power_factor, pt->ac_power_w, &q, err);
    return st != EV_OK
               ? st
               : inv_prepared_loss(&q, pt->modulation_index, pt->dc_voltage_v, loss_w_out, err);
}
