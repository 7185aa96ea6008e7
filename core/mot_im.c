/*
 * mot_im.c - induction machine (MODEL.md 2.1): rotor-flux-oriented steady state, the flux level
 * chosen per operating point to minimise the loss within the voltage and current limits;
 * stator and rotor copper, iron, mechanical. Idle: de-fluxed, mechanical loss only.
 * Units: SI. Thread-safety: pure.
 */
#include "ev_num.h"
#include "mot_tech.h"

#include <math.h>
#include <stddef.h>

static const mot_design_budget budget = {0.035, 0.030, 0.016, 0.006};

/* ---------- induction machine: rotor-flux orientation, loss-minimising flux ---------- */

typedef struct im_ctx {
    const mot_physical *ph;
    double w_m, t_em, dc_voltage_v;
    const mot_spec *spec; /* its drive_loss_w, if any, joins the objective */
} im_ctx;

typedef struct im_state {
    double i_d, i_q, w_e, v_d, v_q, copper, rotor, iron;
} im_state;

static void im_state_at(const im_ctx *c, double i_d, im_state *s)
{
    const mot_physical *ph = c->ph;
    const double lm2_lr = ph->l_m_h * ph->l_m_h / ph->l_r_h;
    const double sigma_ls = ph->l_s_h - lm2_lr;
    s->i_d = i_d;
    s->i_q = c->t_em / (1.5 * ph->pole_pairs * lm2_lr * i_d);
    s->w_e = ph->pole_pairs * c->w_m + ph->r_r_ohm / ph->l_r_h * s->i_q / i_d;
    s->v_d = ph->r_s_ohm * i_d - s->w_e * sigma_ls * s->i_q;
    s->v_q = ph->r_s_ohm * s->i_q + s->w_e * ph->l_s_h * i_d;
    const double kr = ph->l_m_h / ph->l_r_h;
    s->copper = 1.5 * ph->r_s_ohm * (i_d * i_d + s->i_q * s->i_q);
    s->rotor = 1.5 * ph->r_r_ohm * kr * kr * s->i_q * s->i_q;
    s->iron = mot_iron_loss_w(ph, s->w_e, ph->l_m_h * i_d);
}

/* Loss at log(i_d), with a steep penalty outside the voltage and current limits. */
static double im_objective(const void *ctx, double log_id)
{
    const im_ctx *c = ctx;
    im_state s;
    im_state_at(c, exp(log_id), &s);
    const double v = ev_norm(s.v_d, s.v_q) / c->ph->v_max_v - 1.0;
    const double i = ev_norm(s.i_d, s.i_q) / c->ph->i_max_a - 1.0;
    const double scale = 1e3 * c->ph->v_max_v * c->ph->i_max_a;
    double drive = 0.0;
    if (c->spec && c->spec->drive_loss_w) { /* the inverter's loss at this current */
        mot_point p = {.feasible = true};   /* mot_dq_point narrows what it is given */
        mot_dq_point(c->ph, s.i_d, s.i_q, s.v_d, s.v_q, c->dc_voltage_v, &p);
        p.inverter_active = true;
        const double motor = s.copper + s.rotor + s.iron;
        drive = c->spec->drive_loss_w(c->spec->drive_loss_ctx, &p, c->t_em * c->w_m + motor);
    }
    return s.copper + s.rotor + s.iron + drive +
           scale * (ev_fmax(v, 0.0) * ev_fmax(v, 0.0) + ev_fmax(i, 0.0) * ev_fmax(i, 0.0));
}

/* Friction torque: what the electromagnetic torque exceeds the shaft torque by (im_solve). */
static double im_torque_shift(const mot_model *m, double w)
{
    return w > 0.0 ? mot_mech_loss_w(&m->phys, w) / w : 0.0;
}

/* im_solve's hint (MOT_HINT_N): [0] the last node's log i_d, [1] 1 where known, [2] and [3]
 * the one before's; the row's first node's log i_d and 1 where known, for the next row; the last
 * node's electromagnetic torque. */
enum { H_ROW_X = 4, H_ROW_KNOWN = 5, H_T_EM = 6 };
_Static_assert(H_T_EM < MOT_HINT_N, "im_solve's hint fits");

/* A row's start: only the last row's first node is kept. */
static void im_next_row(double *hint)
{
    const double x = hint[H_ROW_X], known = hint[H_ROW_KNOWN];
    for (int k = 0; k < MOT_HINT_N; k++)
        hint[k] = 0.0;
    hint[H_ROW_X] = x;
    hint[H_ROW_KNOWN] = known;
}

static void im_solve(const mot_model *m, double w, double torque_nm, double *hint, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    im_ctx c = {ph, w, torque_nm, m->spec.dc_voltage_v, &m->spec};
    im_state s = {0};
    const double p_mech = mot_mech_loss_w(ph, w);
    /* Friction is a torque on the rotor; the stator iron loss (at the supply frequency, which
     * is the slip frequency at standstill) is supplied electrically. */
    c.t_em = torque_nm + im_torque_shift(m, w); /* p_mech / w */
    const double lo = log(0.01 * ph->i_d_rated_a), hi = log(ph->i_d_rated_a);
    /* From a nearby point's flux (hint: log i_d, 1; the one before it, 1), successive
     * parabolas first (ev_min_near: the smooth loss near its minimum); where they cannot tell,
     * Brent (parabolic steps on the smooth loss, golden ones at the limits' kinks) within
     * +-0.1 of the hint, the whole range when the minimum lies on that bracket's edge */
    double x = lo;
    if (fabs(c.t_em) > 0.0) {
        bool done = false;
        const bool first = hint && hint[1] != 1.0; /* a row's first node: no neighbour yet */
        double from = 0.0, centre = 0.0, h = 0.0;  /* the parabolas' start and first step */
        if (hint && hint[1] == 1.0) {
            /* the last two nodes' fluxes (hint[2], hint[3]: the one before, where known) say
             * where this one's is, to a fraction of their step: successive parabolas from there
             * (most nodes: about five evaluations, against fifteen of a bracketing search); with
             * one node known (a row's second), the square-root law: below the limits the
             * loss-minimising i_d grows as the root of the torque (T ~ i_d i_q, copper losses
             * balanced) */
            const double ratio = c.t_em / hint[H_T_EM];
            const double step = hint[3] == 1.0                   ? hint[0] - hint[2]
                                : ratio > 0.0 && isfinite(ratio) ? 0.5 * log(ratio)
                                                                 : 0.0;
            /* the parabolas' first step a fifth of the predicted one: the prediction is good
             * to a fraction of its step (a full step: about 6 % more evaluations, and 46
             * against 27 nodes a build to the bracket below) */
            h = ev_fmax(2e-3, 0.2 * fabs(step));
            centre = hint[0];
            from = hint[0] + step;
        } else if (first && hint[H_ROW_KNOWN] == 1.0) {
            /* the last row's first node's flux: the same torque node a speed step away */
            h = 1e-2;
            centre = from = hint[H_ROW_X];
        }
        if (h > 0.0) {
            double fx;
            done = ev_min_near(im_objective, &c, from, h, 4.0 * h, lo, hi, 1e-6, &x, &fx);
            if (!done) {
                const double a = ev_fmax(lo, centre - 0.1), b = ev_fmin(hi, centre + 0.1);
                x = ev_brent_min(im_objective, &c, a, b, 1e-6, NULL);
                done = (x - a > 1e-6 || a == lo) && (b - x > 1e-6 || b == hi);
            }
        }
        if (!done)
            x = ev_brent_min(im_objective, &c, lo, hi, 1e-6, NULL);
        if (first) {
            hint[H_ROW_X] = x;
            hint[H_ROW_KNOWN] = 1.0;
        }
        if (hint) {
            hint[2] = hint[0];
            hint[3] = hint[1];
            hint[0] = x;
            hint[1] = 1.0;
            hint[H_T_EM] = c.t_em;
        }
    }
    im_state_at(&c, exp(x), &s);
    out->copper_w = s.copper + s.rotor;
    out->iron_w = s.iron;
    out->mech_w = p_mech;
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    out->feasible = ev_norm(s.v_d, s.v_q) <= ph->v_max_v * (1.0 + 1e-6);
    mot_dq_point(ph, s.i_d, s.i_q, s.v_d, s.v_q, m->spec.dc_voltage_v, out);
}

/* Induction machine: 2 pole pairs, leakage 3 % on each side, rated magnetising current 30 %
 * of I_max, scaled so that peak torque at I_max meets design_v times the voltage limit at base
 * speed. */
static void derive_im(mot_model *m, double design_v)
{
    mot_physical *ph = &m->phys;
    const mot_ratings *r = &m->spec.ratings;
    mot_derive_mech(m, budget.mech);
    const double leak = 0.03, id_pu = 0.30, iq_pu = sqrt(1.0 - id_pu * id_pu);
    ph->pole_pairs = 2;
    /* Per unit current (I_max = 1 A): inductances and resistances that give the ratings. */
    mot_physical pu = {.pole_pairs = 2, .i_max_a = 1.0, .i_d_rated_a = id_pu, .v_max_v = 1.0};
    pu.l_m_h = r->peak_torque_nm * (1.0 + leak) / (1.5 * pu.pole_pairs * id_pu * iq_pu);
    pu.l_s_h = pu.l_r_h = (1.0 + leak) * pu.l_m_h;
    pu.r_s_ohm = budget.copper * r->peak_power_w / 1.5;
    pu.r_r_ohm = budget.rotor_copper * r->peak_power_w /
                 (1.5 * iq_pu * iq_pu / ((1.0 + leak) * (1.0 + leak)));
    const im_ctx c = {&pu, m->base_speed_rad_s, r->peak_torque_nm, m->spec.dc_voltage_v, NULL};
    im_state s;
    im_state_at(&c, id_pu, &s);
    /* Everything scales with 1 / I_max: |v| = |v_1| / I_max. */
    const double scale = hypot(s.v_d, s.v_q) / (design_v * ph->v_max_v);
    ph->i_max_a = scale;
    ph->i_d_rated_a = id_pu * scale;
    ph->l_m_h = pu.l_m_h / (scale * scale);
    ph->l_s_h = ph->l_r_h = pu.l_s_h / (scale * scale);
    ph->r_s_ohm = pu.r_s_ohm / (scale * scale);
    ph->r_r_ohm = pu.r_r_ohm / (scale * scale);
    const double psi0 = ph->l_m_h * ph->i_d_rated_a;
    const double f_b = fabs(s.w_e) / (2.0 * EV_PI);
    ph->k_h = 0.5 * budget.iron * r->peak_power_w / (f_b * psi0 * psi0);
    ph->k_e = 0.5 * budget.iron * r->peak_power_w / (f_b * f_b * psi0 * psi0);
    ph->i_max_a *= MOT_CURRENT_MARGIN;
}

static const mot_param_desc params[] = {
    {"stator_resistance_ohm", offsetof(mot_physical, r_s_ohm), true},
    {"rotor_resistance_ohm", offsetof(mot_physical, r_r_ohm), true},
    {"magnetizing_inductance_h", offsetof(mot_physical, l_m_h), true},
    {"stator_inductance_h", offsetof(mot_physical, l_s_h), true},
    {"rotor_inductance_h", offsetof(mot_physical, l_r_h), true},
    {"rated_magnetizing_current_a", offsetof(mot_physical, i_d_rated_a), true},
    {"iron_hysteresis_w_per_hz_wb2", offsetof(mot_physical, k_h), false},
    {"iron_eddy_w_per_hz2_wb2", offsetof(mot_physical, k_e), false},
    {"friction_nm_s_per_rad", offsetof(mot_physical, c1_nm_s_rad), false},
    {"windage_nm_s3_per_rad3", offsetof(mot_physical, c3_nm_s3_rad3), false},
};

const mot_tech_ops mot_im_ops = {
    .derive = derive_im,
    .solve = im_solve,
    .next_row = im_next_row,
    .idle = mot_idle_unexcited,
    .torque_shift = im_torque_shift,
    .tabulated = true,
    .n_speed = 61, /* p99 3.7e-3; 121 x 121 gave 2.6e-3 at four times the build (test_mot) */
    .n_half = 30,
    .drive_from_squares = true,
    .idle_tabulated = false,
    .params = params,
    .n_params = sizeof params / sizeof params[0],
};
