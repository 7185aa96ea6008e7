/*
 * bat.c - battery pack from cells: OCV/R0 tables, closed-form current from power, limits.
 * Units: SI. Thread-safety: pure.
 */
#include "bat.h"

#include "ev_num.h"

#include <math.h>

/* The slope of cell k of a table (n >= 2), 0 for a table of one point. */
static double cell_slope(const double *x, const double *y, size_t n, size_t k)
{
    return n >= 2 ? (y[k + 1] - y[k]) / (x[k + 1] - x[k]) : 0.0;
}

/* Linear interpolation in a table with strictly increasing x, clamped at the ends; the cell
 * searched from *cell first and left there, *slope that cell's (cell_slope), worked out again
 * only where the cell changes. */
static double table_interp_from(const double *x, const double *y, size_t n, double at, size_t *cell,
                                double *slope)
{
    if (at <= x[0])
        return y[0];
    if (at >= x[n - 1])
        return y[n - 1];
    const size_t k = ev_table_cell_from(x, n, at, *cell);
    if (k != *cell) {
        *cell = k;
        *slope = cell_slope(x, y, n, k);
    }
    return y[k] + (at - x[k]) * *slope;
}

static double table_interp(const double *x, const double *y, size_t n, double at)
{
    size_t k = 0;
    double slope = cell_slope(x, y, n, 0);
    return table_interp_from(x, y, n, at, &k, &slope);
}

static ev_status check_table(const double *x, const double *y, size_t n, const char *name,
                             double lo, ev_err *err)
{
    if (n < 2 || n > BAT_TABLE_MAX)
        return ev_err_set(err, EV_EINVAL, name, "%s needs 2 to %d points, got %zu", name,
                          BAT_TABLE_MAX, n);
    for (size_t k = 0; k < n; k++)
        if (!(isfinite(x[k]) && isfinite(y[k]) && y[k] > lo && (k == 0 || x[k] > x[k - 1])))
            return ev_err_set(err, EV_EINVAL, name,
                              "%s point %zu (%g, %g): SOC must increase "
                              "and values exceed %g",
                              name, k, x[k], y[k], lo);
    return EV_OK;
}

ev_status bat_params_validate(const bat_params *p, ev_err *err)
{
    if (p->cells_series < 1 || p->cells_parallel < 1 || !(p->cell_capacity_ah > 0.0))
        return ev_err_set(err, EV_EINVAL, "cells_series",
                          "pack %d s x %d p of %g Ah: all must "
                          "be positive",
                          p->cells_series, p->cells_parallel, p->cell_capacity_ah);
    ev_status st = check_table(p->ocv_soc, p->ocv_v, p->n_ocv, "ocv_v", 0.0, err);
    if (st == EV_OK)
        st = check_table(p->r0_soc, p->r0_ohm, p->n_r0, "r0_ohm", 0.0, err);
    if (st != EV_OK)
        return st;
    if (!(p->rc_resistance_ohm >= 0.0 && p->rc_capacitance_f >= 0.0) ||
        (p->rc_resistance_ohm > 0.0 && !(p->rc_capacitance_f > 0.0)))
        return ev_err_set(err, EV_EINVAL, "rc_capacitance_f",
                          "an RC branch needs R %g ohm >= 0 "
                          "and, with R > 0, C %g F > 0",
                          p->rc_resistance_ohm, p->rc_capacitance_f);
    if (!(p->max_discharge_current_a > 0.0 && p->max_charge_current_a > 0.0))
        return ev_err_set(err, EV_EINVAL, "max_charge_current_a", "current limits must be > 0");
    if (!(p->voltage_min_v > 0.0 && p->voltage_max_v > p->voltage_min_v))
        return ev_err_set(err, EV_EINVAL, "voltage_min_v", "voltage window [%g, %g] V is empty",
                          p->voltage_min_v, p->voltage_max_v);
    if (!(p->soc_min >= 0.0 && p->soc_max <= 1.0 && p->soc_min < p->soc_max))
        return ev_err_set(err, EV_EINVAL, "soc_min", "SOC window [%g, %g] is not inside [0, 1]",
                          p->soc_min, p->soc_max);
    return EV_OK;
}

double bat_ocv_v(const bat_params *p, double soc)
{
    return p->cells_series * table_interp(p->ocv_soc, p->ocv_v, p->n_ocv, soc);
}

double bat_r0_ohm(const bat_params *p, double soc)
{
    return p->cells_series * table_interp(p->r0_soc, p->r0_ohm, p->n_r0, soc) / p->cells_parallel;
}

/* The state's OCV and R0 at its SOC, the tables searched from the cells of its last SOC. */
static void state_tables(const bat_params *p, bat_state *s)
{
    s->ocv_v = p->cells_series * table_interp_from(p->ocv_soc, p->ocv_v, p->n_ocv, s->soc,
                                                   &s->ocv_cell, &s->ocv_slope);
    s->r0_ohm =
        p->cells_series *
        table_interp_from(p->r0_soc, p->r0_ohm, p->n_r0, s->soc, &s->r0_cell, &s->r0_slope) /
        p->cells_parallel;
}

double bat_capacity_c(const bat_params *p)
{
    return p->cells_parallel * p->cell_capacity_ah * 3600.0;
}

double bat_usable_energy_j(const bat_params *p)
{
    /* OCV is piecewise linear in SOC: integrate exactly between its breakpoints. */
    double e = 0.0, prev = p->soc_min;
    for (size_t k = 0; k <= p->n_ocv; k++) {
        const double next =
            k < p->n_ocv ? ev_fmin(ev_fmax(p->ocv_soc[k], p->soc_min), p->soc_max) : p->soc_max;
        if (next > prev)
            e += 0.5 * (bat_ocv_v(p, prev) + bat_ocv_v(p, next)) * (next - prev);
        prev = ev_fmax(prev, next);
    }
    return e * bat_capacity_c(p);
}

ev_status bat_current_for_power(const bat_params *p, const bat_state *s, double power_w,
                                bat_point *out, double *max_power_w_out, ev_err *err)
{
    const double ocv = s->ocv_v, r0 = s->r0_ohm;
    const double e = ocv - s->v_rc_v;
    const double disc = e * e - 4.0 * r0 * power_w;
    if (max_power_w_out)
        *max_power_w_out = e * e / (4.0 * r0);
    if (!(disc >= 0.0) || !isfinite(power_w)) {
        const double most = e * e / (4.0 * r0);
        if (!isfinite(most) || !isfinite(s->soc) || !isfinite(power_w))
            return ev_err_set(err, EV_ERANGE, "power_w",
                              "the pack cannot deliver the requested power: its state "
                              "(SOC, RC voltage) or the request is not a finite number");
        return ev_err_set(err, EV_ERANGE, "power_w",
                          "the pack cannot deliver %.0f W: at most "
                          "%.0f W at SOC %.3f",
                          power_w, most, s->soc);
    }
    /* The smaller root, written to avoid cancellation: I = 2P / (E + sqrt(disc)); the terminal
     * voltage E - R0 I is then (E + sqrt(disc)) / 2 exactly (R0 I = E - V_t and
     * V_t (E - V_t) = R0 P), found without waiting on the division: the next step's DC link
     * waits on it. */
    const double root = e + sqrt(disc);
    const double i = 2.0 * power_w / root;
    double rc_loss = 0.0;
    if (p->rc_resistance_ohm > 0.0) /* the pack's RC resistor, where there is one */
        rc_loss =
            s->v_rc_v * s->v_rc_v / (p->cells_series * p->rc_resistance_ohm / p->cells_parallel);
    *out = (bat_point){
        .current_a = i, .terminal_v = 0.5 * root, .ocv_v = ocv, .loss_w = r0 * i * i + rc_loss};
    return EV_OK;
}

void bat_power_limits(const bat_params *p, const bat_state *s, double *discharge_w_out,
                      double *charge_w_out)
{
    const double r0 = s->r0_ohm, e = s->ocv_v - s->v_rc_v;
    /* Discharge: the current limit, the minimum voltage, and the power maximum at I = E/2R0. */
    double i_dis =
        ev_min(p->max_discharge_current_a, ev_min((e - p->voltage_min_v) / r0, e / (2 * r0)));
    double i_chg = ev_min(p->max_charge_current_a, (p->voltage_max_v - e) / r0);
    i_dis = ev_max(i_dis, 0.0);
    i_chg = ev_max(i_chg, 0.0);
    *discharge_w_out = s->soc <= p->soc_min ? 0.0 : (e - r0 * i_dis) * i_dis;
    *charge_w_out = s->soc >= p->soc_max ? 0.0 : (e + r0 * i_chg) * i_chg;
}

bat_state bat_state_at(const bat_params *p, double soc, double v_rc_v)
{
    bat_state s = {.soc = soc,
                   .v_rc_v = v_rc_v,
                   .ocv_slope = cell_slope(p->ocv_soc, p->ocv_v, p->n_ocv, 0),
                   .r0_slope = cell_slope(p->r0_soc, p->r0_ohm, p->n_r0, 0),
                   .dt_s = NAN};
    state_tables(p, &s);
    return s;
}

void bat_state_step(const bat_params *p, bat_state *s, double current_a, double dt_s)
{
    if (dt_s != s->dt_s) { /* a step of another length than the last */
        s->dt_s = dt_s;
        s->soc_per_a = dt_s / bat_capacity_c(p);
    }
    s->soc -= current_a * s->soc_per_a;
    if (p->rc_resistance_ohm > 0.0) {
        const double r = p->cells_series * p->rc_resistance_ohm / p->cells_parallel;
        const double c = p->cells_parallel * p->rc_capacitance_f / p->cells_series;
        const double decay = exp(-dt_s / (r * c));
        s->v_rc_v = s->v_rc_v * decay + r * current_a * (1.0 - decay);
    }
    state_tables(p, s);
}
