/*
 * dt.h - a drivetrain at the wheel (MODEL.md 2.4): motor + inverter + single-speed gearbox.
 * For (vehicle speed, wheel torque, active | idle) it gives the electrical power and the loss
 * split motor / inverter / gearbox, and the wheel torque envelope.
 *   P_elec = T_w w_w + P_motor + P_inverter + P_gearbox   (also when idle, with T_w = 0: the
 *   drag of an idle drivetrain is booked as its loss, as the thesis does)
 * Idle: no torque demanded; the gearbox still spins unless a wheel-side decoupler stops the whole
 * drivetrain; with a motor-side decoupler the motor and inverter
 * stand still and cost nothing, otherwise the motor's idle loss applies (PMSM magnets, or field
 * weakening with the inverter active above the back-EMF speed).
 * Units: SI (m/s, N·m at the wheel, W). Thread-safety: a dt_model is immutable after creation
 * and may be shared by any number of threads.
 */
#ifndef DT_H
#define DT_H

#include "bat.h"
#include "ev.h"
#include "gbx.h"
#include "inv.h"
#include "mot.h"

typedef struct dt_spec {
    mot_spec motor;
    inv_params inverter;
    gbx_params gearbox;
    double wheel_radius_m;
} dt_spec;

typedef struct dt_model dt_model;

typedef enum dt_mode { DT_ACTIVE, DT_IDLE } dt_mode;

typedef struct dt_point {
    double power_elec_w; /* at the inverter's DC side; negative when regenerating */
    double loss_w;       /* motor + inverter + gearbox */
    double motor_w, inverter_w, gearbox_w;
    double motor_speed_rad_s, motor_torque_nm;
    mot_point motor;  /* the motor's operating point (active: its loss not split, mot_eval_drive) */
    inv_prepared inv; /* its inverter's loss but for the DC link (where motor.inverter_active) */
} dt_point;

/* Ownership: returns a malloc'd model; free with dt_model_free(). NULL with err on bad input. */
dt_model *dt_model_create(const dt_spec *spec, ev_err *err);
void dt_model_free(dt_model *d); /* accepts NULL */
/* The bytes a model holds, its motor's tables with it (mot_model_bytes). */
size_t dt_model_bytes(const dt_model *d);

const mot_model *dt_model_motor(const dt_model *d);
const dt_spec *dt_model_spec(const dt_model *d);

/* Vehicle speed at the motor's speed limit, m/s. */
double dt_speed_max_m_s(const dt_model *d);
/* Largest motoring wheel torque, and largest generating (braking) wheel torque as a positive
 * number, at vehicle speed speed_m_s; zero from the speed limit on. */
double dt_wheel_torque_max_nm(const dt_model *d, double speed_m_s);
double dt_wheel_torque_min_nm(const dt_model *d, double speed_m_s);

/* Operating point. EV_ERANGE outside the envelope or speed range (nothing written). */
ev_status dt_eval(const dt_model *d, double speed_m_s, double wheel_torque_nm, dt_mode mode,
                  dt_point *out, ev_err *err);
/* The same with the DC link at dc_voltage_v (the battery's terminal voltage at this step; <= 0:
 * the model's own): the inverter's losses at that voltage (switching energy scales with it, the
 * modulation index inversely), the motor's map as built at the model's voltage. */
ev_status dt_eval_at(const dt_model *d, double speed_m_s, double wheel_torque_nm, dt_mode mode,
                     double dc_voltage_v, dt_point *out, ev_err *err);

/* A drivetrain at one vehicle speed: what every evaluation at that speed shares (motor and
 * wheel speeds, the envelopes at the wheel, the motor's row), worked out once by dt_row_at for
 * the many evaluations of one step or one map node. dt_eval_row at a wheel torque gives
 * exactly what dt_eval_at gives at (speed, torque). */
typedef struct dt_row {
    const dt_model *d;
    double speed_m_s, motor_speed_rad_s, wheel_speed_rad_s;
    double wheel_max_nm, wheel_min_nm; /* dt_wheel_torque_max_nm, dt_wheel_torque_min_nm */
    mot_row motor;                     /* at the motor speed, within the motor's limit */
} dt_row;

void dt_row_at(const dt_model *d, double speed_m_s, dt_row *out);
ev_status dt_eval_row(const dt_row *row, double wheel_torque_nm, dt_mode mode, double dc_voltage_v,
                      dt_point *out, ev_err *err);
/* What a loss's caller reads of dt_eval_row's point (the sums and the three losses): the same
 * bits, without the operating point's other fields. */
typedef struct dt_loss {
    double power_elec_w, loss_w, motor_w, inverter_w, gearbox_w;
} dt_loss;

ev_status dt_eval_row_loss(const dt_row *row, double wheel_torque_nm, dt_mode mode,
                           double dc_voltage_v, dt_loss *out, ev_err *err);
/* Idling at speed_m_s with the model's own DC link: dt_eval's loss there (DT_IDLE), the same bits,
 * without the rest of the point. */
ev_status dt_idle_loss(const dt_model *d, double speed_m_s, dt_loss *out, ev_err *err);

/* dt_eval_row_loss in two halves, the same bits: first what the DC link does not reach (the
 * gearbox, the motor, the inverter's loss but for the link), then, from that half, the
 * inverter at dc_voltage_v and the sums. Several evaluations at one wheel torque and different
 * DC links (strategies stepped together) can so share the first half. */
typedef struct dt_half {
    double motor_w, gearbox_w;
    double modulation_index; /* the motor's, at the model's own DC link */
    bool inverter_active;
    inv_prepared inv; /* where inverter_active */
} dt_half;

ev_status dt_eval_row_half(const dt_row *row, double wheel_torque_nm, dt_mode mode, dt_half *out,
                           ev_err *err);
ev_status dt_eval_half_dc(const dt_row *row, double wheel_torque_nm, dt_mode mode,
                          double dc_voltage_v, const dt_half *half, dt_loss *out, ev_err *err);

#endif
