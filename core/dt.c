/*
 * dt.c - drivetrain at the wheel: gearbox, motor and inverter chained (MODEL.md 2.4).
 * Units: SI. Thread-safety: immutable models, pure evaluation.
 */
#include "dt.h"

#include "ev_num.h"

#include <math.h>
#include <stdlib.h>

struct dt_model {
    dt_spec spec;
    mot_model *motor;
    /* per vehicle speed: the motor's and the wheel's speeds, and the speed limit, so an
     * evaluation multiplies where it divided */
    double motor_per_v, wheel_per_v, speed_max_m_s;
    gbx_factors gear; /* the gearbox's quotients (gbx_factors_of) */
    inv_factors inv;  /* the inverter's (inv_factors_of) */
};

static double drive_loss(const void *ctx, const mot_point *p, double ac_power_w);

dt_model *dt_model_create(const dt_spec *spec, ev_err *err)
{
    if (gbx_params_validate(&spec->gearbox, err) != EV_OK ||
        inv_params_validate(&spec->inverter, err) != EV_OK)
        return NULL;
    if (!(spec->wheel_radius_m > 0.0 && isfinite(spec->wheel_radius_m))) {
        ev_err_set(err, EV_EINVAL, "wheel_radius_m", "wheel_radius_m %g must be > 0",
                   spec->wheel_radius_m);
        return NULL;
    }
    dt_model *d = calloc(1, sizeof *d);
    if (!d) {
        ev_err_set(err, EV_ENOMEM, "drivetrain", "out of memory");
        return NULL;
    }
    d->spec = *spec;
    d->gear = gbx_factors_of(&spec->gearbox);
    d->inv = inv_factors_of(&spec->inverter);
    /* the motor chooses its operating point (an IM's flux) with the inverter's loss counted */
    mot_spec ms = spec->motor;
    ms.drive_loss_w = drive_loss;
    ms.drive_loss_ctx = d;
    d->motor = mot_model_create(&ms, err);
    if (!d->motor) {
        free(d);
        return NULL;
    }
    d->spec.motor = *mot_model_spec(d->motor);
    d->motor_per_v = spec->gearbox.ratio / spec->wheel_radius_m;
    d->wheel_per_v = 1.0 / spec->wheel_radius_m;
    d->speed_max_m_s =
        d->spec.motor.ratings.max_speed_rad_s * d->spec.wheel_radius_m / d->spec.gearbox.ratio;
    return d;
}

size_t dt_model_bytes(const dt_model *d)
{
    return d ? sizeof *d + mot_model_bytes(d->motor) : 0;
}

void dt_model_free(dt_model *d)
{
    if (!d)
        return;
    mot_model_free(d->motor);
    free(d);
}

const mot_model *dt_model_motor(const dt_model *d)
{
    return d->motor;
}

const dt_spec *dt_model_spec(const dt_model *d)
{
    return &d->spec;
}

double dt_speed_max_m_s(const dt_model *d)
{
    return d->speed_max_m_s;
}

static double motor_speed(const dt_model *d, double speed_m_s)
{
    return d->motor_per_v * speed_m_s;
}

static double spin_torque(const dt_model *d, double w_in)
{
    const gbx_params *g = &d->spec.gearbox;
    return w_in > 0.0 ? g->spin_c0_nm + g->spin_c1_nm_s_rad * w_in : 0.0;
}

/* The wheel envelope at motor speed w from the motor's motoring envelope there, t_m: motoring
 * (T_m - T_spin) eta i, generating (gs T_m + T_spin) i / eta (T_in = eta T_w / i + T_spin
 * >= -T_gen). */
static void wheel_envelope(const dt_model *d, double w, double t_m, double *max_nm, double *min_nm)
{
    const gbx_params *g = &d->spec.gearbox;
    const double spin = spin_torque(d, w), t_gen = d->spec.motor.ratings.generating_scale * t_m;
    *max_nm = t_m > 0.0 ? ev_fmax((t_m - spin) * g->mesh_efficiency * g->ratio, 0.0) : 0.0;
    *min_nm = t_gen > 0.0 ? (t_gen + spin) * g->ratio / g->mesh_efficiency : 0.0;
}

double dt_wheel_torque_max_nm(const dt_model *d, double speed_m_s)
{
    const double w = motor_speed(d, speed_m_s);
    double t_max, t_min;
    wheel_envelope(d, w, mot_torque_max_nm(d->motor, w), &t_max, &t_min);
    return t_max;
}

double dt_wheel_torque_min_nm(const dt_model *d, double speed_m_s)
{
    const double w = motor_speed(d, speed_m_s);
    double t_max, t_min;
    wheel_envelope(d, w, mot_torque_max_nm(d->motor, w), &t_max, &t_min);
    return t_min;
}

/* What of the inverter's loss at a motor point (its peak current and power factor, ac_power_w
 * on its AC side) the DC link does not reach: inv_prepare, the power factor held to [-1, 1]. */
static ev_status inverter_prepare(const dt_model *d, double current_peak_a, double power_factor,
                                  double ac_power_w, inv_prepared *q, ev_err *err)
{
    return inv_prepare_by(&d->spec.inverter, &d->inv, current_peak_a,
                          ev_fmax(ev_fmin(power_factor, 1.0), -1.0), ac_power_w, q, err);
}

/* The inverter's loss from q (inverter_prepare) at DC link dc_v (<= 0: the model's own), at a
 * motor point of modulation_index at the model's voltage: the motor's phase voltage is what it
 * is, so the index scales with the model's voltage over dc_v. Zero where it is not active. */
static ev_status inverter_at_link(const dt_model *d, bool active, double modulation_index,
                                  const inv_prepared *q, double dc_v, double *loss_w, ev_err *err)
{
    if (!active) {
        *loss_w = 0.0;
        return EV_OK;
    }
    const double v_model = d->spec.motor.dc_voltage_v, v = dc_v > 0.0 ? dc_v : v_model;
    return inv_prepared_loss(q, ev_fmin(modulation_index * (v_model / v), 1.2), v, loss_w, err);
}

/* The inverter's loss at a candidate motor operating point (mot_spec.drive_loss_w), at the
 * model's own DC voltage. */
static double drive_loss(const void *ctx, const mot_point *p, double ac_power_w)
{
    const dt_model *d = ctx;
    inv_prepared q;
    double l = 0.0;
    if (!p->inverter_active)
        return 0.0;
    return inverter_prepare(d, p->current_peak_a, p->power_factor, ac_power_w, &q, NULL) == EV_OK &&
                   inverter_at_link(d, true, p->modulation_index, &q, 0.0, &l, NULL) == EV_OK
               ? l
               : 0.0;
}

/* What of the inverter's loss at the motor half p (in mode, at row) the DC link does not
 * reach, into p->inv; nothing where the inverter is not active. */
static ev_status prepare_inverter(const dt_row *row, dt_mode mode, dt_point *p, ev_err *err)
{
    const mot_point *mp = &p->motor;
    if (!mp->inverter_active)
        return EV_OK;
    /* the inverter's AC side: idle, the motor's copper loss alone (no torque) */
    const double ac_w =
        mode == DT_IDLE ? mp->copper_w : p->motor_torque_nm * row->motor.w + p->motor_w;
    return inverter_prepare(row->d, mp->current_peak_a, mp->power_factor, ac_w, &p->inv, err);
}

/* The gearbox's loss idling at row: its spin, none where a wheel-side decoupler stops it. */
static inline double idle_gearbox_w(const dt_row *row)
{
    const gbx_params *g = &row->d->spec.gearbox;
    return g->decoupler == GBX_DECOUPLER_WHEEL_SIDE ? 0.0
                                                    : gbx_spin_loss_w(g, row->wheel_speed_rad_s);
}

/* The motor half of an idle evaluation: the gearbox's spin and the idle motor. */
static ev_status eval_idle_motor(const dt_row *row, dt_point *out, ev_err *err)
{
    const dt_model *d = row->d;
    dt_point p = {.motor_speed_rad_s = row->motor_speed_rad_s, .gearbox_w = idle_gearbox_w(row)};
    if (d->spec.gearbox.decoupler == GBX_DECOUPLER_NONE) {
        const ev_status st = mot_eval_idle(d->motor, p.motor_speed_rad_s, &p.motor, err);
        if (st != EV_OK)
            return st;
        p.motor_w = p.motor.loss_w;
    } /* else the motor stands still: no motor loss, and its inverter is not active */
    *out = p;
    return prepare_inverter(row, DT_IDLE, out, err);
}

ev_status dt_eval(const dt_model *d, double speed_m_s, double wheel_torque_nm, dt_mode mode,
                  dt_point *out, ev_err *err)
{
    return dt_eval_at(d, speed_m_s, wheel_torque_nm, mode, 0.0, out, err);
}

/* The row's speeds: all that idling reads. */
static void row_speeds(const dt_model *d, double speed_m_s, dt_row *out)
{
    out->d = d;
    out->speed_m_s = speed_m_s;
    out->motor_speed_rad_s = motor_speed(d, speed_m_s);
    out->wheel_speed_rad_s = d->wheel_per_v * speed_m_s;
}

ev_status dt_eval_at(const dt_model *d, double speed_m_s, double wheel_torque_nm, dt_mode mode,
                     double dc_voltage_v, dt_point *out, ev_err *err)
{
    dt_row row;
    if (mode == DT_IDLE)
        row_speeds(d, speed_m_s, &row);
    else
        dt_row_at(d, speed_m_s, &row);
    return dt_eval_row(&row, wheel_torque_nm, mode, dc_voltage_v, out, err);
}

void dt_row_at(const dt_model *d, double speed_m_s, dt_row *out)
{
    row_speeds(d, speed_m_s, out);
    const double w_m = out->motor_speed_rad_s;
    /* the motor's envelope once: at w_m beyond w_max it is 0, as at w_max itself */
    mot_row_at(d->motor, ev_fmin(w_m, d->spec.motor.ratings.max_speed_rad_s), &out->motor);
    wheel_envelope(d, w_m, out->motor.t_max, &out->wheel_max_nm, &out->wheel_min_nm);
}

/* Whether the row's speed lies within the drivetrain's range, and wheel torque t within its
 * envelope there: what an evaluation checks first (motor_part says which is wrong). */
static inline bool speed_within(const dt_row *row)
{
    return row->speed_m_s >= 0.0 && row->speed_m_s <= dt_speed_max_m_s(row->d) * (1.0 + 1e-12);
}

static inline bool torque_within(const dt_row *row, double t)
{
    const double tol = 1e-9 * (1.0 + fabs(t));
    return !(t > row->wheel_max_nm + tol || -t > row->wheel_min_nm + tol);
}

/* The motor torque that wheel torque t asks at row (through the gearbox, whose loss goes to
 * *gearbox_w), held inside the motor's envelope against rounding at its edge. */
static inline double motor_torque_at(const dt_row *row, double t, double *gearbox_w)
{
    const dt_model *d = row->d;
    double t_m;
    gbx_input_torque_by(&d->spec.gearbox, &d->gear, t, row->wheel_speed_rad_s, &t_m, gearbox_w);
    const double tm_max = row->motor.t_max;
    const double tm_min = d->spec.motor.ratings.generating_scale * tm_max;
    if (t_m > tm_max && tm_max > 0.0)
        t_m = tm_max;
    if (t_m < -tm_min)
        t_m = -tm_min;
    return t_m;
}

/* The operating point but for the inverter at the DC link: dt_eval_row's first half, and what
 * dt_eval_row_half takes where the point is idle or refused. */
static inline ev_status motor_part(const dt_row *row, double wheel_torque_nm, dt_mode mode,
                                   dt_point *out, ev_err *err)
{
    const dt_model *d = row->d;
    const double speed_m_s = row->speed_m_s;
    if (!speed_within(row))
        return ev_err_set(err, EV_ERANGE, "speed_m_s", "speed %.2f m/s is outside [0, %.2f]",
                          speed_m_s, dt_speed_max_m_s(d));
    if (mode == DT_IDLE)
        return eval_idle_motor(row, out, err);
    if (!torque_within(row, wheel_torque_nm))
        return ev_err_set(err, EV_ERANGE, "wheel_torque_nm",
                          "wheel torque %.1f N m at %.2f m/s "
                          "is outside the drivetrain envelope [-%.1f, %.1f]",
                          wheel_torque_nm, speed_m_s, row->wheel_min_nm, row->wheel_max_nm);
    /* written in place: within the envelope only the motor's or the inverter's own check
     * (a non-finite point) can still fail, and then the point is not used */
    dt_point *p = out;
    p->motor_speed_rad_s = row->motor_speed_rad_s;
    p->motor_torque_nm = motor_torque_at(row, wheel_torque_nm, &p->gearbox_w);
    const ev_status st = mot_eval_row(d->motor, &row->motor, p->motor_torque_nm, &p->motor, err);
    if (st != EV_OK)
        return st;
    p->motor_w = p->motor.loss_w;
    return prepare_inverter(row, mode, p, err);
}

ev_status dt_eval_row(const dt_row *row, double wheel_torque_nm, dt_mode mode, double dc_voltage_v,
                      dt_point *out, ev_err *err)
{
    ev_status st = motor_part(row, wheel_torque_nm, mode, out, err);
    if (st == EV_OK) /* the inverter at this DC link, from what the first half prepared of it */
        st = inverter_at_link(row->d, out->motor.inverter_active, out->motor.modulation_index,
                              &out->inv, dc_voltage_v, &out->inverter_w, err);
    if (st != EV_OK)
        return st;
    out->loss_w = out->motor_w + out->inverter_w + out->gearbox_w;
    out->power_elec_w =
        mode == DT_IDLE ? out->loss_w : wheel_torque_nm * row->wheel_speed_rad_s + out->loss_w;
    return EV_OK;
}

/* A half's motor terms from the motor's md, and the inverter's at AC power ac_w where it is
 * active (the gearbox's are the caller's). */
static inline ev_status half_of_drive(const dt_model *d, const mot_drive *md, double ac_w,
                                      dt_half *out, ev_err *err)
{
    out->motor_w = md->loss_w;
    out->modulation_index = md->modulation_index;
    out->inverter_active = md->inverter_active;
    if (!md->inverter_active)
        return EV_OK;
    return inverter_prepare(d, md->current_peak_a, md->power_factor, ac_w, &out->inv, err);
}

/* dt_eval_row_half idling, within the speed range: eval_idle_motor's and prepare_inverter's
 * terms, the same bits, without the rest of the point. */
static ev_status idle_half(const dt_row *row, dt_half *out, ev_err *err)
{
    const dt_model *d = row->d;
    *out = (dt_half){.gearbox_w = idle_gearbox_w(row)};
    /* decoupled, the motor stands still and its inverter is not active */
    if (d->spec.gearbox.decoupler != GBX_DECOUPLER_NONE)
        return EV_OK;
    mot_drive md;
    double copper_w;
    const ev_status st = mot_eval_idle_drive(d->motor, row->motor_speed_rad_s, &md, &copper_w, err);
    /* the inverter's AC side idling: the motor's copper loss alone (prepare_inverter) */
    return st != EV_OK ? st : half_of_drive(d, &md, copper_w, out, err);
}

ev_status dt_eval_row_half(const dt_row *row, double wheel_torque_nm, dt_mode mode, dt_half *out,
                           ev_err *err)
{
    const dt_model *d = row->d;
    if (mode == DT_IDLE && speed_within(row))
        return idle_half(row, out, err);
    if (mode == DT_IDLE || !speed_within(row) || !torque_within(row, wheel_torque_nm)) {
        dt_point p; /* idle, or motor_part's error */
        const ev_status st = motor_part(row, wheel_torque_nm, mode, &p, err);
        if (st == EV_OK)
            *out = (dt_half){p.motor_w, p.gearbox_w, p.motor.modulation_index,
                             p.motor.inverter_active, p.inv};
        return st;
    }
    /* motor_part's path, reading of the motor only what the loss needs */
    const double t_m = motor_torque_at(row, wheel_torque_nm, &out->gearbox_w);
    mot_drive md;
    const ev_status st = mot_eval_row_drive(d->motor, &row->motor, t_m, &md, err);
    return st != EV_OK ? st : half_of_drive(d, &md, t_m * row->motor.w + md.loss_w, out, err);
}

ev_status dt_eval_half_dc(const dt_row *row, double wheel_torque_nm, dt_mode mode,
                          double dc_voltage_v, const dt_half *half, dt_loss *out, ev_err *err)
{
    /* dt_eval_row's second half */
    double inverter_w;
    const ev_status st = inverter_at_link(row->d, half->inverter_active, half->modulation_index,
                                          &half->inv, dc_voltage_v, &inverter_w, err);
    if (st != EV_OK)
        return st;
    out->motor_w = half->motor_w;
    out->gearbox_w = half->gearbox_w;
    out->inverter_w = inverter_w;
    out->loss_w = half->motor_w + inverter_w + half->gearbox_w;
    out->power_elec_w =
        mode == DT_IDLE ? out->loss_w : wheel_torque_nm * row->wheel_speed_rad_s + out->loss_w;
    return EV_OK;
}

ev_status dt_eval_row_loss(const dt_row *row, double wheel_torque_nm, dt_mode mode,
                           double dc_voltage_v, dt_loss *out, ev_err *err)
{
    dt_half h;
    const ev_status st = dt_eval_row_half(row, wheel_torque_nm, mode, &h, err);
    return st != EV_OK ? st
                       : dt_eval_half_dc(row, wheel_torque_nm, mode, dc_voltage_v, &h, out, err);
}

ev_status dt_idle_loss(const dt_model *d, double speed_m_s, dt_loss *out, ev_err *err)
{
    dt_row row; /* dt_eval_at's idle row: its speeds, all that idling reads */
    row_speeds(d, speed_m_s, &row);
    return dt_eval_row_loss(&row, 0.0, DT_IDLE, 0.0, out, err);
}
