/*
 * test_dt.c - a drivetrain at the wheel (MODEL.md 2.4): the chain gearbox -> motor -> inverter
 * against hand values, the wheel envelope, idle with and without a decoupler.
 */
#include "check.h"
#include "dt.h"

#include <string.h>

static const double R_W = 0.36;
static const inv_params IGBT = {INV_IGBT, 0.8, 0.001, 0.9,   0.0008, 0.040,
                                0.008,    400, 450,   10000, 30,     0};

static dt_spec poly_drivetrain(void)
{
    dt_spec s = {.motor = {.tech = MOT_PMSM,
                           .ratings = {200, 80000, 16000 * 2 * EV_PI / 60, 100, 40000, 1.0},
                           .kind = MOT_LOSS_POLYNOMIAL,
                           .dc_voltage_v = 356.16,
                           .poly = {.n = 3, .i = {0, 1, 0}, .j = {0, 0, 2}, .k = {150, 0.5, 0.02}}},
                 .inverter = {.model = INV_CONSTANT, .efficiency = 0.97},
                 .gearbox = {9.0, 0.98, 0.04, 3.5e-5, false, 0.005},
                 .wheel_radius_m = R_W};
    return s;
}

static void the_chain_gives_the_hand_computed_loss(void)
{
    const dt_spec s = poly_drivetrain();
    dt_model *d = dt_model_create(&s, NULL);
    const double v = 20.0, tw = 900.0, ww = v / R_W, wm = 9 * ww;
    const double spin = 0.04 + 3.5e-5 * wm;
    const double tm = tw / (9 * 0.98) + spin;
    const double p_mot = 150 + 0.5 * wm + 0.02 * tm * tm;
    const double p_inv = (tm * wm + p_mot) * (1 / 0.97 - 1);
    const double p_gbx = tm * wm - tw * ww;
    dt_point p;
    CHECK(dt_eval(d, v, tw, DT_ACTIVE, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.motor_torque_nm, tm, 1e-14);
    CHECK_NEAR_REL(p.motor_w, p_mot, 1e-12);
    CHECK_NEAR_REL(p.inverter_w, p_inv, 1e-12);
    CHECK_NEAR_REL(p.gearbox_w, p_gbx, 1e-12);
    CHECK_NEAR_REL(p.power_elec_w, tw * ww + p_mot + p_inv + p_gbx, 1e-12);
    /* regenerating: the electrical power is what is left after the losses */
    CHECK(dt_eval(d, v, -900.0, DT_ACTIVE, &p, NULL) == EV_OK);
    CHECK(p.power_elec_w < 0.0 && -p.power_elec_w < 900.0 * ww);
    CHECK_NEAR_REL(p.power_elec_w, -900.0 * ww + p.loss_w, 1e-12);
    dt_model_free(d);
}

static void an_ideal_drivetrain_passes_the_polynomial_through(void)
{
    dt_spec s = poly_drivetrain();
    s.inverter.model = INV_IDEAL;
    s.gearbox = (gbx_params){1.0, 1.0, 0.0, 0.0, false, 0.0};
    dt_model *d = dt_model_create(&s, NULL);
    dt_point p;
    const double v = 30.0, w = v / R_W;
    CHECK(dt_eval(d, v, -150.0, DT_ACTIVE, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.loss_w, 150 + 0.5 * w + 0.02 * 150 * 150, 1e-14);
    CHECK(p.gearbox_w == 0.0 && p.inverter_w == 0.0);
    dt_model_free(d);
}

static void wheel_envelope_is_the_motor_envelope_through_the_gearbox(void)
{
    const dt_spec s = poly_drivetrain();
    dt_model *d = dt_model_create(&s, NULL);
    const double v = 10.0, wm = 9 * v / R_W, spin = 0.04 + 3.5e-5 * wm;
    CHECK_NEAR_REL(dt_wheel_torque_max_nm(d, v), (200 - spin) * 0.98 * 9, 1e-14);
    CHECK_NEAR_REL(dt_wheel_torque_min_nm(d, v), (200 + spin) * 9 / 0.98, 1e-14);
    CHECK_NEAR_REL(dt_speed_max_m_s(d), 16000 * 2 * EV_PI / 60 * R_W / 9, 1e-14);
    CHECK(dt_wheel_torque_max_nm(d, dt_speed_max_m_s(d)) == 0.0);
    dt_point p;
    CHECK(dt_eval(d, v, dt_wheel_torque_max_nm(d, v) * 1.001, DT_ACTIVE, &p, NULL) == EV_ERANGE);
    CHECK(dt_eval(d, -1.0, 0.0, DT_ACTIVE, &p, NULL) == EV_ERANGE);
    CHECK(dt_eval(d, dt_speed_max_m_s(d) * 1.01, 0.0, DT_IDLE, &p, NULL) == EV_ERANGE);
    dt_model_free(d);
}

static void idle_with_a_decoupler_costs_only_the_gearbox_spin(void)
{
    dt_spec s = poly_drivetrain();
    s.motor.kind = MOT_LOSS_PHYSICAL;
    s.inverter =
        (inv_params){INV_IGBT, 0.8, 0.001, 0.9, 0.0008, 0.040, 0.008, 400, 450, 10000, 30, 0};
    dt_model *d = dt_model_create(&s, NULL);
    const double v = 25.0, wm = 9 * v / R_W;
    dt_point p;
    CHECK(dt_eval(d, v, 0.0, DT_IDLE, &p, NULL) == EV_OK);
    CHECK_NEAR_REL(p.gearbox_w, (0.04 + 3.5e-5 * wm) * wm, 1e-12);
    CHECK(p.motor_w > 0.0); /* magnets still induce iron loss */
    CHECK_NEAR_REL(p.loss_w, p.motor_w + p.inverter_w + p.gearbox_w, 1e-15);
    CHECK_NEAR_REL(p.power_elec_w, p.loss_w, 1e-15);
    dt_model_free(d);
    s.gearbox.decoupler = GBX_DECOUPLER_MOTOR_SIDE;
    d = dt_model_create(&s, NULL);
    CHECK(dt_eval(d, v, 0.0, DT_IDLE, &p, NULL) == EV_OK);
    CHECK(p.motor_w == 0.0 && p.inverter_w == 0.0);
    CHECK_NEAR_REL(p.loss_w, (0.04 + 3.5e-5 * wm) * wm, 1e-12);
    dt_model_free(d);
    /* a wheel-side disconnect stops the gearbox too: an idle drivetrain costs nothing */
    s.gearbox.decoupler = GBX_DECOUPLER_WHEEL_SIDE;
    d = dt_model_create(&s, NULL);
    CHECK(dt_eval(d, v, 0.0, DT_IDLE, &p, NULL) == EV_OK);
    CHECK(p.motor_w == 0.0 && p.inverter_w == 0.0 && p.gearbox_w == 0.0 && p.loss_w == 0.0);
    dt_model_free(d);
}

static void pmsm_idle_switches_the_inverter_on_above_the_back_emf_speed(void)
{
    dt_spec s = poly_drivetrain();
    s.motor.kind = MOT_LOSS_PHYSICAL;
    s.inverter = IGBT;
    dt_model *d = dt_model_create(&s, NULL);
    const mot_physical *ph = mot_model_physical(dt_model_motor(d));
    const double w_emf = 356.16 / sqrt(3.0) / (ph->pole_pairs * ph->psi_m_wb);
    const double v_emf = w_emf * R_W / 9;
    dt_point lo, hi;
    CHECK(dt_eval(d, 0.8 * v_emf, 0.0, DT_IDLE, &lo, NULL) == EV_OK);
    CHECK(dt_eval(d, 0.5 * (v_emf + dt_speed_max_m_s(d)), 0.0, DT_IDLE, &hi, NULL) == EV_OK);
    CHECK(lo.inverter_w == 0.0);
    CHECK(hi.inverter_w > 30.0); /* standby plus the field-weakening current */
    dt_model_free(d);
}

/* The IM chooses its flux with the inverter's loss counted (MOT_IM in a drivetrain): against
 * the same machine choosing for the motor's loss alone, and the inverter costed at that choice
 * by hand (inv_loss_eval), the sum of the two is never higher and somewhere lower, and the
 * motor's own loss never lower (it was what the motor-only choice minimised). */
static void im_flux_minimises_motor_plus_inverter_loss(void)
{
    dt_spec s = poly_drivetrain();
    s.motor.tech = MOT_IM;
    s.motor.kind = MOT_LOSS_PHYSICAL;
    s.motor.ratings.max_speed_rad_s = 15000 * 2 * EV_PI / 60;
    s.inverter = IGBT;
    dt_model *d = dt_model_create(&s, NULL);
    mot_model *alone = mot_model_create(&s.motor, NULL); /* no drive loss: the motor's own */
    CHECK(d && alone);
    int lower = 0, worse = 0, n = 0;
    /* at the nodes of the motor's table (121 speeds to w_max, 60 torque steps to T_peak), where
     * the choice was made; between nodes both are bilinear interpolations */
    const double w_max = s.motor.ratings.max_speed_rad_s, t_peak = s.motor.ratings.peak_torque_nm;
    for (int i = 4; i <= 60; i += 4)
        for (int j = 1; j <= 8; j++) {
            const double w = w_max * i / 120.0, t = t_peak * j / 60.0; /* light load */
            mot_point a, b;
            if (mot_eval(alone, w, t, &a, NULL) != EV_OK ||
                mot_eval(dt_model_motor(d), w, t, &b, NULL) != EV_OK)
                continue;
            const inv_point pa = {a.current_peak_a, fmin(a.modulation_index, 1.2),
                                  fmax(-1.0, fmin(1.0, a.power_factor)), 356.16, 0.0};
            const inv_point pb = {b.current_peak_a, fmin(b.modulation_index, 1.2),
                                  fmax(-1.0, fmin(1.0, b.power_factor)), 356.16, 0.0};
            double ia = 0.0, ib = 0.0;
            CHECK(inv_loss_eval(&IGBT, &pa, &ia, NULL) == EV_OK);
            CHECK(inv_loss_eval(&IGBT, &pb, &ib, NULL) == EV_OK);
            n++;
            worse += b.loss_w + ib > a.loss_w + ia + 1e-6 * (a.loss_w + ia) + 1e-3;
            lower += b.loss_w + ib < a.loss_w + ia - 1.0;
            CHECK(b.loss_w >= a.loss_w - 1e-6 * a.loss_w - 1e-3);
        }
    printf("  IM flux with the inverter counted: %d of %d light-load points lower by > 1 W, %d "
           "worse\n",
           lower, n, worse);
    CHECK(n > 40 && worse == 0 && lower > 0);
    mot_model_free(alone);
    dt_model_free(d);
}

/* The DC link at the terminal voltage (dt_eval_at): an inverter with switching loss only loses
 * in proportion to the DC voltage (E_sw (I / pi I_ref) (V / V_ref) f_sw per switch pair), the
 * motor the same at any link voltage; 0 or less means the model's own voltage. */
static void the_dc_link_voltage_scales_the_switching_loss(void)
{
    dt_spec s = poly_drivetrain();
    s.inverter = (inv_params){INV_IGBT, 0, 0, 0, 0, 0.040, 0.008, 400, 450, 10000, 0, 0};
    dt_model *d = dt_model_create(&s, NULL);
    dt_point own, lo, hi;
    CHECK(dt_eval(d, 15.0, 400.0, DT_ACTIVE, &own, NULL) == EV_OK);
    CHECK(dt_eval_at(d, 15.0, 400.0, DT_ACTIVE, 0.0, &lo, NULL) == EV_OK);
    CHECK(lo.inverter_w == own.inverter_w);
    CHECK(dt_eval_at(d, 15.0, 400.0, DT_ACTIVE, 0.75 * s.motor.dc_voltage_v, &lo, NULL) == EV_OK);
    CHECK(dt_eval_at(d, 15.0, 400.0, DT_ACTIVE, 1.1 * s.motor.dc_voltage_v, &hi, NULL) == EV_OK);
    CHECK(own.inverter_w > 0.0);
    CHECK_NEAR_REL(lo.inverter_w, 0.75 * own.inverter_w, 1e-12);
    CHECK_NEAR_REL(hi.inverter_w, 1.1 * own.inverter_w, 1e-12);
    CHECK(lo.motor_w == own.motor_w && hi.motor_w == own.motor_w);
    dt_model_free(d);
}

/* dt_eval_row_loss's two halves (dt_eval_row_half, then dt_eval_half_dc on that half) give
 * what dt_eval_at gives, bit for bit, at any DC link and from one half for several links: what
 * the strategies stepped together share (alloc_rows). The DC half is also worked out by hand:
 * the bridge's loss (inv_loss_eval) at the whole point's current, its modulation index scaled by
 * the model's over the link's voltage (at most 1.2), its power factor, and the link's voltage,
 * nothing where the inverter is off; then P_elec = T_w w_w + the three losses (idle: the
 * losses). Active and idle, with and without a motor-side decoupler. */
static void one_motor_half_serves_every_dc_link(void)
{
    for (int dec = 0; dec < 2; dec++) {
        dt_spec s = poly_drivetrain();
        s.motor.kind = MOT_LOSS_PHYSICAL;
        s.inverter = IGBT;
        s.gearbox.decoupler = dec ? GBX_DECOUPLER_MOTOR_SIDE : GBX_DECOUPLER_NONE;
        dt_model *d = dt_model_create(&s, NULL);
        CHECK(d != NULL);
        int n = 0;
        for (double v = 0.0; v < dt_speed_max_m_s(d); v += 3.7) {
            dt_row row;
            dt_row_at(d, v, &row);
            for (double f = -0.9; f <= 0.95; f += 0.15) {
                const double tw = f > 0.0 ? f * row.wheel_max_nm : f * row.wheel_min_nm;
                const dt_mode m = fabs(f) < 1e-9 ? DT_IDLE : DT_ACTIVE;
                const double t = m == DT_IDLE ? 0.0 : tw;
                dt_half half;
                if (dt_eval_row_half(&row, t, m, &half, NULL) != EV_OK)
                    continue;
                for (int k = 0; k < 3; k++) {
                    const double dc_v = (0.8 + 0.15 * k) * s.motor.dc_voltage_v;
                    dt_point whole;
                    dt_loss dc;
                    CHECK(dt_eval_at(d, v, t, m, dc_v, &whole, NULL) == EV_OK);
                    CHECK(dt_eval_half_dc(&row, t, m, dc_v, &half, &dc, NULL) == EV_OK);
                    CHECK(dc.inverter_w == whole.inverter_w && dc.loss_w == whole.loss_w &&
                          dc.power_elec_w == whole.power_elec_w);
                    CHECK(half.inverter_active == whole.motor.inverter_active);
                    double inv = 0.0;
                    if (whole.motor.inverter_active) {
                        const double mi =
                            whole.motor.modulation_index * s.motor.dc_voltage_v / dc_v;
                        const inv_point ip = {whole.motor.current_peak_a, fmin(mi, 1.2),
                                              fmax(-1.0, fmin(1.0, whole.motor.power_factor)), dc_v,
                                              0.0};
                        CHECK(inv_loss_eval(&IGBT, &ip, &inv, NULL) == EV_OK);
                    }
                    const double loss = half.motor_w + inv + half.gearbox_w;
                    CHECK_NEAR_REL(dc.inverter_w, inv, 1e-12);
                    CHECK_NEAR_REL(dc.loss_w, loss, 1e-12);
                    CHECK_NEAR_REL(dc.power_elec_w,
                                   m == DT_IDLE ? loss : t * row.wheel_speed_rad_s + loss, 1e-12);
                    CHECK(half.motor_w == whole.motor_w && half.gearbox_w == whole.gearbox_w);
                    n++;
                }
            }
        }
        CHECK(n > 100);
        dt_model_free(d);
    }
}

/* dt_eval_row_loss is dt_eval_row's arithmetic without the operating point's other fields:
 * the same status and the same bits, in and out of the envelope, for every kind of motor loss
 * and of inverter, idle and active, at several DC links. */
static void the_loss_alone_is_the_whole_points_loss(void)
{
    const mot_tech techs[] = {MOT_PMSM, MOT_IM, MOT_SRM};
    int n = 0, refused = 0, idles = 0;
    for (int c = 0; c < 7; c++) {
        dt_spec s = poly_drivetrain();
        if ((c >= 1 && c <= 3) || c >= 5) { /* 5, 6: a PMSM (its idle tabulated) */
            s.motor.kind = MOT_LOSS_PHYSICAL;
            s.motor.tech = c >= 5 ? MOT_PMSM : techs[c - 1];
        }
        /* the polynomial motor and a PMSM twice: both inverters */
        s.inverter = c == 4 || c == 6 ? s.inverter : IGBT;
        if (c == 0)
            s.gearbox.decoupler = GBX_DECOUPLER_MOTOR_SIDE;
        if (c == 5)
            s.gearbox.decoupler = GBX_DECOUPLER_WHEEL_SIDE;
        dt_model *d = dt_model_create(&s, NULL);
        CHECK(d != NULL);
        for (double v = 0.0; v < 1.02 * dt_speed_max_m_s(d); v += 2.9) {
            dt_row row;
            dt_row_at(d, fmin(v, dt_speed_max_m_s(d)), &row);
            row.speed_m_s = v; /* beyond the limit too: the same refusal */
            for (double f = -1.1; f <= 1.1; f += 0.1) {
                const double tw = f > 0.0 ? f * row.wheel_max_nm : f * row.wheel_min_nm;
                const dt_mode m = fabs(f) < 1e-9 ? DT_IDLE : DT_ACTIVE;
                const double t = m == DT_IDLE ? 0.0 : tw;
                for (int k = 0; k < 3; k++) {
                    const double dc_v = k == 0 ? 0.0 : (0.75 + 0.25 * k) * s.motor.dc_voltage_v;
                    dt_point whole;
                    dt_loss lean;
                    ev_err e1 = {0}, e2 = {0};
                    const ev_status a = dt_eval_row(&row, t, m, dc_v, &whole, &e1);
                    const ev_status b = dt_eval_row_loss(&row, t, m, dc_v, &lean, &e2);
                    CHECK(a == b);
                    if (m == DT_IDLE && k == 0) { /* dt_idle_loss: dt_eval idling */
                        dt_point p;
                        dt_loss l;
                        CHECK(dt_eval(d, v, 0.0, DT_IDLE, &p, NULL) == EV_OK &&
                              dt_idle_loss(d, v, &l, NULL) == EV_OK);
                        CHECK(memcmp(&l.loss_w, &p.loss_w, sizeof(double)) == 0 &&
                              memcmp(&l.power_elec_w, &p.power_elec_w, sizeof(double)) == 0 &&
                              memcmp(&l.inverter_w, &p.inverter_w, sizeof(double)) == 0);
                        idles++;
                    }
                    if (a != EV_OK) {
                        CHECK(strcmp(e1.field, e2.field) == 0);
                        refused++;
                        continue;
                    }
                    CHECK(memcmp(&lean.power_elec_w, &whole.power_elec_w, sizeof(double)) == 0);
                    CHECK(memcmp(&lean.loss_w, &whole.loss_w, sizeof(double)) == 0);
                    CHECK(memcmp(&lean.motor_w, &whole.motor_w, sizeof(double)) == 0);
                    CHECK(memcmp(&lean.inverter_w, &whole.inverter_w, sizeof(double)) == 0);
                    CHECK(memcmp(&lean.gearbox_w, &whole.gearbox_w, sizeof(double)) == 0);
                    n++;
                }
            }
        }
        for (int k = 0; k < 2; k++) { /* beyond the speed range: refused as dt_eval refuses */
            const double v = k == 0 ? -1.0 : 1.01 * dt_speed_max_m_s(d);
            dt_point p;
            dt_loss l;
            ev_err e3 = {0}, e4 = {0};
            CHECK(dt_eval(d, v, 0.0, DT_IDLE, &p, &e3) == EV_ERANGE);
            CHECK(dt_idle_loss(d, v, &l, &e4) == EV_ERANGE && strcmp(e3.field, e4.field) == 0);
        }
        dt_model_free(d);
    }
    CHECK(n > 1000 && refused > 100 && idles > 100);
}

int main(void)
{
    the_loss_alone_is_the_whole_points_loss();
    one_motor_half_serves_every_dc_link();
    the_dc_link_voltage_scales_the_switching_loss();
    im_flux_minimises_motor_plus_inverter_loss();
    the_chain_gives_the_hand_computed_loss();
    an_ideal_drivetrain_passes_the_polynomial_through();
    wheel_envelope_is_the_motor_envelope_through_the_gearbox();
    idle_with_a_decoupler_costs_only_the_gearbox_spin();
    pmsm_idle_switches_the_inverter_on_above_the_back_emf_speed();
    return CHECK_DONE();
}
