/*
 * gbx.h - single-speed gearbox (MODEL.md 2.3): mesh loss in the direction of the power flow,
 * spin loss whenever it turns, reflected inertia, optional decoupler.
 * Model: the mesh passes eta of the torque it transmits (motor to wheel when motoring, wheel to
 * motor when generating); the spin loss torque c0 + c1 w_in acts at the input always. So
 *   motoring  (T_w >= 0): T_in = T_w / (i eta) + T_spin
 *   generating (T_w < 0): T_in = eta T_w / i + T_spin
 * and the loss is T_in w_in - T_w w_w = (1/eta - 1)|T_w| w_w or (1 - eta)|T_w| w_w, plus
 * T_spin w_in: continuous at T_w = 0, where it is the spin loss alone.
 * Units: SI (N·m, rad/s, W). Thread-safety: pure.
 */
#ifndef GBX_H
#define GBX_H

#include "ev.h"

#include <stdbool.h>

/* Where an idle drivetrain is disconnected (MODEL.md 2.3): not at all; between motor and
 * gearbox (motor and inverter stand still, the gearbox spins); at the wheel side (a half-shaft
 * disconnect: the whole drivetrain stands still). */
typedef enum gbx_decoupler {
    GBX_DECOUPLER_NONE,
    GBX_DECOUPLER_MOTOR_SIDE,
    GBX_DECOUPLER_WHEEL_SIDE
} gbx_decoupler;

typedef struct gbx_params {
    double ratio;            /* i_g = w_in / w_out, > 0 */
    double mesh_efficiency;  /* eta in (0, 1] */
    double spin_c0_nm;       /* spin loss torque at the input, constant part */
    double spin_c1_nm_s_rad; /* spin loss torque per rad/s of input speed */
    gbx_decoupler decoupler; /* what an idle drivetrain disconnects */
    double inertia_kg_m2;    /* at the input */
} gbx_params;

/* Check the fields once at the boundary. */
ev_status gbx_params_validate(const gbx_params *p, ev_err *err);

/* Input (motor-side) torque, N·m, that gives wheel torque torque_out_nm at output speed
 * speed_out_rad_s >= 0, and the gearbox loss in W (>= 0). */
void gbx_input_torque(const gbx_params *p, double torque_out_nm, double speed_out_rad_s,
                      double *torque_in_nm_out, double *loss_w_out);

/* The input torque per output torque (without the spin), motoring 1 / (i eta) and generating
 * eta / i: gbx_input_torque's quotients, worked out once for a model's many evaluations. */
typedef struct gbx_factors {
    double motoring, generating;
} gbx_factors;

gbx_factors gbx_factors_of(const gbx_params *p);
/* gbx_input_torque with the quotients f (gbx_factors_of(p)): the same bits. */
void gbx_input_torque_by(const gbx_params *p, const gbx_factors *f, double torque_out_nm,
                         double speed_out_rad_s, double *torque_in_nm_out, double *loss_w_out);

/* Spin loss of a gearbox turning at output speed speed_out_rad_s with no torque, W. */
double gbx_spin_loss_w(const gbx_params *p, double speed_out_rad_s);

#endif
