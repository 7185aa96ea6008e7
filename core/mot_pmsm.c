/*
 * mot_pmsm.c - permanent-magnet synchronous machine (MODEL.md 2.1): dq model, MTPA below base
 * speed, field weakening under the voltage and current limits; copper, iron (k_h f psi^2 +
 * k_e f^2 psi^2 on the air-gap flux) and mechanical loss. Idle: magnet iron loss with the
 * gates off, or field-weakening current above the speed where the back-EMF exceeds the link.
 * Units: SI. Thread-safety: pure.
 */
#include "ev_num.h"
#include "mot_tech.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

static const mot_design_budget budget = {0.055, 0.0, 0.015, 0.005};

/* ---------- PMSM: dq model, MTPA and field weakening ---------- */

typedef struct pmsm_ctx {
    const mot_physical *ph;
    double w_e;  /* electrical speed */
    double t_em; /* electromagnetic torque */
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

/* Saliency enough for MTPA's closed form and for field weakening without it (L_q > L_d). */
static bool salient(const mot_physical *ph)
{
    return ph->l_q_h - ph->l_d_h > 1e-6 * ph->l_q_h;
}

/* MTPA in closed form for a salient machine (L_q > L_d): on the MTPA curve
 * i_d = psi / (2 L') - sqrt(psi^2 / (4 L'^2) + i_q^2) with L' = L_q - L_d (the stationarity of
 * |i|^2 under T = k (psi - L' i_d) i_q), so that T = k i_q (psi + s) / 2 with
 * s = sqrt(psi^2 + 4 L'^2 i_q^2): with u = 2 T / k, i_q is the positive root of the quartic
 * g = 4 L'^2 i_q^4 + 2 u psi i_q - u^2, which is convex for i_q > 0, so Newton converges
 * monotonically from above the root (from i_q = T / (k psi): reluctance torque only helps)
 * and after one step from below; its steps need no square root. The same minimiser as a
 * search of |i|^2 over i_d; a machine without saliency (or with L_d > L_q, never derived) keeps
 * the search. */
static double pmsm_mtpa_id(const pmsm_ctx *c, double i_lim, double tol, double *i_q_io)
{
    const mot_physical *ph = c->ph;
    const double k = 1.5 * ph->pole_pairs, psi = ph->psi_m_wb, lp = ph->l_q_h - ph->l_d_h;
    const double t = fabs(c->t_em);
    if (!salient(ph))
        return ev_golden_min(pmsm_current_sq, c, -i_lim, 0.0, tol);
    if (t == 0.0)
        return 0.0;
    const double u = 2.0 * t / k, a4 = 4.0 * lp * lp, a1 = 2.0 * u * psi, a0 = u * u;
    /* from the caller's nearby solution, or from above */
    double i_q = *i_q_io > 0.0 ? *i_q_io : t / (k * psi);
    for (int it = 0; it < 60; it++) {
        const double q2 = i_q * i_q;
        const double g = (a4 * q2 * q2 - a0) + a1 * i_q, gp = 4.0 * a4 * q2 * i_q + a1;
        const double step = g / gp;
        i_q -= step;
        if (fabs(step) <= 1e-7 * i_q) /* quadratic: what is left is about its square */
            break;
    }
    /* i_d = (psi - s) / (2 L') without its cancellation at small i_q */
    const double i_d = -2.0 * lp * i_q * i_q / (sqrt(psi * psi + a4 * i_q * i_q) + psi);
    *i_q_io = i_q;
    return ev_fmax(i_d, -i_lim); /* the search's domain */
}

/* A solution nearby (the previous pass of pmsm_solve's iron loop) to start from; 0: none. */
typedef struct pmsm_guess {
    double i_q_mtpa, i_d_fw;
} pmsm_guess;

/* A bracket [lo, hi] of the field-weakening root (|v| on its limit, on the side of MTPA) near
 * a root x0 found for a slightly different torque: lo within the limit, hi beyond it and to the
 * right of the maximum-torque-per-volt point. Steps left from x0 + d, growing by 8, while |v|
 * keeps falling (a rise means the MTPV point was passed: false, the caller searches it). */
static bool fw_bracket(const pmsm_ctx *c, double x0, double i_mtpa, double e_mtpa, double *lo,
                       double *hi, double *e_lo, double *e_hi)
{
    double d = 1e-3 * c->ph->i_max_a;
    *hi = x0 + d;
    *e_hi = *hi < i_mtpa ? pmsm_voltage_excess(c, *hi) : e_mtpa;
    if (*hi >= i_mtpa)
        *hi = i_mtpa;
    if (*e_hi <= 0.0) { /* the root moved towards MTPA */
        *lo = *hi;
        *e_lo = *e_hi;
        *hi = i_mtpa;
        *e_hi = e_mtpa;
        return true;
    }
    for (int k = 0; k < 4; k++, d *= 8.0) {
        *lo = x0 - d;
        *e_lo = pmsm_voltage_excess(c, *lo);
        if (!(*e_lo < *e_hi))
            return false;
        if (*e_lo <= 0.0)
            return true;
        *hi = *lo;
        *e_hi = *e_lo;
    }
    return false;
}

/* Left of the MTPA point by more than margin: the current's magnitude still falls towards it
 * along the torque's curve, d|i|^2 / d i_d = 2 (i_d - i_q^2 (L_d - L_q) / D) < 0, with
 * D = psi_m + (L_d - L_q) i_d. */
static bool left_of_mtpa(const mot_physical *ph, double i_d, double i_q, double d)
{
    return i_d - i_q * i_q * (ph->l_d_h - ph->l_q_h) / d < -1e-6 * ph->i_max_a;
}

/* The field-weakening root by Newton's method from x0, a root found for a torque nearby: the
 * voltage excess rises with i_d between the maximum-torque-per-volt point and MTPA, where that
 * root lies, so from close by the steps converge quadratically. False (the caller brackets it)
 * where a step leaves (x0 - 0.1 I_max, i_mtpa), meets a slope that is not rising, or 8 steps do
 * not reach tol. i_mtpa NaN: not known; every step then stays left of MTPA by the current's
 * slope (left_of_mtpa), which puts MTPA itself beyond the voltage limit. */
static bool fw_newton(const pmsm_ctx *c, double x0, double i_mtpa, double tol, double *out)
{
    const mot_physical *ph = c->ph;
    const double dl = ph->l_d_h - ph->l_q_h, lo = x0 - 0.1 * ph->i_max_a;
    const double v2 = ph->v_max_v * ph->v_max_v;
    const bool known = !isnan(i_mtpa);
    double x = x0;
    for (int it = 0; it < 8; it++) {
        const double d = ph->psi_m_wb + dl * x;
        const double i_q = c->t_em / (1.5 * ph->pole_pairs * d), di_q = -i_q * dl / d;
        if (!known && !left_of_mtpa(ph, x, i_q, d))
            return false;
        double v_d, v_q;
        pmsm_voltage(c, x, i_q, &v_d, &v_q);
        const double e = v_d * v_d + v_q * v_q - v2;
        const double de = 2.0 * (v_d * (ph->r_s_ohm - c->w_e * ph->l_q_h * di_q) +
                                 v_q * (ph->r_s_ohm * di_q + c->w_e * ph->l_d_h));
        if (!(de > 0.0))
            return false;
        const double step = e / de;
        x -= step;
        if (!(x > lo && (!known || x < i_mtpa)))
            return false;
        if (fabs(step) <= tol) { /* quadratic: what is left is about its square */
            const double d1 = ph->psi_m_wb + dl * x;
            if (!known && !left_of_mtpa(ph, x, c->t_em / (1.5 * ph->pole_pairs * d1), d1))
                return false;
            *out = x;
            return true;
        }
    }
    return false;
}

/* d-axis current: MTPA, or the least field weakening that meets the voltage limit. */
static double pmsm_id(const pmsm_ctx *c, bool *feasible, pmsm_guess *g)
{
    const double i_lim = 1.5 * c->ph->i_max_a;
    const double tol = 1e-9 * c->ph->i_max_a;
    *feasible = true;
    /* deep in field weakening (the nearby root, and this one, left of MTPA): the root without
     * MTPA's own solution; a salient machine's (the MTPA of a machine without saliency is a
     * search) */
    const mot_physical *ph = c->ph;
    if (g->i_d_fw < 0.0 && c->t_em != 0.0 && salient(ph)) {
        double x;
        if (fw_newton(c, g->i_d_fw, (double)NAN, tol, &x))
            return g->i_d_fw = x;
    }
    const double i_mtpa = pmsm_mtpa_id(c, i_lim, tol, &g->i_q_mtpa);
    const double e_mtpa = pmsm_voltage_excess(c, i_mtpa);
    if (e_mtpa <= 0.0)
        return i_mtpa;
    const double v2 = c->ph->v_max_v * c->ph->v_max_v;
    if (g->i_d_fw < 0.0) { /* from the nearby root; else a bracket around it */
        double x;
        if (fw_newton(c, g->i_d_fw, i_mtpa, tol, &x))
            return g->i_d_fw = x;
        double lo, hi, e_lo, e_hi;
        if (fw_bracket(c, g->i_d_fw, i_mtpa, e_mtpa, &lo, &hi, &e_lo, &e_hi))
            return g->i_d_fw =
                       ev_feasible_max(pmsm_voltage_excess, c, lo, hi, e_hi, tol, 1e-12 * v2);
    }
    /* The least field weakening within the limit, on a bracket [lo, i_mtpa] with |v| within
     * the limit at lo. |v| falls from MTPA to the maximum-torque-per-volt point and rises
     * beyond it, so where the characteristic current -psi_m / L_d already meets the limit,
     * every i_d between it and the root does: it is lo, and the MTPV point is not needed.
     * Otherwise the MTPV point is lo (Brent: a few parabolic steps where the golden section
     * needs ~45), and a torque it cannot reach is infeasible. */
    const double i_ch = ev_fmax(-c->ph->psi_m_wb / c->ph->l_d_h, -2.0 * i_lim);
    double lo = i_ch;
    if (!(i_ch < i_mtpa && pmsm_voltage_excess(c, i_ch) <= 0.0)) {
        lo = ev_brent_min(pmsm_voltage_sq, c, -2.0 * i_lim, i_mtpa, tol, NULL);
        if (pmsm_voltage_excess(c, lo) > 0.0) {
            *feasible = false;
            return lo;
        }
    }
    return g->i_d_fw = ev_feasible_max(pmsm_voltage_excess, c, lo, i_mtpa, e_mtpa, tol, 1e-12 * v2);
}

/* pmsm_solve's hint (MOT_HINT_N): the last node's MTPA current, field-weakening current and
 * iron loss; the MTPA current and iron loss of the two nodes before it (0: none). */
enum { H_IQ, H_ID_FW, H_FE, H_FE_1, H_IQ_1, H_FE_2, H_IQ_2 };

/* The next of evenly spaced values on a smooth curve after a, b, c (the latest first): the
 * parabola through the three, or the line through a and b where c is 0 (none yet). */
static double next_on_curve(double a, double b, double c)
{
    return c > 0.0 ? 3.0 * (a - b) + c : 2.0 * a - b;
}

static void pmsm_solve(const mot_model *m, double w, double torque_nm, double *hint, mot_point *out)
{
    const mot_physical *ph = &m->phys;
    pmsm_ctx c = {ph, ph->pole_pairs * w, torque_nm};
    double i_d = 0.0, i_q = 0.0;
    double t_hyst = 0.0; /* at standstill, the limit of p_fe / w: the hysteresis torque */
    bool feasible = true;
    const double p_mech = mot_mech_loss_w(ph, w);
    /* each pass starts from the one before, the first from the hint's point. The iron loss
     * converges by about two orders a pass (it moves the air-gap torque by a percent or so):
     * three passes from none leave it within about 1e-6 of the fixed point, and two from a
     * neighbour's iron loss (a few percent off) about the same. From the parabola through the
     * last three nodes' (the line through two for the second; the nodes of a grid's speed, in
     * order) one pass leaves it within about 1e-5 where that pass moves it by at most 1e-3; a
     * second pass only where it moves more (about one node in ten, near the onset of field
     * weakening). The MTPA current starts from its own parabola. test_mot checks the nodes
     * against the direct solution. */
    pmsm_guess g = hint ? (pmsm_guess){hint[H_IQ], hint[H_ID_FW]} : (pmsm_guess){0.0, 0.0};
    double p_fe = hint && hint[H_FE] > 0.0 ? hint[H_FE] : 0.0;
    const bool on_curve = p_fe > 0.0 && hint[H_FE_1] > 0.0 && w > 0.0;
    if (on_curve)
        p_fe = next_on_curve(hint[H_FE], hint[H_FE_1], hint[H_FE_2]);
    if (hint && hint[H_IQ] > 0.0 && hint[H_IQ_1] > 0.0) {
        const double q = next_on_curve(hint[H_IQ], hint[H_IQ_1], hint[H_IQ_2]);
        g.i_q_mtpa = q > 0.0 ? q : hint[H_IQ];
    }
    const int passes = p_fe > 0.0 || on_curve ? 2 : 3;
    for (int it = 0; it < passes; it++) { /* iron and friction torque add to the air-gap torque */
        c.t_em = torque_nm + (w > 0.0 ? (p_fe + p_mech) / w : t_hyst);
        i_d = pmsm_id(&c, &feasible, &g);
        i_q = pmsm_iq(&c, i_d);
        const double psi = ev_norm(ph->psi_m_wb + ph->l_d_h * i_d, ph->l_q_h * i_q);
        const double p_used = p_fe;
        p_fe = mot_iron_loss_w(ph, c.w_e, psi);
        t_hyst = ph->k_h * ph->pole_pairs * psi * psi / (2.0 * EV_PI);
        if (on_curve && fabs(p_fe - p_used) <= 1e-3 * p_fe)
            break;
    }
    double v_d, v_q;
    pmsm_voltage(&c, i_d, i_q, &v_d, &v_q);
    out->copper_w = 1.5 * ph->r_s_ohm * (i_d * i_d + i_q * i_q);
    out->iron_w = p_fe;
    out->mech_w = p_mech;
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    out->feasible = feasible;
    mot_dq_point(ph, i_d, i_q, v_d, v_q, m->spec.dc_voltage_v, out);
    if (hint) {
        hint[H_IQ_2] = hint[H_IQ_1];
        hint[H_IQ_1] = hint[H_IQ];
        hint[H_IQ] = g.i_q_mtpa;
        hint[H_ID_FW] = g.i_d_fw;
        hint[H_FE_2] = hint[H_FE_1];
        hint[H_FE_1] = hint[H_FE];
        hint[H_FE] = p_fe;
    }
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
    out->mech_w = mot_mech_loss_w(ph, w);
    out->feasible = true;
    out->power_factor = 1.0;
    if (c.w_e * ph->psi_m_wb <= m->spec.dc_voltage_v / sqrt(3.0)) {
        out->iron_w = mot_iron_loss_w(ph, c.w_e, ph->psi_m_wb);
        out->loss_w = out->iron_w + out->mech_w;
        return;
    }
    /* The root between the characteristic current -psi_m / L_d (voltage minimum) and 0. */
    const double i_d =
        ev_bisect(pmsm_idle_excess, &c, -ph->psi_m_wb / ph->l_d_h, 0.0, 1e-9 * ph->i_max_a);
    out->copper_w = 1.5 * ph->r_s_ohm * i_d * i_d;
    out->iron_w = mot_iron_loss_w(ph, c.w_e, ph->psi_m_wb + ph->l_d_h * i_d);
    out->loss_w = out->copper_w + out->iron_w + out->mech_w;
    mot_dq_point(ph, i_d, 0.0, ph->r_s_ohm * i_d, c.w_e * (ph->l_d_h * i_d + ph->psi_m_wb),
                 m->spec.dc_voltage_v, out);
}

/* PMSM with saliency L_q / L_d = 2 and L_d I_max / psi_m = 1.25 (so field weakening reaches any
 * speed), scaled so that peak torque at I_max under MTPA meets the voltage limit at base
 * speed times design_v (< 1 leaves headroom for the top of the speed range). */
static void derive_pmsm(mot_model *m, double design_v)
{
    mot_physical *ph = &m->phys;
    mot_derive_mech(m, budget.mech);
    const mot_ratings *r = &m->spec.ratings;
    const double xi = 2.0, kappa = 1.25;
    ph->pole_pairs = 4;
    /* Per unit (psi_m = 1, I_max = 1): MTPA angle, torque and flux at base speed. */
    const mot_physical pu = {.pole_pairs = 4, .psi_m_wb = 1.0, .l_d_h = kappa, .l_q_h = xi * kappa};
    /* the torque per unit current over the current angle, on a grid of 2001 angles: only near
     * the maximum, which the angle's closed form places (d/dbeta of cos b + L sin b cos b,
     * L = (xi - 1) kappa, is zero where 2 L sin^2 b + sin b - L = 0); the torque is unimodal in
     * the angle, so the grid's best is among its neighbours */
    const double l_pu = (xi - 1.0) * kappa;
    const double beta_star = asin((sqrt(1.0 + 8.0 * l_pu * l_pu) - 1.0) / (4.0 * l_pu));
    const int k_star = (int)(beta_star / (0.5 * EV_PI) * 2000.0);
    double beta_best = 0.0, t_best = 0.0;
    for (int k = k_star > 3 ? k_star - 3 : 0; k <= 2000 && k <= k_star + 4; k++) {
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
    const double i1 = r->peak_torque_nm / t_best; /* I_max at psi_m = 1 */
    const double r1 = budget.copper * r->peak_power_w / (1.5 * i1 * i1);
    const double v1 =
        hypot(r1 * i1 * id - w_eb * xi * kappa * iq, r1 * i1 * iq + w_eb * (1.0 + kappa * id));
    ph->psi_m_wb = design_v * ph->v_max_v / v1;
    ph->i_max_a = i1 / ph->psi_m_wb;
    ph->l_d_h = kappa * ph->psi_m_wb / ph->i_max_a;
    ph->l_q_h = xi * ph->l_d_h;
    ph->r_s_ohm = budget.copper * r->peak_power_w / (1.5 * ph->i_max_a * ph->i_max_a);
    const double psi0 = ph->psi_m_wb * lambda, f_b = w_eb / (2.0 * EV_PI);
    ph->k_h = 0.5 * budget.iron * r->peak_power_w / (f_b * psi0 * psi0);
    ph->k_e = 0.5 * budget.iron * r->peak_power_w / (f_b * f_b * psi0 * psi0);
    ph->i_max_a *= MOT_CURRENT_MARGIN;
}

static const mot_param_desc params[] = {
    {"stator_resistance_ohm", offsetof(mot_physical, r_s_ohm), true},
    {"flux_linkage_wb", offsetof(mot_physical, psi_m_wb), true},
    {"ld_h", offsetof(mot_physical, l_d_h), true},
    {"lq_h", offsetof(mot_physical, l_q_h), true},
    {"iron_hysteresis_w_per_hz_wb2", offsetof(mot_physical, k_h), false},
    {"iron_eddy_w_per_hz2_wb2", offsetof(mot_physical, k_e), false},
    {"friction_nm_s_per_rad", offsetof(mot_physical, c1_nm_s_rad), false},
    {"windage_nm_s3_per_rad3", offsetof(mot_physical, c3_nm_s3_rad3), false},
};

const mot_tech_ops mot_pmsm_ops = {
    .derive = derive_pmsm,
    .solve = pmsm_solve,
    .idle = pmsm_idle,
    .tabulated = true,
    .n_speed = 121, /* the loss's p99 error 4.5e-3 of the 5e-3 (test_mot) */
    .n_half = 60,
    .idle_tabulated = true,
    .params = params,
    .n_params = sizeof params / sizeof params[0],
};
