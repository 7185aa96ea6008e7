/*
 * inv.h - two-level three-phase inverter with sinusoidal PWM (MODEL.md 2.2): conduction and
 * switching losses of IGBT or SiC MOSFET bridges from peak phase current, modulation index
 * and power factor; a constant-efficiency model; an ideal (lossless) one; standby loss.
 * Per switch position (transistor T and antiparallel diode D), six positions in all:
 *   P_cond,T = V_CE0 I (1/(2 pi) + m cos(phi)/8) + r_CE I^2 (1/8 + m cos(phi)/(3 pi))
 *   P_cond,D = V_F0  I (1/(2 pi) - m cos(phi)/8) + r_F  I^2 (1/8 - m cos(phi)/(3 pi))
 *   P_sw     = f_sw (E_on + E_off + E_rr) (I / (pi I_ref)) (V_dc / V_ref)
 * SiC: V_CE0 = 0 and r_CE = R_DS,on; reverse conduction through the channel (V_F0 0, r_F).
 * Generating is cos(phi) < 0: the diodes then carry more of the current.
 * Units: SI (A, V, W, J, Hz). Thread-safety: pure.
 */
#ifndef INV_H
#define INV_H

#include "ev.h"

typedef enum inv_model { INV_IGBT, INV_SIC, INV_CONSTANT, INV_IDEAL } inv_model;

typedef struct inv_params {
    inv_model model;
    double v_ce0_v, r_ce_ohm;  /* transistor threshold and slope (SiC: 0 and R_DS,on) */
    double v_f0_v, r_f_ohm;    /* diode / reverse conduction */
    double e_on_off_j, e_rr_j; /* switching energies at v_ref_v and i_ref_a */
    double v_ref_v, i_ref_a;
    double switching_frequency_hz;
    double standby_w;  /* while active (gates switching) */
    double efficiency; /* INV_CONSTANT */
} inv_params;

/* One operating point of the inverter, as the motor model sees it. */
typedef struct inv_point {
    double current_peak_a;   /* peak phase current I, >= 0 */
    double modulation_index; /* m = peak phase voltage / (V_dc / 2), in [0, 1.2] */
    double power_factor;     /* cos(phi) in [-1, 1], negative when generating */
    double dc_voltage_v;     /* DC link voltage, > 0 */
    double ac_power_w;       /* electrical power on the motor side (INV_CONSTANT only) */
} inv_point;

ev_status inv_params_validate(const inv_params *p, ev_err *err);

/* Loss of the active inverter at pt, W (>= 0), standby included. */
ev_status inv_loss_eval(const inv_params *p, const inv_point *pt, double *loss_w_out, ev_err *err);

/* The same loss in two parts, for an operating point met at several DC links (the strategies
 * of a simulation step, each with its own battery): what the point's current and power factor
 * (and, constant-efficiency, AC power) fix, worked out once, and then at a modulation index and
 * DC link
 *   loss = 6 (max(t0 + t1 m, 0) + max(d0 - d1 m, 0) + k_v V_dc) + fixed_w
 * (t1 and d1 with cos(phi) in them; fixed_w the standby, or the constant-efficiency loss). */
typedef struct inv_prepared {
    double t0, t1, d0, d1, k_v, fixed_w;
} inv_prepared;

ev_status inv_prepare(const inv_params *p, double current_peak_a, double power_factor,
                      double ac_power_w, inv_prepared *out, ev_err *err);

/* inv_prepare's quotients of the parameters alone, worked out once for a model's many points:
 * the switching loss per ampere and DC volt, f_sw (E_on + E_off + E_rr) / (pi I_ref V_ref)
 * (IGBT and SiC), and the constant-efficiency loss per watt motoring, 1 / eta - 1. */
typedef struct inv_factors {
    double sw_per_a_v, loss_per_w_motoring;
} inv_factors;

inv_factors inv_factors_of(const inv_params *p);
/* inv_prepare with the quotients f (inv_factors_of(p)): the same bits. */
ev_status inv_prepare_by(const inv_params *p, const inv_factors *f, double current_peak_a,
                         double power_factor, double ac_power_w, inv_prepared *out, ev_err *err);
ev_status inv_prepared_loss(const inv_prepared *q, double modulation_index, double dc_voltage_v,
                            double *loss_w_out, ev_err *err);

#endif
