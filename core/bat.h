/*
 * bat.h - traction battery (MODEL.md 3): a pack of n_s x n_p cells, OCV(SOC) and R0(SOC)
 * tables, optional one RC branch (Thevenin), current, terminal-voltage and SOC limits.
 * Terminal current for a demanded terminal power P, in closed form:
 *   I = (E - sqrt(E^2 - 4 R0 P)) / (2 R0),  E = OCV - v_RC
 * and "cannot deliver" (EV_ERANGE, with the largest deliverable power) when E^2 < 4 R0 P.
 * Sign: current and power positive when discharging. Units: SI (A, V, ohm, W, s, C).
 * Thread-safety: pure; a bat_params may be shared read-only.
 */
#ifndef BAT_H
#define BAT_H

#include "ev.h"

#include <stddef.h>

#define BAT_TABLE_MAX 64

typedef struct bat_params {
    int cells_series, cells_parallel;
    double cell_capacity_ah;
    size_t n_ocv; /* OCV(SOC) per cell, linear in SOC */
    double ocv_soc[BAT_TABLE_MAX], ocv_v[BAT_TABLE_MAX];
    size_t n_r0; /* R0(SOC) per cell */
    double r0_soc[BAT_TABLE_MAX], r0_ohm[BAT_TABLE_MAX];
    double rc_resistance_ohm;            /* per cell; 0: no RC branch */
    double rc_capacitance_f;             /* per cell */
    double max_discharge_current_a;      /* pack */
    double max_charge_current_a;         /* pack, > 0 */
    double voltage_min_v, voltage_max_v; /* pack terminal voltage window */
    double soc_min, soc_max;
    double charge_efficiency; /* wall to battery */
} bat_params;

/* The state that evolves: SOC and the RC branch voltage (pack), with the pack's OCV and R0 at
 * that SOC (what every step reads twice: looked up once, by bat_state_at and bat_state_step). */
typedef struct bat_state {
    double soc;
    double v_rc_v;
    double ocv_v, r0_ohm;
    size_t ocv_cell, r0_cell;   /* the tables' cells of that SOC, where the next search starts */
    double ocv_slope, r0_slope; /* those cells' slopes, worked out when the SOC enters them */
    double dt_s, soc_per_a;     /* the last step's length and the SOC one ampere takes in it */
} bat_state;

/* Result of drawing a terminal power. */
typedef struct bat_point {
    double current_a;  /* pack current, + discharge */
    double terminal_v; /* V_t = OCV - R0 I - v_RC */
    double ocv_v;      /* pack OCV at the state's SOC */
    double loss_w;     /* R0 I^2 + v_RC^2 / R_RC (the RC branch's resistor) */
} bat_point;

ev_status bat_params_validate(const bat_params *p, ev_err *err);

/* Pack open-circuit voltage and ohmic resistance at soc (clamped to [0, 1]). */
double bat_ocv_v(const bat_params *p, double soc);
double bat_r0_ohm(const bat_params *p, double soc);
/* Pack capacity, C (A s). */
double bat_capacity_c(const bat_params *p);
/* Pack energy between soc_min and soc_max at open circuit, J (the integral of OCV dQ). */
double bat_usable_energy_j(const bat_params *p);

/* Terminal current and voltage for terminal power power_w at state s. EV_ERANGE when the
 * power cannot be delivered at all (E^2 < 4 R0 P), *max_power_w_out (may be NULL) then holding
 * the largest deliverable power E^2 / (4 R0). Limits are not applied here: see
 * bat_power_limits(). */
ev_status bat_current_for_power(const bat_params *p, const bat_state *s, double power_w,
                                bat_point *out, double *max_power_w_out, ev_err *err);

/* Largest discharge and charge terminal power at state s (both >= 0) within the current and
 * terminal-voltage limits, and zero past the SOC window (no discharge at soc_min, no charge at
 * soc_max). */
void bat_power_limits(const bat_params *p, const bat_state *s, double *discharge_w_out,
                      double *charge_w_out);

/* The state at soc with RC voltage v_rc_v. */
bat_state bat_state_at(const bat_params *p, double soc, double v_rc_v);

/* Advance the state by dt_s at constant pack current current_a: SOC by coulomb counting, the
 * RC voltage by its exact exponential response. */
void bat_state_step(const bat_params *p, bat_state *s, double current_a, double dt_s);

#endif
