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

/* Conduction and switching loss of the six switch positions of a bridge. */
static double bridge_loss_w(const inv_params *p, const inv_point *pt)
{
    /* the constant divisors as reciprocals and the parameters' quotient apart from the point's
     * values: no division waits on the operating point */
    const double i = pt->current_peak_a, mc = pt->modulation_index * pt->power_factor;
    const double mc3 = mc * (1.0 / (3.0 * EV_PI));
    const double t =
        p->v_ce0_v * i * (1.0 / (2.0 * EV_PI) + mc * 0.125) + p->r_ce_ohm * i * i * (0.125 + mc3);
    const double d =
        p->v_f0_v * i * (1.0 / (2.0 * EV_PI) - mc * 0.125) + p->r_f_ohm * i * i * (0.125 - mc3);
    const double k_sw =
        p->switching_frequency_hz * (p->e_on_off_j + p->e_rr_j) / (EV_PI * p->i_ref_a * p->v_ref_v);
    const double sw = k_sw * i * pt->dc_voltage_v;
    return 6.0 * (ev_fmax(t, 0.0) + ev_fmax(d, 0.0) + sw);
}

ev_status inv_loss_eval(const inv_params *p, const inv_point *pt, double *loss_w_out, ev_err *err)
{
    if (!(pt->current_peak_a >= 0.0 && isfinite(pt->current_peak_a)))
        return ev_err_set(err, EV_ERANGE, "current_peak_a", "current_peak_a %g must be >= 0",
                          pt->current_peak_a);
    if (!(pt->modulation_index >= 0.0 && pt->modulation_index <= 1.2 &&
          fabs(pt->power_factor) <= 1.0 && pt->dc_voltage_v > 0.0))
        return ev_err_set(err, EV_ERANGE, "modulation_index",
                          "modulation index %g, power "
                          "factor %g or DC voltage %g V out of range",
                          pt->modulation_index, pt->power_factor, pt->dc_voltage_v);
    switch (p->model) {
    case INV_IDEAL:
        *loss_w_out = 0.0;
        return EV_OK;
    case INV_CONSTANT: {
        const double pa = fabs(pt->ac_power_w);
        const double conv =
            pt->ac_power_w >= 0.0 ? pa * (1.0 / p->efficiency - 1.0) : pa * (1.0 - p->efficiency);
        *loss_w_out = conv + p->standby_w;
        return EV_OK;
    }
    case INV_IGBT:
    case INV_SIC:
        *loss_w_out = bridge_loss_w(p, pt) + p->standby_w;
        return EV_OK;
    }
    return ev_err_set(err, EV_EINVAL, "model", "unknown inverter model %d", (int)p->model);
}
