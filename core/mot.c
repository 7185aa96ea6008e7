/*
 * mot.c - motor envelope and loss models (MODEL.md 2.1): polynomial, measured tables and the
 * physical PMSM / induction / switched-reluctance models, tabulated on a fine grid.
 * Units: SI. Thread-safety: pure; models are immutable once created.
 */
#include "mot.h"

#include "ev_num.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PHYS_N_SPEED  121 /* tabulation grid of a physical model: speeds 0..w_max */
#define PHYS_N_HALF   60  /* torque points on each side of zero */
#define M_MAX_SVPWM   1.1547005383792515 /* 2 / sqrt(3): peak phase voltage V_dc / sqrt(3) */
#define VOLTAGE_USE   0.95 /* share of V_dc / sqrt(3) the current control may use */
#define EST_PF        0.85 /* power factor assumed for table and polynomial motors */

/* Loss budgets of the derived physical designs, as shares of the peak power: copper at peak
 * torque, iron at base speed and rated flux, mechanical at maximum speed. Chosen so that the
 * peak efficiencies fall in MODEL.md's ranges (docs/drivetrain.md gives the figures). */
typedef struct design_budget {
    double copper, rotor_copper, iron, mech;
} design_budget;
static const design_budget budget_pmsm = {0.055, 0.0, 0.015, 0.005};
static const design_budget budget_im = {0.035, 0.030, 0.016, 0.006};
static const design_budget budget_srm = {0.070, 0.0, 0.035, 0.006};

struct mot_model {
    mot_spec spec;
    mot_physical phys;
    double base_speed_rad_s;
    double est_current_max_a;     /* table/polynomial: inverter current at the envelope */
    /* a table: measured (MOT_LOSS_TABLE) or tabulated physical model */
    size_t nw, nt;
    double *w, *t;                /* axes */
    double *loss, *cu, *fe, *mech, *cur, *mod, *pf; /* [nw * nt]; cu.. only for physical */
    double *idle_loss;            /* [nw] */
    mot_point *idle;              /* [nw] physical idle points */
    bool uniform;                 /* physical grids: index by division */
    int n_neg;                    /* torque points below zero (uniform grids) */
};

/* ---------- envelope ---------- */

double mot_torque_max_nm(const mot_model *m, double speed_rad_s)
{
    const mot_ratings *r = &m->spec.ratings;
    const double w = fabs(speed_rad_s);
    if (w >= r->max_speed_rad_s)
        return 0.0;
    return w * r->peak_torque_nm > r->peak_power_w ? r->peak_power_w / w : r->peak_torque_nm;
}

double mot_torque_min_nm(const mot_model *m, double speed_rad_s)
{
    return m->spec.ratings.generating_scale * mot_torque_max_nm(m, speed_rad_s);
}

/* ---------- small numerics ---------- */

static double mech_loss_w(const mot_physical *ph, double w)
{
    return (ph->c1_nm_s_rad * w + ph->c3_nm_s3_rad3 * w * w * w) * w;
}

static double iron_loss_w(const mot_physical *ph, double w_e, double psi)
{
    const double f = fabs(w_e) / (2.0 * EV_PI);
    return (ph->k_h * f + ph->k_e * f * f) * psi * psi;
}

/* ---------- PMSM: dq model, MTPA and field weakening ---------- */

typedef struct pmsm_ctx {
    const mot_physical *ph;
    double w_e;   /* electrical speed */
    double t_em;  /* electromagnetic torque */
} pmsm_ctx;

static double pmsm_iq(const pmsm_ctx *c, double i_d)
{
    const mot_physical *ph = c->ph;
    return c->t_em / (1.5 * ph->pole_pairs * (ph->psi_m_wb + (ph->l_d_h - ph->l_q_h) * i_d));
}

static double pmsm_current_sq(const void *ctx, double i_d)
{
    const double i_q = pmsm_iq(ctx, i_d);
    return i_d * i_d + i_q * i_q;
}

static void pmsm_voltage(const pmsm_ctx *c, double i_d, double i_q, double *v_d, double *v_q)
{
    const mot_physical *ph = c->ph;
    *v_d = ph->r_s_ohm * i_d - c->w_e * ph->l_q_h * i_q;
    *v_q = ph->r_s_ohm * i_q + c->w_e * (ph->l_d_h * i_d + ph->psi_m_wb);
}

static double pmsm_voltage_sq(const void *ctx, double i_d)
{
    double v_d, v_q;
    pmsm_voltage(ctx, i_d, pmsm_iq(ctx, i_d), &v_d, &v_q);
    return v_d * v_d + v_q * v_q;
}

static double pmsm_voltage_excess(const void *ctx, double i_d)
{
    const pmsm_ctx *c = ctx;
    return pmsm_voltage_sq(ctx, i_d) - c->ph->v_max_v * c->ph->v_max_v;
}

/* d-axis current: MTPA, or the least field weakening that meets the voltage limit. */
static double pmsm_id(const pmsm_ctx *c, bool *feasible)
{
    const double i_lim = 1.5 * c->ph->i_max_a;
    const double tol = 1e-9 * c->ph->i_max_a;
    const double i_mtpa = ev_golden_min(pmsm_current_sq, c, -i_lim, 0.0, tol);
    *feasible = true;
    if (pmsm_voltage_excess(c, i_mtpa) <= 0.0)
        return i_mtpa;
    const double i_mtpv = ev_golden_min(pmsm_voltage_sq, c, -2.0 * i_lim, i_mtpa, tol);
    if (pmsm_voltage_excess(c, i_mtpv) > 0.0) {
        *feasible = false;
        return i_mtpv;
    }
    return ev_bisect(pmsm_voltage_excess, c, i_mtpv, i_mtpa, tol);
}

static void dq_point(const mot_physical *ph, double i_d, double i_q, double v_d, double v_q,
                     double dc_voltage_v, mot_point *out)
{
    const double i = hypot(i_d, i_q), v = hypot(v_d, v_q);
    out->current_peak_a = i;
    out->modulation_index = v / (0.5 * dc_voltage_v);
    out->power_factor = (i > 0.0 && v > 0.0) ? (v_d * i_d + v_q * i_q) / (v * i) : 1.0;
    out->inverter_active = true;
    out->feasible = out->feasible && i <= ph->i_max_a * (1.0 + 1e-6);
}

static void pmsm_solve(const mot_model *m, double w, double torque_nm, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    pmsm_ctx c = {ph, ph->pole_pairs * w, torque_nm};
    double i_d = 0.0, i_q = 0.0, p_fe = 0.0;
    bool feasible = true;
    const double p_mech = mech_loss_w(ph, w);
    for (int it = 0; it < 3; it++) { /* iron and friction torque add to the air-gap torque */
        c.t_em = torque_nm + (w > 0.0 ? (p_fe + p_mech) / w : 0.0);
        i_d = pmsm_id(&c, &feasible);
        i_q = pmsm_iq(&c, i_d);
        const double psi = hypot(ph->psi_m_wb + ph->l_d_h * i_d, ph->l_q_h * i_q);
        p_fe = iron_loss_w(ph, c.w_e, psi);
    }
    double v_d, v_q;
    pmsm_voltage(&c, i_d, i_q, &v_d, &v_q);
    out->copper_w = 1.5 * ph->r_s_ohm * (i_d * i_d + i_q * i_q);
    out->iron_w = p_fe;
    out->mech_w = p_mech;
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    out->feasible = feasible;
    dq_point(ph, i_d, i_q, v_d, v_q, m->spec.dc_voltage_v, out);
}

static double pmsm_idle_excess(const void *ctx, double i_d)
{
    const pmsm_ctx *c = ctx;
    const double v_d = c->ph->r_s_ohm * i_d;
    const double v_q = c->w_e * (c->ph->l_d_h * i_d + c->ph->psi_m_wb);
    return v_d * v_d + v_q * v_q - c->ph->v_max_v * c->ph->v_max_v;
}

/* Idle PMSM: gates off while the back-EMF stays below the DC link (V_dc / sqrt(3) peak phase);
 * above, the inverter must inject d-axis current to hold the voltage. */
static void pmsm_idle(const mot_model *m, double w, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    const pmsm_ctx c = {ph, ph->pole_pairs * w, 0.0};
    memset(out, 0, sizeof *out);
    out->mech_w = mech_loss_w(ph, w);
    out->feasible = true;
    out->power_factor = 1.0;
    if (c.w_e * ph->psi_m_wb <= m->spec.dc_voltage_v / sqrt(3.0)) {
        out->iron_w = iron_loss_w(ph, c.w_e, ph->psi_m_wb);
        out->loss_w = out->iron_w + out->mech_w;
        return;
    }
    /* The root between the characteristic current -psi_m / L_d (voltage minimum) and 0. */
    const double i_d = ev_bisect(pmsm_idle_excess, &c, -ph->psi_m_wb / ph->l_d_h, 0.0,
                              1e-9 * ph->i_max_a);
    out->copper_w = 1.5 * ph->r_s_ohm * i_d * i_d;
    out->iron_w = iron_loss_w(ph, c.w_e, ph->psi_m_wb + ph->l_d_h * i_d);
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    dq_point(ph, i_d, 0.0, ph->r_s_ohm * i_d, c.w_e * (ph->l_d_h * i_d + ph->psi_m_wb),
             m->spec.dc_voltage_v, out);
}

/* ---------- induction machine: rotor-flux orientation, loss-minimising flux ---------- */

typedef struct im_ctx {
    const mot_physical *ph;
    double w_m, t_em, dc_voltage_v;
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
    s->iron = iron_loss_w(ph, s->w_e, ph->l_m_h * i_d);
}

/* Loss at log(i_d), with a steep penalty outside the voltage and current limits. */
static double im_objective(const void *ctx, double log_id)
{
    const im_ctx *c = ctx;
    im_state s;
    im_state_at(c, exp(log_id), &s);
    const double v = hypot(s.v_d, s.v_q) / c->ph->v_max_v - 1.0;
    const double i = hypot(s.i_d, s.i_q) / c->ph->i_max_a - 1.0;
    const double scale = 1e3 * c->ph->v_max_v * c->ph->i_max_a;
    return s.copper + s.rotor + s.iron + scale * (fmax(v, 0.0) * fmax(v, 0.0) + fmax(i, 0.0) * fmax(i, 0.0));
}

static void im_solve(const mot_model *m, double w, double torque_nm, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    im_ctx c = {ph, w, torque_nm, m->spec.dc_voltage_v};
    im_state s = {0};
    const double p_mech = mech_loss_w(ph, w);
    /* Friction is a torque on the rotor; the stator iron loss (at the supply frequency, which
     * is the slip frequency at standstill) is supplied electrically. */
    c.t_em = torque_nm + (w > 0.0 ? p_mech / w : 0.0);
    const double lo = log(0.01 * ph->i_d_rated_a), hi = log(ph->i_d_rated_a);
    const double x = fabs(c.t_em) > 0.0 ? ev_golden_min(im_objective, &c, lo, hi, 1e-9) : lo;
    im_state_at(&c, exp(x), &s);
    out->copper_w = s.copper + s.rotor;
    out->iron_w = s.iron;
    out->mech_w = p_mech;
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    out->feasible = hypot(s.v_d, s.v_q) <= ph->v_max_v * (1.0 + 1e-6);
    dq_point(ph, s.i_d, s.i_q, s.v_d, s.v_q, m->spec.dc_voltage_v, out);
}

/* ---------- switched reluctance: scaled reference loss coefficients ---------- */

static void srm_solve(const mot_model *m, double w, double torque_nm, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    const mot_ratings *r = &m->spec.ratings;
    const double tau = fabs(torque_nm) / r->peak_torque_nm, n = w / ph->base_speed_rad_s;
    /* Current squared per unit: linear in torque while the poles are unsaturated (T ~ i^2),
     * quadratic once saturated (T ~ i); past base speed it rises with speed (phase advance). */
    const double tau_sat = 0.3;
    const double iota2 = tau * (tau + tau_sat) / (1.0 + tau_sat) * fmax(1.0, n);
    const double excitation = sqrt(tau); /* flux rises with the square root of torque */
    memset(out, 0, sizeof *out);
    out->copper_w = ph->srm_cu_w * (iota2 + 0.6 * iota2 * iota2) / 1.6;
    out->iron_w = ph->srm_fe_w * excitation * (0.4 * pow(n, 1.5) + 0.6 * pow(n, 2.2)) /
                  pow(fmax(1.0, n), 1.2);
    out->mech_w = mech_loss_w(ph, w);
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    out->current_peak_a = ph->i_max_a * sqrt(iota2 / fmax(1.0, n * n) * fmax(1.0, n));
    out->modulation_index = M_MAX_SVPWM * VOLTAGE_USE * fmin(1.0, n);
    out->power_factor = (torque_nm * w >= 0.0 ? 0.7 : -0.7);
    out->inverter_active = true;
    out->feasible = true;
}

/* ---------- derivation of the physical parameters from ratings ---------- */

static void solve_tech(const mot_model *m, double w, double t, mot_point *out)
{
    switch (m->spec.tech) {
    case MOT_PMSM:
        pmsm_solve(m, w, t, out);
        break;
    case MOT_IM:
        im_solve(m, w, t, out);
        break;
    case MOT_SRM:
        srm_solve(m, w, t, out);
        break;
    }
}

/* PMSM with saliency L_q / L_d = 2 and L_d I_max / psi_m = 1.25 (so field weakening reaches any
 * speed), scaled so that peak torque at I_max under MTPA meets the voltage limit at base
 * speed times design_v (< 1 leaves headroom for the top of the speed range). */
static void derive_pmsm(mot_model *m, double design_v)
{
    mot_physical *ph = &m->phys;
    const mot_ratings *r = &m->spec.ratings;
    const double xi = 2.0, kappa = 1.25;
    ph->pole_pairs = 4;
    /* Per unit (psi_m = 1, I_max = 1): MTPA angle, torque and flux at base speed. */
    const mot_physical pu = {.pole_pairs = 4, .psi_m_wb = 1.0, .l_d_h = kappa, .l_q_h = xi * kappa};
    double beta_best = 0.0, t_best = 0.0;
    for (int k = 0; k <= 2000; k++) { /* the torque per unit current over the current angle */
        const double beta = 0.5 * EV_PI * k / 2000.0;
        const double id = -sin(beta), iq = cos(beta);
        const double t = 1.5 * pu.pole_pairs * (iq + (pu.l_d_h - pu.l_q_h) * id * iq);
        if (t > t_best) {
            t_best = t;
            beta_best = beta;
        }
    }
    const double id = -sin(beta_best), iq = cos(beta_best);
    const double lambda = hypot(1.0 + kappa * id, xi * kappa * iq);
    const double w_eb = ph->pole_pairs * m->base_speed_rad_s;
    /* psi_m scales everything: I = T / (t_pu psi), R I = budget P / (1.5 I) ~ psi, w L I ~ psi. */
    const double i1 = r->peak_torque_nm / t_best;                /* I_max at psi_m = 1 */
    const double r1 = budget_pmsm.copper * r->peak_power_w / (1.5 * i1 * i1);
    const double v1 =
        hypot(r1 * i1 * id - w_eb * xi * kappa * iq, r1 * i1 * iq + w_eb * (1.0 + kappa * id));
    ph->psi_m_wb = design_v * ph->v_max_v / v1;
    ph->i_max_a = i1 / ph->psi_m_wb;
    ph->l_d_h = kappa * ph->psi_m_wb / ph->i_max_a;
    ph->l_q_h = xi * ph->l_d_h;
    ph->r_s_ohm = budget_pmsm.copper * r->peak_power_w / (1.5 * ph->i_max_a * ph->i_max_a);
    const double psi0 = ph->psi_m_wb * lambda, f_b = w_eb / (2.0 * EV_PI);
    ph->k_h = 0.5 * budget_pmsm.iron * r->peak_power_w / (f_b * psi0 * psi0);
    ph->k_e = 0.5 * budget_pmsm.iron * r->peak_power_w / (f_b * f_b * psi0 * psi0);
}

/* Induction machine: 2 pole pairs, leakage 3 % on each side, rated magnetising current 30 %
 * of I_max, scaled so that peak torque at I_max meets design_v times the voltage limit at base
 * speed. */
static void derive_im(mot_model *m, double design_v)
{
    mot_physical *ph = &m->phys;
    const mot_ratings *r = &m->spec.ratings;
    const double leak = 0.03, id_pu = 0.30, iq_pu = sqrt(1.0 - id_pu * id_pu);
    ph->pole_pairs = 2;
    /* Per unit current (I_max = 1 A): inductances and resistances that give the ratings. */
    mot_physical pu = {.pole_pairs = 2, .i_max_a = 1.0, .i_d_rated_a = id_pu, .v_max_v = 1.0};
    pu.l_m_h = r->peak_torque_nm * (1.0 + leak) / (1.5 * pu.pole_pairs * id_pu * iq_pu);
    pu.l_s_h = pu.l_r_h = (1.0 + leak) * pu.l_m_h;
    pu.r_s_ohm = budget_im.copper * r->peak_power_w / 1.5;
    pu.r_r_ohm = budget_im.rotor_copper * r->peak_power_w /
                 (1.5 * iq_pu * iq_pu / ((1.0 + leak) * (1.0 + leak)));
    const im_ctx c = {&pu, m->base_speed_rad_s, r->peak_torque_nm, m->spec.dc_voltage_v};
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
    ph->k_h = 0.5 * budget_im.iron * r->peak_power_w / (f_b * psi0 * psi0);
    ph->k_e = 0.5 * budget_im.iron * r->peak_power_w / (f_b * f_b * psi0 * psi0);
}

static void derive_mech(mot_model *m, double budget)
{
    const double w_max = m->spec.ratings.max_speed_rad_s, p = budget * m->spec.ratings.peak_power_w;
    /* 30 % viscous, 70 % windage at maximum speed. */
    m->phys.c1_nm_s_rad = 0.3 * p / (w_max * w_max);
    m->phys.c3_nm_s3_rad3 = 0.7 * p / (w_max * w_max * w_max * w_max);
}

/* True when the top of the envelope (w_max, P / w_max) and idle there are within limits. */
static bool design_reaches_top(const mot_model *m)
{
    const double w = m->spec.ratings.max_speed_rad_s * (1.0 - 1e-9);
    const double t = m->spec.ratings.peak_power_w / m->spec.ratings.max_speed_rad_s;
    mot_point a, b;
    solve_tech(m, w, t, &a);
    solve_tech(m, w, -m->spec.ratings.generating_scale * t, &b);
    bool ok = a.feasible && b.feasible;
    if (m->spec.tech == MOT_PMSM) {
        mot_point idle;
        pmsm_idle(m, w, &idle);
        ok = ok && idle.current_peak_a <= m->phys.i_max_a;
    }
    return ok;
}

/* The inverter's current limit keeps a margin over the design current at peak torque, so
 * that the air-gap torque covering iron and friction losses stays within it. */
#define CURRENT_MARGIN 1.03

static void derive_physical(mot_model *m)
{
    mot_physical *ph = &m->phys;
    const mot_ratings *r = &m->spec.ratings;
    ph->v_max_v = VOLTAGE_USE * m->spec.dc_voltage_v / sqrt(3.0);
    ph->base_speed_rad_s = m->base_speed_rad_s;
    if (m->spec.tech == MOT_SRM) {
        ph->pole_pairs = 0;
        ph->srm_cu_w = budget_srm.copper * r->peak_power_w;
        ph->srm_fe_w = budget_srm.iron * r->peak_power_w;
        ph->i_max_a = r->peak_power_w / (1.5 * ph->v_max_v * 0.7 * 0.95);
        derive_mech(m, budget_srm.mech);
        return;
    }
    derive_mech(m, m->spec.tech == MOT_PMSM ? budget_pmsm.mech : budget_im.mech);
    /* Lower the design voltage at base speed until the top of the speed range is reachable. */
    double design_v = 1.0;
    for (int k = 0; k < 40; k++) {
        if (m->spec.tech == MOT_PMSM)
            derive_pmsm(m, design_v);
        else
            derive_im(m, design_v);
        ph->i_max_a *= CURRENT_MARGIN;
        if (design_reaches_top(m))
            break;
        design_v *= 0.95;
    }
}

/* ---------- tables ---------- */

static size_t find_cell(const double *x, size_t n, double at)
{
    size_t lo = 0, hi = n - 1; /* x[lo] <= at < x[hi] */
    while (hi - lo > 1) {
        const size_t mid = (lo + hi) / 2;
        if (x[mid] <= at)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* Cell and weights of (w, t) in the model's table; false outside it. */
static bool locate(const mot_model *m, double w, double t, size_t *i, size_t *j, double *u,
                   double *v)
{
    const double *ws = m->w, *ts = m->t;
    if (w < ws[0] || w > ws[m->nw - 1] || t < ts[0] || t > ts[m->nt - 1])
        return false;
    if (m->uniform) {
        const double dw = ws[1] - ws[0];
        *i = (size_t)fmin(floor((w - ws[0]) / dw), (double)(m->nw - 2));
        const double tn = -ts[0] / m->n_neg, tp = ts[m->nt - 1] / (double)(m->nt - 1 - m->n_neg);
        const double k = t < 0.0 ? (t - ts[0]) / tn : m->n_neg + t / tp;
        *j = (size_t)fmin(floor(k), (double)(m->nt - 2));
    } else {
        *i = fmin(find_cell(ws, m->nw, w), m->nw - 2);
        *j = fmin(find_cell(ts, m->nt, t), m->nt - 2);
    }
    *u = (w - ws[*i]) / (ws[*i + 1] - ws[*i]);
    *v = (t - ts[*j]) / (ts[*j + 1] - ts[*j]);
    return true;
}

static double bilinear(const double *z, size_t nt, size_t i, size_t j, double u, double v)
{
    const double *r0 = z + i * nt + j, *r1 = r0 + nt;
    return (1 - u) * ((1 - v) * r0[0] + v * r0[1]) + u * ((1 - v) * r1[0] + v * r1[1]);
}

static double *alloc_doubles(size_t n)
{
    return calloc(n ? n : 1, sizeof(double));
}

static bool alloc_table(mot_model *m, size_t nw, size_t nt, bool physical)
{
    m->nw = nw;
    m->nt = nt;
    m->w = alloc_doubles(nw);
    m->t = alloc_doubles(nt);
    m->loss = alloc_doubles(nw * nt);
    m->idle_loss = alloc_doubles(nw);
    bool ok = m->w && m->t && m->loss && m->idle_loss;
    if (physical) {
        m->cu = alloc_doubles(nw * nt);
        m->fe = alloc_doubles(nw * nt);
        m->mech = alloc_doubles(nw * nt);
        m->cur = alloc_doubles(nw * nt);
        m->mod = alloc_doubles(nw * nt);
        m->pf = alloc_doubles(nw * nt);
        m->idle = calloc(nw, sizeof *m->idle);
        ok = ok && m->cu && m->fe && m->mech && m->cur && m->mod && m->pf && m->idle;
    }
    return ok;
}

/* Evaluate the physical model on a grid: speeds 0..w_max, torques across both envelopes. */
static void tabulate_physical(mot_model *m)
{
    const mot_ratings *r = &m->spec.ratings;
    m->uniform = true;
    m->n_neg = PHYS_N_HALF;
    for (size_t i = 0; i < m->nw; i++)
        m->w[i] = r->max_speed_rad_s * (double)i / (double)(m->nw - 1);
    for (int j = 0; j < (int)m->nt; j++)
        m->t[j] = j < PHYS_N_HALF ? -r->generating_scale * r->peak_torque_nm * (PHYS_N_HALF - j) / PHYS_N_HALF
                                  : r->peak_torque_nm * (j - PHYS_N_HALF) / PHYS_N_HALF;
    for (size_t i = 0; i < m->nw; i++) {
        for (size_t j = 0; j < m->nt; j++) {
            mot_point p;
            solve_tech(m, m->w[i], m->t[j], &p);
            const size_t k = i * m->nt + j;
            m->loss[k] = p.loss_w;
            m->cu[k] = p.copper_w;
            m->fe[k] = p.iron_w;
            m->mech[k] = p.mech_w;
            m->cur[k] = p.current_peak_a;
            m->mod[k] = p.modulation_index;
            m->pf[k] = p.power_factor;
        }
        mot_point idle;
        if (m->spec.tech == MOT_PMSM) {
            pmsm_idle(m, m->w[i], &idle);
        } else {
            memset(&idle, 0, sizeof idle);
            idle.mech_w = idle.loss_w = mech_loss_w(&m->phys, m->w[i]);
            idle.feasible = true;
            idle.power_factor = 1.0;
        }
        m->idle[i] = idle;
        m->idle_loss[i] = idle.loss_w;
    }
}

/* Efficiency to loss: motoring P (1/eta - 1), generating |P| (1 - eta); where the mechanical
 * power is zero (T = 0 or w = 0) the formula says nothing, so the loss is taken from the
 * neighbours: at w = 0 from the next speed row, at T = 0 the mean of the nearest columns. */
static void efficiency_to_loss(mot_model *m, const double *eff)
{
    const size_t nw = m->nw, nt = m->nt;
    for (size_t i = 0; i < nw; i++)
        for (size_t j = 0; j < nt; j++) {
            const double p = m->t[j] * m->w[i], e = eff[i * nt + j];
            m->loss[i * nt + j] = p > 0.0 ? p * (1.0 / e - 1.0) : -p * (1.0 - e);
        }
    for (size_t i = 0; i < nw; i++)
        for (size_t j = 0; j < nt; j++) {
            if (m->t[j] != 0.0 || m->w[i] == 0.0)
                continue;
            const double l = j > 0 ? m->loss[i * nt + j - 1] : m->loss[i * nt + j + 1];
            const double h = j + 1 < nt ? m->loss[i * nt + j + 1] : l;
            m->loss[i * nt + j] = 0.5 * (l + h);
        }
    if (m->w[0] == 0.0 && nw > 1)
        memcpy(m->loss, m->loss + nt, nt * sizeof *m->loss);
}

static ev_status load_table(mot_model *m, ev_err *err)
{
    const mot_table_spec *ts = &m->spec.table;
    if (ts->n_speed < 2 || ts->n_torque < 2 || !ts->speed_rad_s || !ts->torque_nm || !ts->values)
        return ev_err_set(err, EV_EINVAL, "table", "a loss table needs at least 2 x 2 points");
    if (!alloc_table(m, ts->n_speed, ts->n_torque, false))
        return ev_err_set(err, EV_ENOMEM, "table", "out of memory");
    memcpy(m->w, ts->speed_rad_s, m->nw * sizeof *m->w);
    memcpy(m->t, ts->torque_nm, m->nt * sizeof *m->t);
    for (size_t k = 0; k < m->nw * m->nt; k++) {
        const double v = ts->values[k];
        if (!(isfinite(v) && (ts->is_efficiency ? v > 0.0 && v <= 1.0 : v >= 0.0)))
            return ev_err_set(err, EV_EINVAL, "values", "table value %zu = %g outside %s", k, v,
                              ts->is_efficiency ? "(0, 1]" : "[0, inf)");
    }
    for (size_t k = 1; k < m->nw || k < m->nt; k++)
        if ((k < m->nw && !(m->w[k] > m->w[k - 1])) || (k < m->nt && !(m->t[k] > m->t[k - 1])))
            return ev_err_set(err, EV_EINVAL, "axes", "table axes must increase strictly");
    if (ts->is_efficiency)
        efficiency_to_loss(m, ts->values);
    else
        memcpy(m->loss, ts->values, m->nw * m->nt * sizeof *m->loss);
    /* Without idle_loss_w the idle loss is the loss at T = 0 on each speed row. */
    const double t0 = fmin(fmax(0.0, m->t[0]), m->t[m->nt - 1]);
    const size_t j = fmin(find_cell(m->t, m->nt, t0), m->nt - 2);
    const double v = (t0 - m->t[j]) / (m->t[j + 1] - m->t[j]);
    for (size_t i = 0; i < m->nw; i++)
        m->idle_loss[i] = ts->idle_loss_w ? ts->idle_loss_w[i]
                                          : (1 - v) * m->loss[i * m->nt + j] +
                                                v * m->loss[i * m->nt + j + 1];
    m->spec.table.speed_rad_s = m->w;
    m->spec.table.torque_nm = m->t;
    m->spec.table.values = NULL; /* the caller's arrays are not kept */
    m->spec.table.idle_loss_w = NULL;
    return EV_OK;
}

/* ---------- creation ---------- */

static ev_status check_spec(const mot_spec *s, ev_err *err)
{
    const mot_ratings *r = &s->ratings;
    if (!(r->peak_torque_nm > 0.0 && r->peak_power_w > 0.0 && r->max_speed_rad_s > 0.0 &&
          isfinite(r->peak_torque_nm + r->peak_power_w + r->max_speed_rad_s)))
        return ev_err_set(err, EV_EINVAL, "peak_torque_nm", "ratings %g N m, %g W, %g rad/s "
                          "must be positive", r->peak_torque_nm, r->peak_power_w, r->max_speed_rad_s);
    if (!(r->generating_scale > 0.0 && r->generating_scale <= 2.0))
        return ev_err_set(err, EV_EINVAL, "generating_scale", "generating_scale %g outside "
                          "(0, 2]", r->generating_scale);
    if (!(s->dc_voltage_v > 0.0 && s->dc_voltage_v < 5000.0))
        return ev_err_set(err, EV_EINVAL, "dc_voltage_v", "dc_voltage_v %g outside (0, 5000)",
                          s->dc_voltage_v);
    if (s->kind == MOT_LOSS_POLYNOMIAL && (s->poly.n < 1 || s->poly.n > MOT_POLY_MAX ||
                                           s->poly.n_idle > MOT_POLY_MAX))
        return ev_err_set(err, EV_EINVAL, "poly", "a polynomial needs 1 to %d terms",
                          MOT_POLY_MAX);
    return EV_OK;
}

mot_model *mot_model_create(const mot_spec *spec, ev_err *err)
{
    if (check_spec(spec, err) != EV_OK)
        return NULL;
    mot_model *m = calloc(1, sizeof *m);
    if (!m) {
        ev_err_set(err, EV_ENOMEM, "model", "out of memory");
        return NULL;
    }
    m->spec = *spec;
    const mot_ratings *r = &spec->ratings;
    /* Base speed; a motor whose power limit lies beyond its speed limit is torque-limited. */
    m->base_speed_rad_s = fmin(r->peak_power_w / r->peak_torque_nm, r->max_speed_rad_s);
    const double v_hat = VOLTAGE_USE * spec->dc_voltage_v / sqrt(3.0);
    m->est_current_max_a = r->peak_power_w / (1.5 * v_hat * EST_PF);
    ev_status st = EV_OK;
    if (spec->kind == MOT_LOSS_TABLE) {
        st = load_table(m, err);
    } else if (spec->kind == MOT_LOSS_PHYSICAL) {
        derive_physical(m);
        /* The SRM's loss is closed-form and cheap: evaluated directly, not tabulated. */
        if (spec->tech != MOT_SRM && !alloc_table(m, PHYS_N_SPEED, 2 * PHYS_N_HALF + 1, true))
            st = ev_err_set(err, EV_ENOMEM, "model", "out of memory");
        else if (spec->tech != MOT_SRM)
            tabulate_physical(m);
    }
    if (st != EV_OK) {
        mot_model_free(m);
        return NULL;
    }
    return m;
}

void mot_model_free(mot_model *m)
{
    if (!m)
        return;
    free(m->w);
    free(m->t);
    free(m->loss);
    free(m->cu);
    free(m->fe);
    free(m->mech);
    free(m->cur);
    free(m->mod);
    free(m->pf);
    free(m->idle_loss);
    free(m->idle);
    free(m);
}

const mot_physical *mot_model_physical(const mot_model *m)
{
    return &m->phys;
}

const mot_spec *mot_model_spec(const mot_model *m)
{
    return &m->spec;
}

ev_status mot_model_physical_direct(const mot_model *m, double speed_rad_s, double torque_nm,
                                    mot_point *out)
{
    if (m->spec.kind != MOT_LOSS_PHYSICAL)
        return EV_EINVAL;
    solve_tech(m, speed_rad_s, torque_nm, out);
    return EV_OK;
}

/* ---------- evaluation ---------- */

/* Inverter quantities estimated from torque and speed for motors without a dq model:
 * current in proportion to torque over the envelope, voltage rising with speed to base. */
static void estimate_electrical(const mot_model *m, double w, double t, double t_env,
                                mot_point *out)
{
    t_env = fmax(t_env, 1e-9 * m->spec.ratings.peak_torque_nm);
    out->current_peak_a = m->est_current_max_a * fmin(fabs(t) / t_env, 1.0);
    out->modulation_index = M_MAX_SVPWM * VOLTAGE_USE * fmin(1.0, w / m->base_speed_rad_s);
    out->power_factor = t * w >= 0.0 ? EST_PF : -EST_PF;
    out->inverter_active = true;
    out->feasible = true;
}

static double poly_eval(const mot_poly *p, double w, double t)
{
    /* Powers 0..3 of speed and |torque| once, then one product per term. */
    const double at = fabs(t);
    const double pw[4] = {1.0, w, w * w, w * w * w}, pt[4] = {1.0, at, at * at, at * at * at};
    double s = 0.0;
    for (size_t k = 0; k < p->n; k++)
        s += p->k[k] * pw[p->i[k] & 3] * pt[p->j[k] & 3];
    return s;
}

ev_status mot_eval(const mot_model *m, double speed_rad_s, double torque_nm, mot_point *out,
                   ev_err *err)
{
    const double w = speed_rad_s, t = torque_nm;
    const double tol = 1e-9 * m->spec.ratings.peak_torque_nm;
    const double t_max = mot_torque_max_nm(m, w);
    const double t_min = m->spec.ratings.generating_scale * t_max;
    if (!(w >= 0.0 && w <= m->spec.ratings.max_speed_rad_s) ||
        !(t <= t_max + tol && t >= -t_min - tol))
        return ev_err_set(err, EV_ERANGE, "torque_nm", "operating point %.1f N m at %.1f rad/s "
                          "is outside the motor envelope", t, w);
    mot_point p = {0};
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->spec.tech == MOT_SRM) {
        srm_solve(m, w, t, out);
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_POLYNOMIAL) {
        p.loss_w = fmax(poly_eval(&m->spec.poly, w, t), 0.0);
        p.copper_w = p.loss_w;
        estimate_electrical(m, w, t, t >= 0.0 ? t_max : t_min, &p);
        *out = p;
        return EV_OK;
    }
    size_t i, j;
    double u, v;
    if (!locate(m, w, t, &i, &j, &u, &v))
        return ev_err_set(err, EV_ERANGE, "torque_nm", "operating point %.1f N m at %.1f rad/s "
                          "is outside the loss table", t, w);
    p.loss_w = bilinear(m->loss, m->nt, i, j, u, v);
    if (m->spec.kind == MOT_LOSS_TABLE) {
        p.copper_w = p.loss_w;
        estimate_electrical(m, w, t, t >= 0.0 ? t_max : t_min, &p);
    } else {
        p.copper_w = bilinear(m->cu, m->nt, i, j, u, v);
        p.iron_w = bilinear(m->fe, m->nt, i, j, u, v);
        p.mech_w = bilinear(m->mech, m->nt, i, j, u, v);
        p.current_peak_a = bilinear(m->cur, m->nt, i, j, u, v);
        p.modulation_index = bilinear(m->mod, m->nt, i, j, u, v);
        p.power_factor = fmax(-1.0, fmin(1.0, bilinear(m->pf, m->nt, i, j, u, v)));
        p.inverter_active = true;
        p.feasible = true;
    }
    *out = p;
    return EV_OK;
}

ev_status mot_eval_idle(const mot_model *m, double speed_rad_s, mot_point *out, ev_err *err)
{
    const double w = speed_rad_s;
    if (!(w >= 0.0 && w <= m->spec.ratings.max_speed_rad_s))
        return ev_err_set(err, EV_ERANGE, "speed_rad_s", "speed %.1f rad/s is outside [0, %.1f]",
                          w, m->spec.ratings.max_speed_rad_s);
    mot_point p = {.feasible = true, .power_factor = 1.0};
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->spec.tech == MOT_SRM) {
        p.loss_w = p.mech_w = mech_loss_w(&m->phys, w); /* unexcited */
        *out = p;
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_POLYNOMIAL) {
        const mot_poly *q = &m->spec.poly;
        double s = 0.0;
        if (q->n_idle == 0)
            s = poly_eval(q, w, 0.0);
        for (size_t k = 0; k < q->n_idle; k++)
            s += q->idle_k[k] * pow(w, q->idle_i[k]);
        p.loss_w = p.mech_w = fmax(s, 0.0);
        *out = p;
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->spec.tech == MOT_IM) {
        p.loss_w = p.mech_w = mech_loss_w(&m->phys, w); /* de-fluxed */
        *out = p;
        return EV_OK;
    }
    if (w < m->w[0] || w > m->w[m->nw - 1])
        return ev_err_set(err, EV_ERANGE, "speed_rad_s", "speed %.1f rad/s is outside the table",
                          w);
    const size_t i = fmin(find_cell(m->w, m->nw, w), m->nw - 2);
    const double u = (w - m->w[i]) / (m->w[i + 1] - m->w[i]);
    if (m->spec.kind == MOT_LOSS_TABLE) {
        p.loss_w = p.mech_w = (1 - u) * m->idle_loss[i] + u * m->idle_loss[i + 1];
        *out = p;
        return EV_OK;
    }
    /* Physical: interpolate the idle points; the inverter is active if either end needs it. */
    const mot_point *a = &m->idle[i], *b = &m->idle[i + 1];
    p.loss_w = (1 - u) * a->loss_w + u * b->loss_w;
    p.copper_w = (1 - u) * a->copper_w + u * b->copper_w;
    p.iron_w = (1 - u) * a->iron_w + u * b->iron_w;
    p.mech_w = (1 - u) * a->mech_w + u * b->mech_w;
    p.current_peak_a = (1 - u) * a->current_peak_a + u * b->current_peak_a;
    p.modulation_index = (1 - u) * a->modulation_index + u * b->modulation_index;
    p.power_factor = (1 - u) * a->power_factor + u * b->power_factor;
    p.inverter_active = a->inverter_active || b->inverter_active;
    *out = p;
    return EV_OK;
}
