/*
 * mot.c - motor envelope and loss models (MODEL.md 2.1): polynomial, measured tables and the
 * physical models of the technologies in MOT_TECH_LIST (their own files, mot_tech.h), which
 * this file derives from ratings and tabulates on a fine grid where they are costly.
 * Units: SI. Thread-safety: pure; models are immutable once created.
 */
#include "ev_num.h"
#include "mot_tech.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define EST_PF 0.85 /* power factor assumed for table and polynomial motors */

/* ---------- technologies ---------- */

#define MOT_TECH_WIRE(name, wire, desc, ops) wire,
#define MOT_TECH_DESC(name, wire, desc, ops) desc,
#define MOT_TECH_OPS(name, wire, desc, ops)  &ops,
static const char *const tech_wire[] = {MOT_TECH_LIST(MOT_TECH_WIRE)};
static const char *const tech_desc[] = {MOT_TECH_LIST(MOT_TECH_DESC)};
static const mot_tech_ops *const tech_ops[] = {MOT_TECH_LIST(MOT_TECH_OPS)};

const char *mot_tech_name(mot_tech t)
{
    return (unsigned)t < MOT_TECH_COUNT ? tech_wire[t] : "?";
}

const char *mot_tech_description(mot_tech t)
{
    return (unsigned)t < MOT_TECH_COUNT ? tech_desc[t] : "?";
}

bool mot_tech_from_name(const char *name, mot_tech *out)
{
    const int k = ev_name_index(name, tech_wire, MOT_TECH_COUNT);
    if (k >= 0)
        *out = (mot_tech)k;
    return k >= 0;
}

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

/* ---------- pieces shared by the technologies (mot_tech.h) ---------- */

double mot_mech_loss_w(const mot_physical *ph, double w)
{
    return (ph->c1_nm_s_rad * w + ph->c3_nm_s3_rad3 * w * w * w) * w;
}

double mot_iron_loss_w(const mot_physical *ph, double w_e, double psi)
{
    const double f = fabs(w_e) / (2.0 * EV_PI);
    return (ph->k_h * f + ph->k_e * f * f) * psi * psi;
}

void mot_derive_mech(mot_model *m, double budget)
{
    const double w_max = m->spec.ratings.max_speed_rad_s, p = budget * m->spec.ratings.peak_power_w;
    /* 30 % viscous, 70 % windage at maximum speed. */
    m->phys.c1_nm_s_rad = 0.3 * p / (w_max * w_max);
    m->phys.c3_nm_s3_rad3 = 0.7 * p / (w_max * w_max * w_max * w_max);
}

void mot_idle_unexcited(const mot_model *m, double w, mot_point *out)
{
    memset(out, 0, sizeof *out);
    out->mech_w = out->loss_w = mot_mech_loss_w(&m->phys, w);
    out->feasible = true;
    out->power_factor = 1.0;
}

void mot_dq_point(const mot_physical *ph, double i_d, double i_q, double v_d, double v_q,
                  double dc_voltage_v, mot_point *out)
{
    const double i = ev_norm(i_d, i_q), v = ev_norm(v_d, v_q);
    out->current_peak_a = i;
    out->modulation_index = v / (0.5 * dc_voltage_v);
    out->power_factor = (i > 0.0 && v > 0.0) ? (v_d * i_d + v_q * i_q) / (v * i) : 1.0;
    out->inverter_active = true;
    out->feasible = out->feasible && i <= ph->i_max_a * (1.0 + 1e-6);
}

/* ---------- derivation of the physical parameters from ratings ---------- */

/* True when the top of the envelope (w_max, P / w_max) and idle there are within limits. */
static bool design_reaches_top(const mot_model *m)
{
    const double w = m->spec.ratings.max_speed_rad_s * (1.0 - 1e-9);
    const double t = m->spec.ratings.peak_power_w / m->spec.ratings.max_speed_rad_s;
    mot_point a, b, idle;
    m->ops->solve(m, w, t, NULL, &a);
    m->ops->solve(m, w, -m->spec.ratings.generating_scale * t, NULL, &b);
    m->ops->idle(m, w, &idle);
    return a.feasible && b.feasible && idle.current_peak_a <= m->phys.i_max_a;
}

/* The technology derives its design; the voltage at base speed is lowered until the top of
 * the speed range is reachable. */
static void derive_physical(mot_model *m)
{
    mot_physical *ph = &m->phys;
    ph->v_max_v = MOT_VOLTAGE_USE * m->spec.dc_voltage_v / sqrt(3.0);
    ph->base_speed_rad_s = m->base_speed_rad_s;
    double design_v = 1.0;
    /* the design follows from the ratings alone: the drive's loss (which changes how an IM
     * chooses its flux) must not change which design reaches the top of the range */
    double (*drive)(const void *, const struct mot_point *, double) = m->spec.drive_loss_w;
    m->spec.drive_loss_w = NULL;
    for (int k = 0; k < 40; k++) {
        m->ops->derive(m, design_v);
        if (design_reaches_top(m))
            break;
        design_v *= 0.95;
    }
    m->spec.drive_loss_w = drive;
}

/* The parameters the spec gives, as they are: the voltage limit from the DC link as for a
 * derived design, missing optional ones 0. */
static ev_status given_physical(mot_model *m, ev_err *err)
{
    const mot_spec *s = &m->spec;
    mot_physical *ph = &m->phys;
    *ph = (mot_physical){.pole_pairs = s->given.pole_pairs,
                         .i_max_a = s->given.current_max_a,
                         .v_max_v = MOT_VOLTAGE_USE * s->dc_voltage_v / sqrt(3.0),
                         .base_speed_rad_s = m->base_speed_rad_s};
    if (!m->ops->n_params)
        return ev_err_set(err, EV_EINVAL, "parameters", "%s takes no physical parameters",
                          mot_tech_name(s->tech));
    if (!(ph->pole_pairs >= 1 && ph->pole_pairs <= 32 && ph->i_max_a > 0.0 &&
          isfinite(ph->i_max_a)))
        return ev_err_set(err, EV_EINVAL, "parameters",
                          "pole pairs %d must be in 1..32 and the current limit %g A > 0",
                          ph->pole_pairs, ph->i_max_a);
    for (size_t k = 0; k < m->ops->n_params && k < MOT_GIVEN_MAX; k++) {
        const mot_param_desc *d = &m->ops->params[k];
        const double v = s->given.values[k];
        if (isnan(v) && d->required)
            return ev_err_set(err, EV_EINVAL, d->name, "%s is required", d->name);
        if (!isnan(v) && !(isfinite(v) && (d->required ? v > 0.0 : v >= 0.0)))
            return ev_err_set(err, EV_EINVAL, d->name, "%s = %g must be %s", d->name, v,
                              d->required ? "> 0" : ">= 0");
        const double x = isnan(v) ? 0.0 : v;
        memcpy((char *)ph + d->offset, &x, sizeof x);
    }
    if (s->tech == MOT_IM && !(ph->l_s_h > ph->l_m_h && ph->l_r_h > ph->l_m_h))
        return ev_err_set(err, EV_EINVAL, "stator_inductance_h",
                          "the stator and rotor inductances (%g, %g H) must exceed the "
                          "magnetising inductance %g H",
                          ph->l_s_h, ph->l_r_h, ph->l_m_h);
    return EV_OK;
}

const char *mot_tech_param_name(mot_tech tech, size_t i, bool *required)
{
    if ((int)tech < 0 || tech >= MOT_TECH_COUNT || i >= tech_ops[tech]->n_params)
        return NULL;
    if (required)
        *required = tech_ops[tech]->params[i].required;
    return tech_ops[tech]->params[i].name;
}

/* ---------- tables ---------- */

static size_t min_size(size_t a, size_t b)
{
    return a < b ? a : b;
}

/* The speed cell and weight of w in the model's table; false outside its speed axis. */
static bool locate_speed(const mot_model *m, double w, size_t *i, double *u)
{
    const double *ws = m->w;
    if (w < ws[0] || w > ws[m->nw - 1])
        return false;
    if (m->uniform) {
        *i = ev_cell_index((w - ws[0]) * m->inv_dw, m->nw - 2);
        *u = (w - ws[*i]) * m->inv_dw;
        return true;
    }
    *i = min_size(ev_table_cell(ws, m->nw, w), m->nw - 2);
    *u = (w - ws[*i]) / (ws[*i + 1] - ws[*i]);
    return true;
}

/* The torque cell and weight of t in the model's table; false outside its torque axis. */
static bool locate_torque(const mot_model *m, double t, size_t *j, double *v)
{
    const double *ts = m->t;
    if (t < ts[0] || t > ts[m->nt - 1])
        return false;
    if (m->uniform) {
        const double k = t < 0.0 ? (t - ts[0]) * m->inv_dt_neg : m->n_neg + t * m->inv_dt_pos;
        *j = ev_cell_index(k, m->nt - 2);
        *v = (t - ts[*j]) * (*j < (size_t)m->n_neg ? m->inv_dt_neg : m->inv_dt_pos);
        return true;
    }
    *j = min_size(ev_table_cell(ts, m->nt, t), m->nt - 2);
    *v = (t - ts[*j]) / (ts[*j + 1] - ts[*j]);
    return true;
}

static double bilinear(const double *z, size_t nt, size_t i, size_t j, double u, double v)
{
    const double *r0 = z + i * nt + j, *r1 = r0 + nt;
    return (1 - u) * ((1 - v) * r0[0] + v * r0[1]) + u * ((1 - v) * r1[0] + v * r1[1]);
}

/* bilinear() of the MOT_DRIVE_N quantities side by side in m->drive, the same arithmetic. */
static void bilinear_drive(const double *z, size_t nt, size_t i, size_t j, double u, double v,
                           double out[MOT_DRIVE_N])
{
    const double *r0 = z + (i * nt + j) * MOT_DRIVE_N, *r1 = r0 + nt * MOT_DRIVE_N;
    for (int q = 0; q < MOT_DRIVE_N; q++)
        out[q] = (1 - u) * ((1 - v) * r0[q] + v * r0[MOT_DRIVE_N + q]) +
                 u * ((1 - v) * r1[q] + v * r1[MOT_DRIVE_N + q]);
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
    m->idle_loss = alloc_doubles(nw);
    bool ok = m->w && m->t && m->idle_loss;
    if (physical) { /* the loss in drive, with what the inverter needs; its split apart */
        /* not zeroed: tabulate_physical writes every node (solved, or the nearest solved one's
         * copy), and zeroing the 0.6 MB was a tenth of a new motor's cost. The copper loss is
         * not kept (the total less the others): every new page costs (docs/performance.md) */
        m->drive = malloc(nw * nt * MOT_DRIVE_N * sizeof *m->drive);
        m->fe = malloc(nw * nt * sizeof *m->fe);
        m->mech = malloc(nw * sizeof *m->mech);
        m->idle = calloc(nw, sizeof *m->idle);
        ok = ok && m->drive && m->fe && m->mech && m->idle;
    } else {
        m->loss = alloc_doubles(nw * nt);
        ok = ok && m->loss;
    }
    return ok;
}

/* The table's torque axis at speed w minus the shaft torque (mot_tech_ops.torque_shift). */
static double torque_shift(const mot_model *m, double w)
{
    return m->ops && m->ops->torque_shift ? m->ops->torque_shift(m, w) : 0.0;
}

/* One node (i, j) of a physical model's table solved from hint (mot_tech_ops.solve). */
static void solve_node(mot_model *m, size_t i, int j, double shift, double *hint)
{
    mot_point p;
    m->ops->solve(m, m->w[i], m->t[j] - shift, hint, &p);
    const size_t k = i * m->nt + (size_t)j;
    const bool sq = m->ops->drive_from_squares;
    const double drive[MOT_DRIVE_N] = {
        p.loss_w, sq ? p.current_peak_a * p.current_peak_a : p.current_peak_a,
        sq ? p.modulation_index * p.modulation_index : p.modulation_index, p.power_factor};
    memcpy(m->drive + k * MOT_DRIVE_N, drive, sizeof drive);
    m->fe[k] = p.iron_w;
    m->mech[i] = p.mech_w; /* the same at every node of the row */
}

/* Evaluate the physical model on a grid: speeds 0..w_max, torques across both envelopes (in the
 * table's torque: the shaft torque plus the technology's shift at each speed). */
static void tabulate_physical(mot_model *m)
{
    const mot_ratings *r = &m->spec.ratings;
    const int n_half = m->ops->n_half; /* torque nodes on each side of zero */
    m->uniform = true;
    m->n_neg = (size_t)n_half;
    for (size_t i = 0; i < m->nw; i++)
        m->w[i] = r->max_speed_rad_s * (double)i / (double)(m->nw - 1);
    /* the shift grows with speed: the top of the axis covers the envelope's top at w_max too */
    const double top = r->peak_torque_nm + ev_fmax(torque_shift(m, m->w[m->nw - 1]), 0.0);
    for (int j = 0; j < (int)m->nt; j++)
        m->t[j] = j < n_half ? -r->generating_scale * r->peak_torque_nm * (n_half - j) / n_half
                             : top * (j - n_half) / n_half;
    m->inv_dw = (double)(m->nw - 1) / r->max_speed_rad_s;
    m->inv_dt_neg = n_half / (r->generating_scale * r->peak_torque_nm);
    m->inv_dt_pos = n_half / top;
    const int n0 = n_half; /* the table's zero torque column */
    double hint[2][MOT_HINT_N] = {{0}};
    for (size_t i = 0; i < m->nw; i++) {
        const double shift = torque_shift(m, m->w[i]);
        /* Only the nodes of cells an in-envelope point can fall in: up to the first node past
         * the envelope on each side, at the speed of the cell to the left (the envelope only
         * narrows with speed). The nodes beyond repeat the last one solved: no lookup inside
         * the envelope reads them, and solving them (past what the machine can give, so the
         * costliest points) was a third of the build. */
        const size_t i_lo = i > 0 ? i - 1 : 0, i_hi = i + 1 < m->nw ? i + 1 : i;
        const double lim = mot_torque_max_nm(m, m->w[i_lo]);
        const double lim_hi = lim + torque_shift(m, m->w[i_hi]); /* the cells on both sides */
        const double lim_lo = -r->generating_scale * lim + torque_shift(m, m->w[i_lo]);
        int j_lo = n0, j_hi = n0;
        while (j_hi + 1 < (int)m->nt && m->t[j_hi] < lim_hi)
            j_hi++;
        while (j_lo > 0 && m->t[j_lo] > lim_lo)
            j_lo--;
        /* outwards from T = 0 on each side, each node starting from its neighbour's solution;
         * the two sides' chains side by side, so that the processor overlaps their solutions
         * (each waits on its own square roots and divisions, not on the other's) */
        for (int side = 0; side < 2; side++) /* a row's first nodes from the last row's */
            if (m->ops->next_row)
                m->ops->next_row(hint[side]);
            else
                memset(hint[side], 0, sizeof hint[side]);
        const int len[2] = {j_hi - n0 + 1, n0 - j_lo}; /* n0..j_hi and n0 - 1 down to j_lo */
        for (int s = 0; s < len[0] || s < len[1]; s++)
            for (int side = 0; side < 2; side++)
                if (s < len[side])
                    solve_node(m, i, side ? n0 - 1 - s : n0 + s, shift, hint[side]);
        for (size_t j = 0; j < m->nt; j++) {
            const size_t js = j < (size_t)j_lo ? (size_t)j_lo : j > (size_t)j_hi ? (size_t)j_hi : j;
            if (js == j)
                continue;
            m->fe[i * m->nt + j] = m->fe[i * m->nt + js];
            memcpy(m->drive + (i * m->nt + j) * MOT_DRIVE_N,
                   m->drive + (i * m->nt + js) * MOT_DRIVE_N, MOT_DRIVE_N * sizeof *m->drive);
        }
        mot_point idle;
        m->ops->idle(m, m->w[i], &idle);
        m->idle[i] = idle;
        m->idle_loss[i] = idle.loss_w;
    }
}

/* Efficiency to loss: motoring P (1/eta - 1), generating |P| (1 - eta). Where the mechanical
 * power is zero (T = 0 or w = 0) the formula says nothing: those cells become holes (NaN),
 * filled from their neighbours like the measured map's own holes (fill_holes). */
static void efficiency_to_loss(mot_model *m, const double *eff)
{
    const size_t nw = m->nw, nt = m->nt;
    for (size_t i = 0; i < nw; i++)
        for (size_t j = 0; j < nt; j++) {
            const double p = m->t[j] * m->w[i], e = eff[i * nt + j];
            m->loss[i * nt + j] = p == 0.0  ? (double)NAN
                                  : p > 0.0 ? p * (1.0 / e - 1.0)
                                            : -p * (1.0 - e);
        }
}

/* Holes (NaN: a cell a measured map leaves out, outside its envelope or at 0 rpm, or where an
 * efficiency says nothing) take the loss of the nearest measured cell: first along speed at the
 * same torque, then, for cells whose whole column is empty, along torque at the same speed (the
 * mean of the two nearest when they are equally near). -1 when the table has no value at all. */
static int fill_holes(mot_model *m)
{
    const size_t nw = m->nw, nt = m->nt;
    double *src = malloc(nw * nt * sizeof *src);
    if (!src)
        return -1;
    memcpy(src, m->loss, nw * nt * sizeof *src);
    for (int pass = 0; pass < 2; pass++) {
        for (size_t i = 0; i < nw; i++)
            for (size_t j = 0; j < nt; j++) {
                if (!isnan(src[i * nt + j]))
                    continue;
                const size_t n = pass == 0 ? nw : nt, at = pass == 0 ? i : j;
                for (size_t d = 1; d < n; d++) {
                    double sum = 0.0;
                    int found = 0;
                    for (int sign = -1; sign <= 1; sign += 2) {
                        if ((sign < 0 && at < d) || (sign > 0 && at + d >= n))
                            continue;
                        const size_t k = sign < 0 ? at - d : at + d;
                        const double v = pass == 0 ? src[k * nt + j] : src[i * nt + k];
                        if (!isnan(v)) {
                            sum += v;
                            found++;
                        }
                    }
                    if (found) {
                        m->loss[i * nt + j] = sum / found;
                        break;
                    }
                }
            }
        memcpy(src, m->loss, nw * nt * sizeof *src);
    }
    bool whole = true;
    for (size_t k = 0; k < nw * nt; k++)
        whole = whole && !isnan(m->loss[k]);
    free(src);
    return whole ? 0 : -1;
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
        if (!isnan(v) && !(isfinite(v) && (ts->is_efficiency ? v > 0.0 && v <= 1.0 : v >= 0.0)))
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
    if (fill_holes(m))
        return ev_err_set(err, EV_EINVAL, "values", "the table has no value (every cell is null)");
    /* Without idle_loss_w the idle loss is the loss at T = 0 on each speed row. */
    const double t0 = ev_fmin(ev_fmax(0.0, m->t[0]), m->t[m->nt - 1]);
    const size_t j = min_size(ev_table_cell(m->t, m->nt, t0), m->nt - 2);
    const double v = (t0 - m->t[j]) / (m->t[j + 1] - m->t[j]);
    for (size_t i = 0; i < m->nw; i++)
        m->idle_loss[i] = ts->idle_loss_w
                              ? ts->idle_loss_w[i]
                              : (1 - v) * m->loss[i * m->nt + j] + v * m->loss[i * m->nt + j + 1];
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
        return ev_err_set(err, EV_EINVAL, "peak_torque_nm",
                          "ratings %g N m, %g W, %g rad/s "
                          "must be positive",
                          r->peak_torque_nm, r->peak_power_w, r->max_speed_rad_s);
    if (!(r->generating_scale > 0.0 && r->generating_scale <= 2.0))
        return ev_err_set(err, EV_EINVAL, "generating_scale",
                          "generating_scale %g outside "
                          "(0, 2]",
                          r->generating_scale);
    if (s->kind == MOT_LOSS_PHYSICAL && !((unsigned)s->tech < MOT_TECH_COUNT))
        return ev_err_set(err, EV_EINVAL, "tech", "technology %d is not one of the %d known",
                          (int)s->tech, MOT_TECH_COUNT);
    if (!(s->dc_voltage_v > 0.0 && s->dc_voltage_v < 5000.0))
        return ev_err_set(err, EV_EINVAL, "dc_voltage_v", "dc_voltage_v %g outside (0, 5000)",
                          s->dc_voltage_v);
    if (s->kind == MOT_LOSS_POLYNOMIAL &&
        (s->poly.n < 1 || s->poly.n > MOT_POLY_MAX || s->poly.n_idle > MOT_POLY_MAX))
        return ev_err_set(err, EV_EINVAL, "poly", "a polynomial needs 1 to %d terms", MOT_POLY_MAX);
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
    m->base_speed_rad_s = ev_fmin(r->peak_power_w / r->peak_torque_nm, r->max_speed_rad_s);
    const double v_hat = MOT_VOLTAGE_USE * spec->dc_voltage_v / sqrt(3.0);
    m->est_current_max_a = r->peak_power_w / (1.5 * v_hat * EST_PF);
    ev_status st = EV_OK;
    if (spec->kind == MOT_LOSS_TABLE) {
        st = load_table(m, err);
    } else if (spec->kind == MOT_LOSS_PHYSICAL) {
        m->ops = tech_ops[spec->tech];
        if (spec->given.set)
            st = given_physical(m, err);
        else
            derive_physical(m);
        /* Closed-form technologies are evaluated directly, the others tabulated. */
        if (st != EV_OK)
            ; /* the given parameters were refused */
        else if (m->ops->tabulated &&
                 !alloc_table(m, (size_t)m->ops->n_speed, 2 * (size_t)m->ops->n_half + 1, true))
            st = ev_err_set(err, EV_ENOMEM, "model", "out of memory");
        else if (m->ops->tabulated)
            tabulate_physical(m);
    }
    m->spec.drive_loss_w = NULL; /* the caller's context lives only during creation */
    m->spec.drive_loss_ctx = NULL;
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
    free(m->fe);
    free(m->mech);
    free(m->drive);
    free(m->idle_loss);
    free(m->idle);
    free(m);
}

size_t mot_model_bytes(const mot_model *m)
{
    if (!m)
        return 0;
    const size_t nodes = m->nw * m->nt, d = sizeof(double);
    size_t b = sizeof *m + (m->w ? m->nw * d : 0) + (m->t ? m->nt * d : 0) +
               (m->idle_loss ? m->nw * d : 0) + (m->idle ? m->nw * sizeof *m->idle : 0) +
               (m->mech ? m->nw * d : 0);
    b += (m->loss ? nodes * d : 0) + (m->fe ? nodes * d : 0) +
         (m->drive ? nodes * MOT_DRIVE_N * d : 0);
    return b;
}

const mot_physical *mot_model_physical(const mot_model *m)
{
    return &m->phys;
}

size_t mot_model_derived_count(const mot_model *m)
{
    return m->ops ? m->ops->n_params : 0;
}

const char *mot_model_derived(const mot_model *m, size_t i, double *value_out)
{
    if (!m->ops || i >= m->ops->n_params)
        return NULL;
    const mot_param_desc *d = &m->ops->params[i];
    memcpy(value_out, (const char *)&m->phys + d->offset, sizeof *value_out);
    return d->name;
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
    m->ops->solve(m, speed_rad_s, torque_nm, NULL, out);
    return EV_OK;
}

/* ---------- evaluation ---------- */

/* Inverter quantities estimated from torque and speed for motors without a dq model:
 * current in proportion to torque over the envelope, voltage rising with speed to base. */
static void estimate_electrical(const mot_model *m, double w, double t, double t_env,
                                mot_point *out)
{
    t_env = ev_fmax(t_env, 1e-9 * m->spec.ratings.peak_torque_nm);
    out->current_peak_a = m->est_current_max_a * ev_fmin(fabs(t) / t_env, 1.0);
    out->modulation_index =
        MOT_M_MAX_SVPWM * MOT_VOLTAGE_USE * ev_fmin(1.0, w / m->base_speed_rad_s);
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

void mot_row_at(const mot_model *m, double speed_rad_s, mot_row *out)
{
    const double w = speed_rad_s, t_max = mot_torque_max_nm(m, w);
    *out = (mot_row){.w = w, .t_max = t_max, .t_min = m->spec.ratings.generating_scale * t_max};
    const bool tabulated = m->spec.kind == MOT_LOSS_TABLE || (m->ops && m->ops->tabulated);
    out->in_table = tabulated && locate_speed(m, w, &out->i, &out->u);
    out->t_shift = m->spec.kind == MOT_LOSS_PHYSICAL && out->in_table ? torque_shift(m, w) : 0.0;
}

/* Whether torque t lies within the motor's envelope at the row's speed (eval_row's first check,
 * which says what is wrong). */
static inline bool row_within(const mot_model *m, const mot_row *row, double t)
{
    const double w = row->w, tol = 1e-9 * m->spec.ratings.peak_torque_nm;
    return w >= 0.0 && w <= m->spec.ratings.max_speed_rad_s && t <= row->t_max + tol &&
           t >= -row->t_min - tol;
}

/* A physical model's table at cell (i, j), weights (u, v): the loss and the inverter's inputs
 * (the current and modulation index from their squares where the table holds those). */
static inline void drive_at(const mot_model *m, size_t i, size_t j, double u, double v,
                            mot_drive *out)
{
    double q[MOT_DRIVE_N];
    bilinear_drive(m->drive, m->nt, i, j, u, v, q);
    const bool sq = m->ops->drive_from_squares;
    out->loss_w = q[0];
    out->current_peak_a = sq ? sqrt(ev_fmax(q[1], 0.0)) : q[1];
    out->modulation_index = sq ? sqrt(ev_fmax(q[2], 0.0)) : q[2];
    out->power_factor = ev_fmax(ev_fmin(q[3], 1.0), -1.0);
    out->inverter_active = true;
}

/* mot_eval on a row, with the loss split into its parts when split (else they stay 0). */
static inline __attribute__((always_inline)) ev_status eval_row(const mot_model *m,
                                                                const mot_row *row,
                                                                double torque_nm, bool split,
                                                                mot_point *out, ev_err *err)
{
    const double w = row->w, t = torque_nm;
    const double t_max = row->t_max, t_min = row->t_min;
    if (!row_within(m, row, t))
        return ev_err_set(err, EV_ERANGE, "torque_nm",
                          "operating point %.1f N m at %.1f rad/s "
                          "is outside the motor envelope",
                          t, w);
    mot_point p = {0}; /* polynomial and measured tables */
    if (m->ops && !m->ops->tabulated) {
        m->ops->solve(m, w, t, NULL, out);
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_POLYNOMIAL) {
        p.loss_w = ev_fmax(poly_eval(&m->spec.poly, w, t), 0.0);
        p.copper_w = p.loss_w;
        estimate_electrical(m, w, t, t >= 0.0 ? t_max : t_min, &p);
        *out = p;
        return EV_OK;
    }
    const size_t i = row->i;
    const double u = row->u;
    size_t j;
    double v;
    if (!row->in_table || !locate_torque(m, t + row->t_shift, &j, &v))
        return ev_err_set(err, EV_ERANGE, "torque_nm",
                          "operating point %.1f N m at %.1f rad/s "
                          "is outside the loss table",
                          t, w);
    if (m->spec.kind == MOT_LOSS_TABLE) {
        p.loss_w = bilinear(m->loss, m->nt, i, j, u, v);
        p.copper_w = p.loss_w;
        estimate_electrical(m, w, t, t >= 0.0 ? t_max : t_min, &p);
        *out = p;
        return EV_OK;
    }
    /* a physical model's: written in place, every field */
    mot_drive md;
    drive_at(m, i, j, u, v, &md);
    out->loss_w = md.loss_w;
    out->iron_w = split ? bilinear(m->fe, m->nt, i, j, u, v) : 0.0;
    out->mech_w = split ? (1 - u) * m->mech[i] + u * m->mech[i + 1] : 0.0;
    out->copper_w = split ? ev_fmax(md.loss_w - out->iron_w - out->mech_w, 0.0) : 0.0;
    out->current_peak_a = md.current_peak_a;
    out->modulation_index = md.modulation_index;
    out->power_factor = md.power_factor;
    out->inverter_active = true;
    out->feasible = true;
    return EV_OK;
}

static ev_status eval_active(const mot_model *m, double speed_rad_s, double torque_nm, bool split,
                             mot_point *out, ev_err *err)
{
    mot_row row;
    mot_row_at(m, speed_rad_s, &row);
    return eval_row(m, &row, torque_nm, split, out, err);
}

ev_status mot_eval_row(const mot_model *m, const mot_row *row, double torque_nm, mot_point *out,
                       ev_err *err)
{
    return eval_row(m, row, torque_nm, false, out, err);
}

ev_status mot_eval_row_drive(const mot_model *m, const mot_row *row, double torque_nm,
                             mot_drive *out, ev_err *err)
{
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->ops->tabulated) { /* eval_row's path for it */
        size_t j;
        double v;
        if (!row_within(m, row, torque_nm) || !row->in_table ||
            !locate_torque(m, torque_nm + row->t_shift, &j, &v))
            return eval_row(m, row, torque_nm, false, &(mot_point){0}, err); /* its error */
        drive_at(m, row->i, j, row->u, v, out);
        return EV_OK;
    }
    mot_point p;
    const ev_status st = eval_row(m, row, torque_nm, false, &p, err);
    if (st == EV_OK)
        *out = (mot_drive){p.loss_w, p.current_peak_a, p.modulation_index, p.power_factor,
                           p.inverter_active};
    return st;
}

ev_status mot_eval(const mot_model *m, double speed_rad_s, double torque_nm, mot_point *out,
                   ev_err *err)
{
    return eval_active(m, speed_rad_s, torque_nm, true, out, err);
}

ev_status mot_eval_drive(const mot_model *m, double speed_rad_s, double torque_nm, mot_point *out,
                         ev_err *err)
{
    return eval_active(m, speed_rad_s, torque_nm, false, out, err);
}

/* The idle table's cell and weight at speed w, within the table (mot_eval_idle's). */
static inline void idle_cell(const mot_model *m, double w, size_t *i, double *u)
{
    /* a uniform grid's cell by its step first (the cell bisection finds, checked) */
    const size_t guess = m->uniform ? (size_t)((w - m->w[0]) * m->inv_dw) : 0;
    *i = min_size(ev_table_cell_from(m->w, m->nw, w, guess), m->nw - 2);
    *u = m->uniform ? (w - m->w[*i]) * m->inv_dw : (w - m->w[*i]) / (m->w[*i + 1] - m->w[*i]);
}

ev_status mot_eval_idle(const mot_model *m, double speed_rad_s, mot_point *out, ev_err *err)
{
    const double w = speed_rad_s;
    if (!(w >= 0.0 && w <= m->spec.ratings.max_speed_rad_s))
        return ev_err_set(err, EV_ERANGE, "speed_rad_s", "speed %.1f rad/s is outside [0, %.1f]", w,
                          m->spec.ratings.max_speed_rad_s);
    mot_point p = {.feasible = true, .power_factor = 1.0};
    if (m->ops && !m->ops->idle_tabulated) {
        m->ops->idle(m, w, out);
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_POLYNOMIAL) {
        const mot_poly *q = &m->spec.poly;
        double s = 0.0;
        if (q->n_idle == 0)
            s = poly_eval(q, w, 0.0);
        for (size_t k = 0; k < q->n_idle; k++)
            s += q->idle_k[k] * pow(w, q->idle_i[k]);
        p.loss_w = p.mech_w = ev_fmax(s, 0.0);
        *out = p;
        return EV_OK;
    }
    if (w < m->w[0] || w > m->w[m->nw - 1])
        return ev_err_set(err, EV_ERANGE, "speed_rad_s", "speed %.1f rad/s is outside the table",
                          w);
    size_t i;
    double u;
    idle_cell(m, w, &i, &u);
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

ev_status mot_eval_idle_drive(const mot_model *m, double speed_rad_s, mot_drive *out,
                              double *copper_w, ev_err *err)
{
    const double w = speed_rad_s;
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->ops->idle == mot_idle_unexcited && w >= 0.0 &&
        w <= m->spec.ratings.max_speed_rad_s) { /* mot_idle_unexcited's point: its loss alone */
        *out = (mot_drive){mot_mech_loss_w(&m->phys, w), 0.0, 0.0, 1.0, false};
        *copper_w = 0.0;
        return EV_OK;
    }
    if (m->spec.kind == MOT_LOSS_PHYSICAL && m->ops->idle_tabulated && w >= m->w[0] &&
        w <= m->w[m->nw - 1] && w <= m->spec.ratings.max_speed_rad_s) {
        /* mot_eval_idle's interpolation of the idle points, of the fields read here only */
        size_t i;
        double u;
        idle_cell(m, w, &i, &u);
        const mot_point *a = &m->idle[i], *b = &m->idle[i + 1];
        *out = (mot_drive){(1 - u) * a->loss_w + u * b->loss_w,
                           (1 - u) * a->current_peak_a + u * b->current_peak_a,
                           (1 - u) * a->modulation_index + u * b->modulation_index,
                           (1 - u) * a->power_factor + u * b->power_factor,
                           a->inverter_active || b->inverter_active};
        *copper_w = (1 - u) * a->copper_w + u * b->copper_w;
        return EV_OK;
    }
    mot_point p;
    const ev_status st = mot_eval_idle(m, w, &p, err);
    if (st == EV_OK) {
        *out = (mot_drive){p.loss_w, p.current_peak_a, p.modulation_index, p.power_factor,
                           p.inverter_active};
        *copper_w = p.copper_w;
    }
    return st;
}
