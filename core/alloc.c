/*
 * alloc.c - torque distribution strategies, the switching torque and the offline maps
 * (thesis 3.2, MODEL.md 4).
 * Units: SI. Thread-safety: pure; maps are immutable once built.
 */
#include "alloc.h"

#include "ev_num.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define SCAN_N 12 /* intervals of every minimisation's scan in r (16 before 2026-12-15) */
/* in r: on a smooth minimum the loss's error is ~1e-8 of it; where the minimum sits at a table's
 * kink, at most 2e-7 of a cycle's OPT energy against 1e-5 (docs/allocation.md) */
#define R_TOL       1e-4
#define TAU_SW_SCAN 64

/* ---------- one wheel of an axle ---------- */

/* Per-wheel torque caps of one step (adhesion, braking rule); HUGE_VAL: none. */
typedef struct caps {
    double front, rear;
} caps;

static const caps NO_CAPS = {HUGE_VAL, HUGE_VAL};

/* One wheel's share of its axle's drivetrain envelope t (a NaN reads as no limit). */
static double per_wheel(const alloc_axle *a, double t)
{
    return ev_fmin(a->shared ? 0.5 * t : t, HUGE_VAL);
}

/* The largest torque at one wheel of the axle, traction or braking (0: no drivetrain). */
static double wheel_env(const alloc_axle *a, double v, bool braking)
{
    if (!a->dt)
        return 0.0;
    return per_wheel(a,
                     braking ? dt_wheel_torque_min_nm(a->dt, v) : dt_wheel_torque_max_nm(a->dt, v));
}

/* Both axles at one speed: each drivetrain's row (dt_row_at) and the wheel envelopes,
 * traction or braking, before any cap; worked out once for every bound and every loss
 * evaluation of one allocation. */
typedef struct side_env {
    double front, rear;
    const dt_row *front_row, *rear_row; /* set where the axle has a drivetrain: own or lent */
    alloc_rows *lent;                   /* the rows lent where they keep the results' motor
                                           halves (alloc_rows.keep), else NULL */
    alloc_rows own;                     /* the rows when none are lent */
} side_env;

/* wheel_env from the axle's row. */
static double row_env(const alloc_axle *a, const dt_row *row, bool braking)
{
    if (!a->dt)
        return 0.0;
    return per_wheel(a, braking ? row->wheel_min_nm : row->wheel_max_nm);
}

void alloc_rows_at(const alloc_vehicle *v, double speed_m_s, alloc_rows *out)
{
    out->speed_m_s = speed_m_s;
    out->keep = false;
    out->n_kept = 0;
    if (v->front.dt)
        dt_row_at(v->front.dt, speed_m_s, &out->front);
    if (v->rear.dt == v->front.dt && v->front.dt) /* one model on both axles: one row */
        out->rear = out->front;
    else if (v->rear.dt)
        dt_row_at(v->rear.dt, speed_m_s, &out->rear);
}

/* The envelopes at one speed from rows lent where they are at that speed, else from rows worked
 * out into out itself. */
static void side_envelopes_from(const alloc_vehicle *v, alloc_rows *rows, double speed,
                                bool braking, side_env *out)
{
    if (!rows || rows->speed_m_s != speed) {
        alloc_rows_at(v, speed, &out->own);
        rows = &out->own;
        out->lent = NULL;
    } else {
        out->lent = rows->keep ? rows : NULL;
    }
    out->front_row = &rows->front;
    out->rear_row = &rows->rear;
    out->front = row_env(&v->front, out->front_row, braking);
    out->rear = row_env(&v->rear, out->rear_row, braking);
}

static void side_envelopes(const alloc_vehicle *v, double speed, bool braking, side_env *out)
{
    side_envelopes_from(v, NULL, speed, braking, out);
}

typedef struct wheel_eval {
    double loss_w, power_w, motor_w, inverter_w, gearbox_w;
} wheel_eval;

/* The motor half of the drivetrain of row at wheel torque t in mode m (*half): kept in rows
 * where an earlier evaluation there worked it out, else worked out, and kept there while there
 * is room (else in scratch). */
static ev_status motor_half(alloc_rows *rows, const dt_row *row, double t, dt_mode m,
                            dt_half *scratch, const dt_half **half, ev_err *err)
{
    for (int i = 0; i < rows->n_kept; i++)
        if (rows->kept[i].row == row && rows->kept[i].torque_nm == t) {
            *half = &rows->kept[i].motor; /* t exactly 0 is idle, else active: one mode */
            return EV_OK;
        }
    if (rows->n_kept == ALLOC_ROWS_KEPT) {
        *half = scratch;
        return dt_eval_row_half(row, t, m, scratch, err);
    }
    alloc_kept *k = &rows->kept[rows->n_kept];
    const ev_status st = dt_eval_row_half(row, t, m, &k->motor, err);
    if (st == EV_OK) {
        k->row = row;
        k->torque_nm = t;
        rows->n_kept++;
        *half = &k->motor;
    }
    return st;
}

/* A wheel's share of its drivetrain (at the speed of its row) at wheel torque tau (idle when
 * tau is exactly zero). */
static inline ev_status wheel_loss(const alloc_axle *a, const dt_row *row, double tau, double dc_v,
                                   wheel_eval *out, ev_err *err)
{
    if (!a->dt) {
        *out = (wheel_eval){0};
        return EV_OK;
    }
    const double k = a->shared ? 2.0 : 1.0, per = a->shared ? 0.5 : 1.0; /* per = 1 / k exactly */
    dt_loss p;
    const ev_status st =
        dt_eval_row_loss(row, k * tau, tau == 0.0 ? DT_IDLE : DT_ACTIVE, dc_v, &p, err);
    if (st != EV_OK)
        return st;
    *out = (wheel_eval){p.loss_w * per, p.power_elec_w * per, p.motor_w * per, p.inverter_w * per,
                        p.gearbox_w * per};
    return EV_OK;
}

/* wheel_loss with the motor half kept in rows (alloc_rows.keep): the same result. */
static ev_status wheel_loss_kept(const alloc_axle *a, const dt_row *row, alloc_rows *rows,
                                 double tau, double dc_v, wheel_eval *out, ev_err *err)
{
    if (!a->dt) {
        *out = (wheel_eval){0};
        return EV_OK;
    }
    const double k = a->shared ? 2.0 : 1.0, per = a->shared ? 0.5 : 1.0;
    const dt_mode mode = tau == 0.0 ? DT_IDLE : DT_ACTIVE;
    dt_half scratch;
    const dt_half *h;
    dt_loss dc;
    ev_status st = motor_half(rows, row, k * tau, mode, &scratch, &h, err);
    if (st == EV_OK)
        st = dt_eval_half_dc(row, k * tau, mode, dc_v, h, &dc, err);
    if (st != EV_OK)
        return st;
    *out = (wheel_eval){dc.loss_w * per, dc.power_elec_w * per, dc.motor_w * per,
                        dc.inverter_w * per, dc.gearbox_w * per};
    return EV_OK;
}

/* Both axles have one drivetrain model, alike shared or not: at one speed (both rows are worked
 * out at the same speed) the same wheel torque gives the same point on either. */
static bool same_drivetrains(const alloc_vehicle *v)
{
    return v->front.dt && v->rear.dt == v->front.dt && v->rear.shared == v->front.shared;
}

/* A side's two wheels at tau split r; kept: the rows lent where the motor halves are kept
 * (wheel_loss_kept), or NULL (one evaluation whole each). Only a result's evaluations keep them;
 * the minimisers' trials would only crowd them. */
static inline ev_status side_eval_in(const alloc_vehicle *v, const side_env *env, alloc_rows *kept,
                                     double tau, double r, wheel_eval *f, wheel_eval *b,
                                     ev_err *err)
{
    const double tf = tau == 0.0 ? 0.0 : r * tau, tr = tau == 0.0 ? 0.0 : (1.0 - r) * tau;
    const double dc_v = v->dc_voltage_v;
    ev_status st = kept ? wheel_loss_kept(&v->front, env->front_row, kept, tf, dc_v, f, err)
                        : wheel_loss(&v->front, env->front_row, tf, dc_v, f, err);
    if (st == EV_OK && tr == tf && same_drivetrains(v)) /* the rear's is the front's */
        *b = *f;
    else if (st == EV_OK)
        st = kept ? wheel_loss_kept(&v->rear, env->rear_row, kept, tr, dc_v, b, err)
                  : wheel_loss(&v->rear, env->rear_row, tr, dc_v, b, err);
    return st;
}

static inline ev_status side_eval(const alloc_vehicle *v, const side_env *env, double tau, double r,
                                  wheel_eval *f, wheel_eval *b, ev_err *err)
{
    return side_eval_in(v, env, NULL, tau, r, f, b, err);
}

static double side_loss(const alloc_vehicle *v, const side_env *env, double tau, double r)
{
    wheel_eval f, b;
    return side_eval(v, env, tau, r, &f, &b, NULL) == EV_OK ? f.loss_w + b.loss_w : HUGE_VAL;
}

ev_status alloc_side_loss(const alloc_vehicle *v, double speed_m_s, double tau_nm, double r,
                          double *loss_w_out, ev_err *err)
{
    wheel_eval f, b;
    side_env env;
    side_envelopes(v, speed_m_s, tau_nm < 0.0, &env);
    const ev_status st = side_eval(v, &env, tau_nm, r, &f, &b, err);
    if (st == EV_OK)
        *loss_w_out = f.loss_w + b.loss_w;
    return st;
}

/* ---------- feasible r ---------- */

static double r_min_of(const alloc_vehicle *v)
{
    return ev_min(ev_max(v->front_ratio_min, 0.0), 1.0);
}

static double r_max_of(const alloc_vehicle *v)
{
    return ev_min(ev_max(v->front_ratio_max, r_min_of(v)), 1.0);
}

double alloc_single_axle_r(const alloc_vehicle *v)
{
    const double r = v->primary == ALLOC_REAR ? 0.0 : 1.0;
    return ev_min(ev_max(r, r_min_of(v)), r_max_of(v));
}

/* The vehicle's bounds on r (r_min_of, r_max_of), worked out once for the several intervals
 * and limits of one allocation. */
typedef struct r_span {
    double min, max;
} r_span;

static r_span r_span_of(const alloc_vehicle *v)
{
    return (r_span){r_min_of(v), r_max_of(v)};
}

/* Feasible interval of r for |tau| with the envelopes within the caps, r within rs and the
 * lower bound lo_extra. */
static bool r_interval(const alloc_vehicle *v, const r_span *rs, const side_env *env, double tau,
                       double lo_extra, const caps *cp, double *lo, double *hi)
{
    const double ef = ev_min(env->front, cp->front), er = ev_min(env->rear, cp->rear);
    if (!v->front.dt || !v->rear.dt) {
        *lo = *hi = v->front.dt ? 1.0 : 0.0;
        return fabs(tau) <= (v->front.dt ? ef : er) * (1.0 + 1e-12);
    }
    const double t = fabs(tau);
    *lo = ev_max(ev_max(rs->min, lo_extra), t > 0.0 ? 1.0 - er / t : 0.0);
    *hi = ev_min(rs->max, t > 0.0 ? ef / t : 1.0);
    if (*lo > *hi && *lo - *hi < 1e-12)
        *hi = *lo;
    return *lo <= *hi;
}

/* Largest side torque (magnitude) with r in [max(rs->min, lo_extra), rs->max] and the caps. */
static double side_max(const alloc_vehicle *v, const r_span *rs, const side_env *env,
                       double lo_extra, const caps *cp)
{
    const double ef = ev_min(env->front, cp->front), er = ev_min(env->rear, cp->rear);
    if (!v->front.dt)
        return er;
    if (!v->rear.dt)
        return ef;
    const double rmin = ev_max(rs->min, lo_extra), rmax = rs->max;
    double t = ef + er;
    if (rmin > 0.0)
        t = ev_min(t, ef / rmin); /* the front must take at least rmin of it */
    if (rmax < 1.0)
        t = ev_min(t, er / (1.0 - rmax)); /* the rear at least 1 - rmax */
    return t;
}

/* The envelopes alone (no drivetrain rows: nothing is evaluated). */
static double side_torque_limit(const alloc_vehicle *v, double speed_m_s, bool braking)
{
    side_env e;
    e.front = wheel_env(&v->front, speed_m_s, braking);
    e.rear = wheel_env(&v->rear, speed_m_s, braking);
    const r_span rs = r_span_of(v);
    return side_max(v, &rs, &e, 0.0, &NO_CAPS);
}

double alloc_side_torque_max_nm(const alloc_vehicle *v, double speed_m_s)
{
    return side_torque_limit(v, speed_m_s, false);
}

double alloc_side_torque_min_nm(const alloc_vehicle *v, double speed_m_s)
{
    return side_torque_limit(v, speed_m_s, true);
}

/* ---------- a speed row's wheel losses, tabulated for building a map ---------- */

#define ROW_N 128 /* wheel torque intervals of a row table: nodes at env (j / ROW_N)^2 */

/* One axle's loss at one wheel over its wheel torque at one speed, traction or braking: the
 * active loss at nodes spaced quadratically from zero to the envelope (dense at the light loads
 * where the single-axle line lies), its slopes, and the idle loss at exactly zero. Between the
 * nodes a cubic Hermite curve with three-point slopes, exact for a quadratic loss, so the
 * optimum of a split is not drawn to the nodes as it would be between straight pieces. */
typedef struct wheel_table {
    bool present;
    double env, inv_env, idle_w;
    double loss[ROW_N + 1], slope[ROW_N + 1]; /* slope: d loss / d x, x = |tau| / env */
    /* each cell's curve as a cubic in its own weight u, c[j][0] + u (c[j][1] + u (...)), and
     * 1 / its width: what an evaluation reads (NaN where a node is not finite) */
    double cubic[ROW_N][4], inv_h[ROW_N];
} wheel_table;

static double node_x(int j)
{
    return (double)j * j / ((double)ROW_N * ROW_N);
}

/* Three-point slopes on the uneven nodes (one-sided at the ends): exact for a quadratic. */
static void table_slopes(wheel_table *t)
{
    for (int j = 0; j <= ROW_N; j++) {
        const int c = j == 0 ? 1 : j == ROW_N ? ROW_N - 1 : j; /* the middle node of three */
        const double xa = node_x(c - 1), xb = node_x(c), xc = node_x(c + 1), x = node_x(j);
        const double fa = t->loss[c - 1], fb = t->loss[c], fc = t->loss[c + 1];
        /* the derivative at x of the parabola through the three points */
        t->slope[j] = fa * (2 * x - xb - xc) / ((xa - xb) * (xa - xc)) +
                      fb * (2 * x - xa - xc) / ((xb - xa) * (xb - xc)) +
                      fc * (2 * x - xa - xb) / ((xc - xa) * (xc - xb));
    }
}

/* The cubic Hermite curve of each cell (nodes' losses f0, f1, slopes times the width d0, d1) in
 * powers of u: f0 + d0 u + (3 (f1 - f0) - 2 d0 - d1) u^2 + (2 (f0 - f1) + d0 + d1) u^3. */
static void table_cubics(wheel_table *t)
{
    for (int j = 0; j < ROW_N; j++) {
        const double h = node_x(j + 1) - node_x(j);
        const double f0 = t->loss[j], f1 = t->loss[j + 1];
        const double d0 = h * t->slope[j], d1 = h * t->slope[j + 1];
        const bool ok = isfinite(f0) && isfinite(f1) && isfinite(d0) && isfinite(d1);
        t->inv_h[j] = 1.0 / h;
        t->cubic[j][0] = ok ? f0 : (double)NAN;
        t->cubic[j][1] = ok ? d0 : (double)NAN;
        t->cubic[j][2] = ok ? 3.0 * (f1 - f0) - 2.0 * d0 - d1 : (double)NAN;
        t->cubic[j][3] = ok ? 2.0 * (f0 - f1) + d0 + d1 : (double)NAN;
    }
}

typedef struct row_tables {
    wheel_table front, rear;
} row_tables;

static void wheel_table_build(const alloc_axle *a, double speed, bool braking, double dc_v,
                              wheel_table *t)
{
    t->present = a->dt != NULL;
    if (!t->present)
        return;
    dt_row row;
    dt_row_at(a->dt, speed, &row);
    t->env = row_env(a, &row, braking);
    t->inv_env = 1.0 / t->env;
    const double sign = braking ? -1.0 : 1.0;
    wheel_eval e;
    t->idle_w = wheel_loss(a, &row, 0.0, dc_v, &e, NULL) == EV_OK ? e.loss_w : HUGE_VAL;
    for (int j = 0; j <= ROW_N; j++) {
        const double tau = sign * t->env * ev_fmax(node_x(j), 1e-12);
        t->loss[j] = wheel_loss(a, &row, tau, dc_v, &e, NULL) == EV_OK ? e.loss_w : HUGE_VAL;
    }
    table_slopes(t);
    table_cubics(t);
}

/* The tabulated loss at wheel torque tau (idle at exactly zero). */
static double wheel_table_loss(const wheel_table *t, double tau)
{
    if (!t->present)
        return 0.0;
    if (tau == 0.0)
        return t->idle_w;
    const double x = ev_fmin(fabs(tau) * t->inv_env, 1.0);
    const int j = (int)ev_cell_index(ROW_N * sqrt(x), ROW_N - 1); /* x in [0, 1] */
    const double u = ev_fmin(ev_fmax((x - node_x(j)) * t->inv_h[j], 0.0), 1.0);
    const double *c = t->cubic[j];
    return c[0] + u * (c[1] + u * (c[2] + u * c[3]));
}

/* ---------- minimisation in r ---------- */

typedef struct r_ctx {
    const alloc_vehicle *v;
    const side_env *env; /* the speed's rows */
    double tau;
    const row_tables *rows; /* building a map: the row's tables, else NULL (exact) */
} r_ctx;

static double loss_at(const r_ctx *c, double r)
{
    if (c->rows) { /* side_eval's split through the tables */
        const double tf = c->tau == 0.0 ? 0.0 : r * c->tau;
        const double tr = c->tau == 0.0 ? 0.0 : (1.0 - r) * c->tau;
        return wheel_table_loss(&c->rows->front, tf) + wheel_table_loss(&c->rows->rear, tr);
    }
    return side_loss(c->v, c->env, c->tau, r);
}

static double loss_fn(const void *c, double r)
{
    return loss_at(c, r);
}

/* The losses at ED and at the primary axle alone that a minimisation looked at (NaN: not). */
typedef struct r_known {
    double ed, primary;
} r_known;

_Static_assert(SCAN_N >= 2, "an end cell's parabola reads two scan points beyond it");

/* The loss at r, kept in *r_in, *l_in where it is the lowest looked at so far. */
static double look(const r_ctx *c, double r, double *r_in, double *l_in)
{
    const double l = loss_at(c, r);
    if (l < *l_in) {
        *r_in = r;
        *l_in = l;
    }
    return l;
}

/* Whether the end cell of a scan of [lo, hi] whose best point is its end (best_k 0 or SCAN_N;
 * the scan's losses scan[]) may hold a lower loss inside, for Brent's method to refine, and the
 * lowest point it looked at there (*r_in, *l_in). Three looks, each sending the cell to Brent
 * where its loss is below the end's: next to the end (within Brent's tolerance: the loss can fall
 * steeply away from an end that an axle's envelope or a cap sets), the cell's middle, and where
 * the parabola through the middle and the next two scan points (the loss inside the interval,
 * smooth there where the end's own may jump: an axle idle at exactly zero torque) says a lower
 * loss could be. Two or three evaluations where the end is the cell's minimum, as at light load
 * where one axle alone wins, instead of Brent's 14 (docs/allocation.md). */
static bool end_cell_dips(const r_ctx *c, double lo, double hi, int best_k, const double *scan,
                          double *r_in, double *l_in)
{
    const int s = best_k == 0 ? 1 : -1;
    const double h = (hi - lo) / SCAN_N, e = best_k == 0 ? lo : hi, l_e = scan[best_k];
    if (!(look(c, e + s * ev_fmin(R_TOL, 0.25 * h), r_in, l_in) >= l_e)) /* next to the end */
        return true;
    const double l_m = look(c, e + s * 0.5 * h, r_in, l_in);
    if (!(l_m >= l_e))
        return true;
    /* in t = |r - e| / h: the middle at 0.5, the scan's next points at 1 and 2 */
    const double f1 = scan[best_k + s], f2 = scan[best_k + 2 * s];
    const double d01 = (f1 - l_m) / 0.5, d12 = f2 - f1, curv = (d12 - d01) / 1.5;
    const double t_v = curv > 0.0 ? ev_fmin(ev_fmax(0.75 - 0.5 * d01 / curv, 0.0), 1.0) : 0.0;
    const double p_v = l_m + d01 * (t_v - 0.5) + curv * (t_v - 0.5) * (t_v - 1.0);
    const double p_0 = l_m - 0.5 * d01 + 0.5 * curv; /* at the end itself */
    if (p_v >= l_e && p_0 >= l_e)
        return false;
    const double t = ev_fmax(p_0 < p_v ? 0.0 : t_v, 1.0 / 16.0);
    return !(look(c, e + s * t * h, r_in, l_in) >= l_e);
}

/* Global minimum on [lo, hi]: scan, keep ED and SA, refine between the best scan point's
 * neighbours by Brent's method (about 14 evaluations: through tabulated motor maps the loss is
 * only piecewise smooth in r, so parabolic steps help less than on a smooth function); where the
 * best is an end of the interval, only where end_cell_dips finds the end cell may hold less. */
static double minimise(const r_ctx *c, double lo, double hi, double *loss_out, r_known *known)
{
    double best_r = lo, best_l = HUGE_VAL;
    if (known)
        *known = (r_known){NAN, NAN};
    if (hi - lo <= 1e-12) {
        *loss_out = loss_at(c, lo);
        return lo;
    }
    /* ED and the primary alone are looked at after the refinement; where a scan point is
     * either (the scan's ends are the interval's), its loss is taken from the scan */
    const double r1 = ev_fmin(ev_fmax(alloc_single_axle_r(c->v), lo), hi);
    double l_ed = NAN, l1 = NAN;
    int best_k = 0;
    double scan[SCAN_N + 1];
    for (int k = 0; k <= SCAN_N; k++) {
        const double r = lo + (hi - lo) * k / SCAN_N, l = loss_at(c, r);
        scan[k] = l;
        l_ed = r == 0.5 ? l : l_ed;
        l1 = r == r1 ? l : l1;
        if (l < best_l) {
            best_l = l;
            best_r = r;
            best_k = k;
        }
    }
    const double a = lo + (hi - lo) * (best_k > 0 ? best_k - 1 : 0) / SCAN_N;
    const double b = lo + (hi - lo) * (best_k < SCAN_N ? best_k + 1 : SCAN_N) / SCAN_N;
    double r_in = best_r, l_in = HUGE_VAL; /* an end cell's points looked at inside */
    const bool inside = best_k > 0 && best_k < SCAN_N;
    if (inside || end_cell_dips(c, lo, hi, best_k, scan, &r_in, &l_in)) {
        double l_refined;
        const double r_refined = ev_brent_min(loss_fn, c, a, b, R_TOL, &l_refined);
        if (l_refined < best_l) {
            best_l = l_refined;
            best_r = r_refined;
        }
    }
    if (l_in < best_l) {
        best_l = l_in;
        best_r = r_in;
    }
    if (0.5 >= lo && 0.5 <= hi) {
        if (isnan(l_ed))
            l_ed = loss_at(c, 0.5);
        if (l_ed < best_l) {
            best_l = l_ed;
            best_r = 0.5;
        }
    }
    /* the primary axle alone wins a tie (identical axles: r = 0 and r = 1 lose the same) */
    if (isnan(l1))
        l1 = loss_at(c, r1);
    if (l1 <= best_l * (1.0 + 1e-12)) {
        best_l = ev_fmin(l1, best_l);
        best_r = r1;
    }
    if (known)
        *known = (r_known){l_ed, l1};
    *loss_out = best_l;
    return best_r;
}

/* The optimum r on [lo, hi] (a feasible interval) and its loss. */
static double optimum_in(const alloc_vehicle *v, const row_tables *rows, const side_env *env,
                         double tau, double lo, double hi, double *loss_out, r_known *known)
{
    const r_ctx c = {v, env, tau, rows};
    if (tau == 0.0) { /* both drivetrains idle whatever r is: the lowest feasible r */
        if (known)
            *known = (r_known){NAN, NAN};
        *loss_out = loss_at(&c, lo);
        return lo;
    }
    return minimise(&c, lo, hi, loss_out, known);
}

/* alloc_optimum with the losses from a row's tables (rows not NULL) or exact. */
static ev_status optimum_at(const alloc_vehicle *v, const row_tables *rows, double speed_m_s,
                            double tau_nm, double r_lo_extra, double *r_out, double *loss_w_out,
                            ev_err *err)
{
    double lo, hi;
    side_env env;
    side_envelopes(v, speed_m_s, tau_nm < 0.0, &env);
    const r_span rs = r_span_of(v);
    if (!r_interval(v, &rs, &env, tau_nm, r_lo_extra, &NO_CAPS, &lo, &hi))
        return ev_err_set(err, EV_ERANGE, "tau_nm",
                          "side torque %.1f N m at %.2f m/s exceeds "
                          "the drivetrains",
                          tau_nm, speed_m_s);
    if (!loss_w_out && (hi - lo <= 1e-12 || tau_nm == 0.0)) { /* r is lo: no loss to evaluate */
        *r_out = lo;
        return EV_OK;
    }
    double l;
    const double r = optimum_in(v, rows, &env, tau_nm, lo, hi, &l, NULL);
    *r_out = r;
    if (loss_w_out)
        *loss_w_out = l;
    return EV_OK;
}

ev_status alloc_optimum(const alloc_vehicle *v, double speed_m_s, double tau_nm, double r_lo_extra,
                        double *r_out, double *loss_w_out, ev_err *err)
{
    return optimum_at(v, NULL, speed_m_s, tau_nm, r_lo_extra, r_out, loss_w_out, err);
}

/* A map node's r: the optimum through the row's tables; where ED or the primary axle alone
 * comes within 0.1 % of it in the tables (well beyond their error), exact losses decide between
 * the three (ED wins a tie with a split, the primary a tie with either, as in minimise), so
 * that no node loses more than ED or SA would there. */
static ev_status map_node_r(const alloc_vehicle *v, const row_tables *rows, double speed,
                            double tau, double *r_out)
{
    double lo, hi;
    side_env env;
    side_envelopes(v, speed, tau < 0.0, &env);
    const r_span rs = r_span_of(v);
    if (!r_interval(v, &rs, &env, tau, 0.0, &NO_CAPS, &lo, &hi))
        return EV_ERANGE;
    if (tau == 0.0 || hi - lo <= 1e-12) { /* r is lo: nothing to search */
        *r_out = lo;
        return EV_OK;
    }
    double l_tab; /* the tables' loss at their optimum, and at ED and the primary alone */
    r_known tab_at;
    double r = optimum_in(v, rows, &env, tau, lo, hi, &l_tab, &tab_at);
    const bool ed_ok = 0.5 >= lo && 0.5 <= hi;
    const double r1 = ev_fmin(ev_fmax(alloc_single_axle_r(v), lo), hi);
    const r_ctx c = {v, &env, tau, NULL};
    const double near = l_tab * (1.0 + 1e-3);
    /* the minimisation looked at both (ED where ed_ok): tau != 0 and hi - lo > 1e-12 here */
    if ((!ed_ok || tab_at.ed > near) && tab_at.primary > near) {
        *r_out = r;
        return EV_OK;
    }
    double best = loss_at(&c, r);
    const double l_ed = ed_ok ? loss_at(&c, 0.5) : HUGE_VAL;
    if (l_ed <= best * (1.0 + 1e-12)) { /* ED wins a tie with a split (a vanishing torque) */
        best = ev_fmin(l_ed, best);
        r = 0.5;
    }
    if (loss_at(&c, r1) <= best * (1.0 + 1e-12))
        r = r1;
    *r_out = r;
    return EV_OK;
}

/* ---------- switching torque (eq. 3.30) ---------- */

static double sa_minus_ed(const alloc_vehicle *v, const side_env *env, double tau)
{
    const double sa = side_loss(v, env, tau, alloc_single_axle_r(v)),
                 ed = side_loss(v, env, tau, 0.5);
    return sa < HUGE_VAL && ed < HUGE_VAL ? sa - ed : (double)NAN;
}

/* SA's loss over ED's at side torque sign * m, for ev_feasible_max: SA is better while <= 0. */
typedef struct sw_ctx {
    const alloc_vehicle *v;
    const side_env *env;
    double sign;
} sw_ctx;

static double sw_excess(const void *ctx, double m)
{
    const sw_ctx *c = ctx;
    return sa_minus_ed(c->v, c->env, c->sign * m);
}

alloc_regime alloc_switching_torque(const alloc_vehicle *v, double speed_m_s, bool braking,
                                    double *tau_out)
{
    *tau_out = NAN;
    const double r1 = alloc_single_axle_r(v);
    if (!v->front.dt || !v->rear.dt || !(r1 == 0.0 || r1 == 1.0))
        return ALLOC_NO_DRIVE; /* one axle, or r bounds that forbid single-axle operation */
    side_env env;
    side_envelopes(v, speed_m_s, braking, &env);
    const double ef = env.front, er = env.rear;
    const double e1 = r1 == 1.0 ? ef : er; /* the primary's envelope */
    const double lim = ev_fmin(e1, 2.0 * ev_fmin(ef, er)) * (1.0 - 1e-9);
    if (!(lim > 0.0))
        return ALLOC_NO_DRIVE;
    const double sign = braking ? -1.0 : 1.0;
    double prev_t = 0.0, prev_d = NAN;
    for (int k = 1; k <= TAU_SW_SCAN; k++) {
        const double t = lim * k / TAU_SW_SCAN, d = sa_minus_ed(v, &env, sign * t);
        if (k == 1 && d > 0.0)
            return ALLOC_ED_ALWAYS;              /* ED already better at the lightest load */
        if (k > 1 && prev_d < 0.0 && d >= 0.0) { /* the root in the bracket, to 1e-10 of it */
            const sw_ctx c = {v, &env, sign};
            *tau_out = sign * ev_feasible_max(sw_excess, &c, prev_t, t, d, 1e-10 * t, 0.0);
            return ALLOC_SWITCH;
        }
        prev_t = t;
        prev_d = d;
    }
    return ALLOC_SA_ALWAYS;
}

/* ---------- maps ---------- */

static size_t map_doubles(size_t ns, size_t nt)
{
    return 5 * ns + 2 * nt + 2 * ns * nt;
}

/* A map of ns x nt in one allocation, its arrays pointing into it. NULL: out of memory. */
static alloc_map *map_alloc(size_t ns, size_t nt)
{
    alloc_map *m = calloc(1, sizeof *m + map_doubles(ns, nt) * sizeof(double) +
                                 2 * ns * sizeof(int) + 2 * ns * nt);
    if (!m)
        return NULL;
    double *d = (double *)(m + 1);
    *m = (alloc_map){.n_speed = ns, .n_torque = nt, .speed_m_s = d};
    m->traction_nm = m->speed_m_s + ns;
    m->braking_nm = m->traction_nm + nt;
    m->r_traction = m->braking_nm + nt;
    m->r_braking = m->r_traction + ns * nt;
    m->tau_sw_traction_nm = m->r_braking + ns * nt;
    m->tau_sw_braking_nm = m->tau_sw_traction_nm + ns;
    m->single_traction_nm = m->tau_sw_braking_nm + ns;
    m->single_braking_nm = m->single_traction_nm + ns;
    m->regime_traction = (int *)(m->single_braking_nm + ns);
    m->regime_braking = m->regime_traction + ns;
    m->plain_traction = (unsigned char *)(m->regime_braking + ns);
    m->plain_braking = m->plain_traction + ns * nt;
    return m;
}

static bool is_single(double r)
{
    return fabs(r) < 1e-9 || fabs(r - 1.0) < 1e-9;
}

/* The plain cells (alloc_map.plain_traction) of the r* table r into plain. */
static void plain_cells(const alloc_map *m, const double *r, unsigned char *plain)
{
    const size_t nt = m->n_torque;
    for (size_t i = 0; i + 1 < m->n_speed; i++)
        for (size_t j = 0; j + 1 < nt; j++) {
            const double c[4] = {r[i * nt + j], r[i * nt + j + 1], r[(i + 1) * nt + j],
                                 r[(i + 1) * nt + j + 1]};
            bool ok = true;
            for (int k = 0; k < 4; k++)
                ok = ok && !isnan(c[k]) && is_single(c[k]) == is_single(c[0]);
            plain[i * nt + j] = ok;
        }
}

/* What a map derives from its r* tables (built or read back). */
static void map_derive(alloc_map *m)
{
    plain_cells(m, m->r_traction, m->plain_traction);
    plain_cells(m, m->r_braking, m->plain_braking);
}

/* Where the optimum at speed s leaves single-axle operation, between torque nodes a (single)
 * and b (split), by bisection (the optimum's regime is what is bisected). */
static double single_line(const alloc_vehicle *v, const row_tables *rows, double s, double a,
                          double b)
{
    for (int it = 0; it < 16; it++) { /* to 1.5e-5 of the torque cell */
        const double m = 0.5 * (a + b);
        double r = 0.5;
        if (optimum_at(v, rows, s, m, 0.0, &r, NULL, NULL) == EV_OK && is_single(r))
            a = m;
        else
            b = m;
    }
    return 0.5 * (a + b);
}

/* The single-axle line of one speed row from its nodes: 0 if the first node off zero is split
 * already, the last node if every node is single-axle. */
static double row_single_line(const alloc_vehicle *v, const row_tables *rows, double s,
                              const double *ax, const double *r, size_t nt)
{
    if (!is_single(r[0]))
        return 0.0;
    for (size_t j = 1; j < nt; j++)
        if (isnan(r[j]) || !is_single(r[j]))
            return isnan(r[j]) ? ax[j - 1] : single_line(v, rows, s, ax[j - 1], ax[j]);
    return ax[nt - 1];
}

alloc_map *alloc_map_create(const alloc_vehicle *v, size_t n_speed, size_t n_torque, ev_err *err)
{
    if (n_speed < 2 || n_torque < 2 || n_speed > 1000 || n_torque > 1000) {
        ev_err_set(err, EV_EINVAL, "n_speed", "map grid %zu x %zu outside 2..1000", n_speed,
                   n_torque);
        return NULL;
    }
    alloc_map *m = map_alloc(n_speed, n_torque);
    if (!m) {
        ev_err_set(err, EV_ENOMEM, "map", "out of memory");
        return NULL;
    }
    double v_max = HUGE_VAL;
    if (v->front.dt)
        v_max = ev_fmin(v_max, dt_speed_max_m_s(v->front.dt));
    if (v->rear.dt)
        v_max = ev_fmin(v_max, dt_speed_max_m_s(v->rear.dt));
    if (!isfinite(v_max)) {
        alloc_map_free(m);
        ev_err_set(err, EV_EINVAL, "drivetrain", "a map needs at least one drivetrain");
        return NULL;
    }
    const double t_max = alloc_side_torque_max_nm(v, 0.0);
    const double b_max = alloc_side_torque_min_nm(v, 0.0);
    for (size_t i = 0; i < n_speed; i++)
        m->speed_m_s[i] = v_max * (double)i / (double)(n_speed - 1);
    /* Torque nodes spaced quadratically: dense at the light loads where cycles spend their
     * time and where the switching torque lies. */
    for (size_t j = 0; j < n_torque; j++) {
        const double u = (double)j / (double)(n_torque - 1);
        m->traction_nm[j] = t_max * u * u;
        m->braking_nm[j] = -b_max * u * u;
    }
    row_tables *rows = malloc(2 * sizeof *rows); /* traction, braking */
    if (!rows) {
        alloc_map_free(m);
        ev_err_set(err, EV_ENOMEM, "map", "out of memory");
        return NULL;
    }
    for (size_t i = 0; i < n_speed; i++) {
        const double s = m->speed_m_s[i];
        m->regime_traction[i] = (int)alloc_switching_torque(v, s, false, &m->tau_sw_traction_nm[i]);
        m->regime_braking[i] = (int)alloc_switching_torque(v, s, true, &m->tau_sw_braking_nm[i]);
        /* the row's r from its wheel-loss tables (the nodes' losses: ROW_N + 1 drivetrain
         * evaluations per axle and direction instead of about 40 per node) */
        for (int b = 0; b < 2 && v->front.dt && v->rear.dt; b++) { /* one axle: r is fixed */
            wheel_table_build(&v->front, s, b, v->dc_voltage_v, &rows[b].front);
            if (same_drivetrains(v))
                rows[b].rear = rows[b].front;
            else
                wheel_table_build(&v->rear, s, b, v->dc_voltage_v, &rows[b].rear);
        }
        for (size_t j = 0; j < n_torque; j++) {
            double r = 0.5;
            /* At zero torque r means nothing: take its limit at a vanishing torque. */
            const double tt = j ? m->traction_nm[j] : 1e-3 * m->traction_nm[1];
            const double tb = j ? m->braking_nm[j] : 1e-3 * m->braking_nm[1];
            m->r_traction[i * n_torque + j] =
                map_node_r(v, &rows[0], s, tt, &r) == EV_OK ? r : (double)NAN;
            m->r_braking[i * n_torque + j] =
                map_node_r(v, &rows[1], s, tb, &r) == EV_OK ? r : (double)NAN;
        }
        m->single_traction_nm[i] =
            row_single_line(v, &rows[0], s, m->traction_nm, m->r_traction + i * n_torque, n_torque);
        m->single_braking_nm[i] =
            row_single_line(v, &rows[1], s, m->braking_nm, m->r_braking + i * n_torque, n_torque);
    }
    free(rows);
    map_derive(m);
    return m;
}

void alloc_map_free(alloc_map *m)
{
    free(m);
}

#define MAP_MAGIC   0x4556414du /* "EVAM" */
#define MAP_VERSION 2u          /* 2: the single-axle lines */

typedef struct map_header {
    uint32_t magic, version;
    uint64_t n_speed, n_torque;
} map_header;

size_t alloc_map_serialize(const alloc_map *m, void *buf, size_t cap)
{
    const size_t nd = map_doubles(m->n_speed, m->n_torque);
    const size_t need = sizeof(map_header) + nd * sizeof(double) + 2 * m->n_speed * sizeof(int32_t);
    if (cap < need)
        return need;
    const map_header h = {MAP_MAGIC, MAP_VERSION, m->n_speed, m->n_torque};
    unsigned char *p = buf;
    memcpy(p, &h, sizeof h);
    memcpy(p + sizeof h, m->speed_m_s, nd * sizeof(double)); /* arrays are contiguous */
    int32_t *reg = (int32_t *)(void *)(p + sizeof h + nd * sizeof(double));
    for (size_t i = 0; i < m->n_speed; i++) {
        const int32_t a = m->regime_traction[i], b = m->regime_braking[i];
        memcpy(&reg[i], &a, sizeof a);
        memcpy(&reg[m->n_speed + i], &b, sizeof b);
    }
    return need;
}

alloc_map *alloc_map_deserialize(const void *buf, size_t len, ev_err *err)
{
    map_header h;
    if (len < sizeof h) {
        ev_err_set(err, EV_EINVAL, "map", "a stored map of %zu bytes is too short", len);
        return NULL;
    }
    memcpy(&h, buf, sizeof h);
    if (h.magic != MAP_MAGIC || h.version != MAP_VERSION || h.n_speed < 2 || h.n_torque < 2 ||
        h.n_speed > 1000 || h.n_torque > 1000) {
        ev_err_set(err, EV_EINVAL, "map", "not a stored map of this version");
        return NULL;
    }
    const size_t ns = (size_t)h.n_speed, nt = (size_t)h.n_torque, nd = map_doubles(ns, nt);
    if (len != sizeof h + nd * sizeof(double) + 2 * ns * sizeof(int32_t)) {
        ev_err_set(err, EV_EINVAL, "map", "a stored map of %zu bytes has the wrong size", len);
        return NULL;
    }
    alloc_map *m = map_alloc(ns, nt);
    if (!m) {
        ev_err_set(err, EV_ENOMEM, "map", "out of memory");
        return NULL;
    }
    const unsigned char *p = buf;
    memcpy(m->speed_m_s, p + sizeof h, nd * sizeof(double));
    for (size_t i = 0; i < 2 * ns; i++) {
        int32_t r;
        memcpy(&r, p + sizeof h + nd * sizeof(double) + i * sizeof r, sizeof r);
        if (r < ALLOC_SWITCH || r > ALLOC_NO_DRIVE) {
            free(m);
            ev_err_set(err, EV_EINVAL, "map", "a stored map holds an unknown regime %d", (int)r);
            return NULL;
        }
        m->regime_traction[i] = r; /* regime_braking follows regime_traction in memory */
    }
    map_derive(m);
    return m;
}

ev_status alloc_sides_for_yaw(const alloc_vehicle *v, double total_nm, double yaw_nm,
                              double track_m, double radius_m, double *left_nm_out,
                              double *right_nm_out, ev_err *err)
{
    if (yaw_nm != 0.0 && ((v->front.dt && v->front.shared) || (v->rear.dt && v->rear.shared)))
        return ev_err_set(err, EV_EINVAL, "yaw_nm",
                          "a yaw moment of %.0f N m needs independent "
                          "drivetrains: an open differential splits its torque evenly",
                          yaw_nm);
    if (!(track_m > 0.0 && radius_m > 0.0))
        return ev_err_set(err, EV_EINVAL, "track_m", "track %g m and radius %g m must be > 0",
                          track_m, radius_m);
    const double d = yaw_nm * radius_m / track_m;
    *left_nm_out = 0.5 * total_nm - d;
    *right_nm_out = 0.5 * total_nm + d;
    return EV_OK;
}

double alloc_map_r(const alloc_map *m, double speed_m_s, double tau_nm)
{
    const bool braking = tau_nm < 0.0;
    const double *ax = braking ? m->braking_nm : m->traction_nm;
    const double *r = braking ? m->r_braking : m->r_traction;
    const double *line = braking ? m->single_braking_nm : m->single_traction_nm;
    const double t_end = ax[m->n_torque - 1], v_end = m->speed_m_s[m->n_speed - 1];
    if (speed_m_s < 0.0 || speed_m_s > v_end || fabs(tau_nm) > fabs(t_end))
        return NAN;
    const double fi = speed_m_s / v_end * (double)(m->n_speed - 1);
    const double fj = sqrt(fabs(tau_nm) / fabs(t_end)) * (double)(m->n_torque - 1);
    const size_t i = ev_cell_index(fi, m->n_speed - 2), j = ev_cell_index(fj, m->n_torque - 2);
    const double u = fi - (double)i;
    const double w = (fabs(tau_nm) - fabs(ax[j])) / (fabs(ax[j + 1]) - fabs(ax[j]));
    const double c[4] = {r[i * m->n_torque + j], r[i * m->n_torque + j + 1],
                         r[(i + 1) * m->n_torque + j], r[(i + 1) * m->n_torque + j + 1]};
    const double wt[4] = {(1 - u) * (1 - w), (1 - u) * w, u * (1 - w), u * w};
    if ((braking ? m->plain_braking : m->plain_traction)[i * m->n_torque + j]) {
        /* every corner counts whatever the query's regime: the sums below, the same bits */
        double s = 0.0, sw = 0.0;
        for (int k = 0; k < 4; k++) {
            s += wt[k] * c[k];
            sw += wt[k];
        }
        return s / sw;
    }
    /* the query's regime: single-axle below the single-axle line interpolated in speed */
    const bool single = fabs(tau_nm) < fabs((1 - u) * line[i] + u * line[i + 1]);
    double s = 0.0, sw = 0.0, s_all = 0.0, sw_all = 0.0;
    for (int k = 0; k < 4; k++) { /* corners beyond the envelope drop out */
        if (isnan(c[k]))
            continue;
        s_all += wt[k] * c[k];
        sw_all += wt[k];
        if (is_single(c[k]) == single) { /* no interpolation across the regime jump */
            s += wt[k] * c[k];
            sw += wt[k];
        }
    }
    if (sw > 0.0)
        return s / sw;
    return sw_all > 0.0 ? s_all / sw_all : (double)NAN;
}

static bool node_single_axle(int regime, double tau_sw, double tau)
{
    switch ((alloc_regime)regime) {
    case ALLOC_SWITCH:
        return fabs(tau) < fabs(tau_sw);
    case ALLOC_ED_ALWAYS:
        return false;
    case ALLOC_SA_ALWAYS:
    case ALLOC_NO_DRIVE:
        break;
    }
    return true;
}

bool alloc_map_ca_single_axle(const alloc_map *m, double speed_m_s, double tau_nm)
{
    const bool braking = tau_nm < 0.0;
    const int *reg = braking ? m->regime_braking : m->regime_traction;
    const double *sw = braking ? m->tau_sw_braking_nm : m->tau_sw_traction_nm;
    const double v_end = m->speed_m_s[m->n_speed - 1];
    const double fi = ev_fmin(ev_fmax(speed_m_s / v_end, 0.0), 1.0) * (double)(m->n_speed - 1);
    const size_t i = ev_cell_index(fi, m->n_speed - 2);
    const double u = fi - (double)i;
    if (reg[i] == ALLOC_SWITCH && reg[i + 1] == ALLOC_SWITCH)
        return fabs(tau_nm) < fabs((1 - u) * sw[i] + u * sw[i + 1]);
    const bool a = node_single_axle(reg[i], sw[i], tau_nm);
    const bool b = node_single_axle(reg[i + 1], sw[i + 1], tau_nm);
    return a == b ? a : (u < 0.5 ? a : b);
}

/* ---------- the strategies ---------- */

#define STRATEGY_WIRE(name, wire, desc, map) wire,
#define STRATEGY_DESC(name, wire, desc, map) desc,
#define STRATEGY_MAP(name, wire, desc, map)  map,
static const char *const strategy_wire[] = {ALLOC_STRATEGY_LIST(STRATEGY_WIRE)};
static const char *const strategy_desc[] = {ALLOC_STRATEGY_LIST(STRATEGY_DESC)};
static const bool strategy_map[] = {ALLOC_STRATEGY_LIST(STRATEGY_MAP)};

const char *alloc_strategy_name(alloc_strategy s)
{
    return (unsigned)s < ALLOC_STRATEGY_COUNT ? strategy_wire[s] : "?";
}

const char *alloc_strategy_description(alloc_strategy s)
{
    return (unsigned)s < ALLOC_STRATEGY_COUNT ? strategy_desc[s] : "?";
}

bool alloc_strategy_from_name(const char *name, alloc_strategy *out)
{
    const int k = ev_name_index(name, strategy_wire, ALLOC_STRATEGY_COUNT);
    if (k >= 0)
        *out = (alloc_strategy)k;
    return k >= 0;
}

bool alloc_strategy_needs_map(alloc_strategy s)
{
    return (unsigned)s < ALLOC_STRATEGY_COUNT && strategy_map[s];
}

/* ---------- allocation of one side ---------- */

/* The front ratio a strategy asks for; OPT minimises within the step's feasible [lo, hi]. */
static double strategy_r(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                         const side_env *env, double speed, double tau, double lo, double hi)
{
    switch (s) {
    case ALLOC_ED:
        return 0.5;
    case ALLOC_SA:
        return alloc_single_axle_r(v);
    case ALLOC_CA:
        return alloc_map_ca_single_axle(map, speed, tau) ? alloc_single_axle_r(v) : 0.5;
    case ALLOC_ICA: {
        const double r = alloc_map_r(map, speed, tau);
        return isnan(r) ? 0.5 : r;
    }
    case ALLOC_OPT: {
        double l;
        return optimum_in(v, NULL, env, tau, lo, hi, &l, NULL);
    }
    case ALLOC_STRATEGY_COUNT:
        break;
    }
    return 0.5;
}

static inline ev_status fill_result(const alloc_vehicle *v, const side_env *env, double tau,
                                    double r, alloc_result *out, ev_err *err)
{
    wheel_eval f, b;
    const ev_status st = side_eval_in(v, env, env->lent, tau, r, &f, &b, err);
    if (st != EV_OK)
        return st;
    out->r = r;
    out->front_nm = tau == 0.0 ? 0.0 : r * tau;
    out->rear_nm = tau == 0.0 ? 0.0 : (1.0 - r) * tau;
    out->delivered_nm = tau;
    out->loss_w = f.loss_w + b.loss_w;
    out->power_elec_w = f.power_w + b.power_w;
    out->front_motor_w = f.motor_w;
    out->front_inverter_w = f.inverter_w;
    out->front_gearbox_w = f.gearbox_w;
    out->rear_motor_w = b.motor_w;
    out->rear_inverter_w = b.inverter_w;
    out->rear_gearbox_w = b.gearbox_w;
    return EV_OK;
}

/* Regenerative share of a braking demand: none below regen_min, full above regen_full. */
static double regen_fade(const alloc_vehicle *v, double speed)
{
    if (speed <= v->regen_min_m_s)
        return 0.0;
    if (speed >= v->regen_full_m_s)
        return 1.0;
    return (speed - v->regen_min_m_s) / (v->regen_full_m_s - v->regen_min_m_s);
}

/* Charging power beyond the battery's limit at share m of a braking torque, split r. */
typedef struct regen_ctx {
    const alloc_vehicle *v;
    const side_env *env;
    double tau, r, limit_w;
} regen_ctx;

static double regen_excess(const void *ctx, double m)
{
    const regen_ctx *c = ctx;
    alloc_result t;
    if (fill_result(c->v, c->env, m * c->tau, c->r, &t, NULL) != EV_OK)
        return HUGE_VAL;
    return -t.power_elec_w - c->limit_w;
}

/* The error of a side torque no split within the envelopes and caps can give. */
static ev_status beyond_drivetrains(double tau, double speed, ev_err *err)
{
    return ev_err_set(err, EV_ERANGE, "side_torque_nm",
                      "side torque %.1f N m at %.2f m/s exceeds the drivetrains", tau, speed);
}

ev_status alloc_split(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s, double speed,
                      double tau, double lo_extra, alloc_result *out, ev_err *err)
{
    side_env env;
    side_envelopes(v, speed, tau < 0.0, &env);
    double lo = 0.5, hi = 0.5;
    const r_span rs = r_span_of(v);
    if (tau != 0.0 && !r_interval(v, &rs, &env, tau, lo_extra, &NO_CAPS, &lo, &hi))
        return beyond_drivetrains(tau, speed, err);
    const double want = strategy_r(v, map, s, &env, speed, tau, lo, hi);
    return fill_result(v, &env, tau, ev_min(ev_max(want, lo), hi), out, err);
}

alloc_request alloc_request_at(double speed_m_s, double side_torque_nm)
{
    return (alloc_request){.speed_m_s = speed_m_s,
                           .side_torque_nm = side_torque_nm,
                           .decel_m_s2 = 0.0,
                           .charge_power_max_w = HUGE_VAL,
                           .front_cap_nm = HUGE_VAL,
                           .rear_cap_nm = HUGE_VAL};
}

ev_status alloc_side(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                     const alloc_request *req, alloc_result *out, ev_err *err)
{
    return alloc_side_rows(v, map, s, req, NULL, out, err);
}

/* One drivetrain: nothing to split (r is its axle's, 1 or 0, whatever the strategy), so the
 * side's torque is the axle's own, within its envelope and wheel cap, faded braking: what
 * alloc_side_rows' bounds on r give for one drivetrain (side_max, r_interval, fill_result), the
 * same bits, without them. *general: the battery's charge limit binds (rare), and the general
 * path, which holds regeneration to it, must give the result. */
ev_status alloc_one_side(const alloc_vehicle *v, const dt_row *row, alloc_rows *kept, double speed,
                         double demand, double cap_nm, double charge_power_max_w, alloc_lean *out,
                         bool *general, ev_err *err)
{
    const bool braking = demand < 0.0, front = v->front.dt != NULL;
    const alloc_axle *a = front ? &v->front : &v->rear;
    const double e = row_env(a, row, braking), t_max = ev_min(e, cap_nm);
    const double tau =
        braking ? ev_max(regen_fade(v, speed) * demand, -t_max) : ev_min(demand, t_max);
    if (tau != 0.0 && !(fabs(tau) <= t_max * (1.0 + 1e-12)))
        return beyond_drivetrains(tau, speed, err);
    wheel_eval w;
    const double t = tau == 0.0 ? 0.0 : tau; /* r tau or (1 - r) tau: tau */
    const ev_status st = kept ? wheel_loss_kept(a, row, kept, t, v->dc_voltage_v, &w, err)
                              : wheel_loss(a, row, t, v->dc_voltage_v, &w, err);
    if (st != EV_OK)
        return st;
    *general = braking && -(w.power_w + 0.0) > charge_power_max_w;
    const int k = front ? 0 : 1, o = 1 - k; /* the axle's and the other's */
    out->r = tau != 0.0 ? (front ? 1.0 : 0.0) : 0.5;
    out->delivered_nm = tau;
    out->loss_w = w.loss_w + 0.0; /* the other axle's +0.0, as fill_result adds */
    out->power_elec_w = w.power_w + 0.0;
    out->axle_nm[k] = t;
    out->motor_w[k] = w.motor_w;
    out->inverter_w[k] = w.inverter_w;
    out->gearbox_w[k] = w.gearbox_w;
    out->axle_nm[o] = out->motor_w[o] = out->inverter_w[o] = out->gearbox_w[o] = 0.0;
    out->capped = !braking && tau < demand * (1.0 - 1e-12);
    out->cap_bound = out->capped && t_max < ev_min(e, HUGE_VAL);
    return EV_OK;
}

/* An alloc_lean into an alloc_result (friction and regen_limited left to the caller). */
static void result_of(const alloc_lean *l, alloc_result *out)
{
    out->r = l->r;
    out->front_nm = l->axle_nm[0];
    out->rear_nm = l->axle_nm[1];
    out->delivered_nm = l->delivered_nm;
    out->loss_w = l->loss_w;
    out->power_elec_w = l->power_elec_w;
    out->front_motor_w = l->motor_w[0];
    out->front_inverter_w = l->inverter_w[0];
    out->front_gearbox_w = l->gearbox_w[0];
    out->rear_motor_w = l->motor_w[1];
    out->rear_inverter_w = l->inverter_w[1];
    out->rear_gearbox_w = l->gearbox_w[1];
    out->capped = l->capped;
    out->cap_bound = l->cap_bound;
}

/* alloc_side_rows for a car with one drivetrain (alloc_one_side), into an alloc_result. */
static ev_status one_drivetrain(const alloc_vehicle *v, const alloc_request *req, alloc_rows *rows,
                                const caps *cp, alloc_result *out, bool *general, ev_err *err)
{
    const double speed = req->speed_m_s;
    const bool front = v->front.dt != NULL;
    alloc_rows own;
    alloc_rows *kept = rows && rows->speed_m_s == speed && rows->keep ? rows : NULL;
    if (!rows || rows->speed_m_s != speed) {
        alloc_rows_at(v, speed, &own);
        rows = &own;
    }
    alloc_lean o;
    const ev_status st =
        alloc_one_side(v, front ? &rows->front : &rows->rear, kept, speed, req->side_torque_nm,
                       front ? cp->front : cp->rear, req->charge_power_max_w, &o, general, err);
    if (st != EV_OK || *general)
        return st;
    const double tau = o.delivered_nm, r = o.r;
    result_of(&o, out);
    out->front_nm = tau == 0.0 ? 0.0 : r * tau; /* the absent axle's too (r tau, +-0) */
    out->rear_nm = tau == 0.0 ? 0.0 : (1.0 - r) * tau;
    out->friction_nm = req->side_torque_nm < 0.0 ? req->side_torque_nm - tau : 0.0;
    return EV_OK;
}

/* The drivetrains' envelopes at the speed of rows (lent), traction or braking. */
static void two_env(const alloc_vehicle *v, alloc_rows *rows, bool braking, side_env *env)
{
    env->front_row = &rows->front;
    env->rear_row = &rows->rear;
    env->lent = rows->keep ? rows : NULL;
    env->front = row_env(&v->front, env->front_row, braking);
    env->rear = row_env(&v->rear, env->rear_row, braking);
}

/* alloc_side_rows' bounds (side_max, the braking rule's bound on r, r's interval with the caps
 * and without). */
void alloc_bounds_at(const alloc_vehicle *v, alloc_rows *rows, double speed, double demand,
                     double decel, double cap_front, double cap_rear, alloc_bounds *out)
{
    const bool braking = demand < 0.0, two = v->front.dt && v->rear.dt;
    const caps cp = {cap_front, cap_rear};
    const r_span rs = r_span_of(v);
    side_env env;
    two_env(v, rows, braking, &env);
    double lo_extra = 0.0, t_max, tau;
    if (braking) {
        const double z = ev_fmax(decel, 0.0) / EV_G_M_S2;
        if (v->braking == ALLOC_BRAKING_FRONT_FIRST && two)
            lo_extra = ev_fmin(1.0, v->stability_b_over_l + v->stability_h_over_l * z);
        t_max = side_max(v, &rs, &env, lo_extra, &cp);
        tau = ev_max(regen_fade(v, speed) * demand, -t_max);
    } else {
        t_max = side_max(v, &rs, &env, 0.0, &cp);
        tau = ev_min(demand, t_max);
    }
    *out = (alloc_bounds){.rows = rows,
                          .speed = speed,
                          .tau = tau,
                          .env_front = env.front,
                          .env_rear = env.rear,
                          .lo = 0.5,
                          .hi = 0.5,
                          .braking = braking,
                          /* one axle: r is that axle's whatever the caps */
                          .caps_set = two && (cp.front < HUGE_VAL || cp.rear < HUGE_VAL),
                          .capped = !braking && tau < demand * (1.0 - 1e-12)};
    out->feasible = tau == 0.0 || r_interval(v, &rs, &env, tau, lo_extra, &cp, &out->lo, &out->hi);
    if (tau != 0.0 && out->caps_set)
        out->feasible0 = r_interval(v, &rs, &env, tau, lo_extra, &NO_CAPS, &out->lo0, &out->hi0);
    /* as alloc_side_rows: the traction a cap held back */
    out->capped_by_cap = out->capped && t_max < side_max(v, &rs, &env, 0.0, &NO_CAPS);
}

/* The strategy's split within the bounds b and its evaluation (fill_result's), into an
 * alloc_lean; whether a cap moved r (only a cap's doing, not an envelope's, is cap_bound).
 * Inlined in both its callers, alloc_two_side (the simulation's step) and alloc_side_rows:
 * called out of line from the step, it cost four strategies 1.2 % more instructions. */
static inline __attribute__((always_inline)) ev_status
split_side(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s, const alloc_bounds *b,
           double charge_power_max_w, alloc_lean *out, bool *general, ev_err *err)
{
    const double tau = b->tau;
    if (!b->feasible)
        return beyond_drivetrains(tau, b->speed, err);
    side_env env; /* its own rows not set: the rows are lent */
    env.front = b->env_front;
    env.rear = b->env_rear;
    env.front_row = &b->rows->front;
    env.rear_row = &b->rows->rear;
    env.lent = b->rows->keep ? b->rows : NULL;
    const double want = strategy_r(v, map, s, &env, b->speed, tau, b->lo, b->hi);
    const double r = ev_min(ev_max(want, b->lo), b->hi);
    wheel_eval f, w;
    const ev_status st = side_eval_in(v, &env, env.lent, tau, r, &f, &w, err);
    if (st != EV_OK)
        return st;
    /* as split_capped: moved by a cap, or by an envelope? */
    bool bound = tau != 0.0 && r != want && b->caps_set &&
                 (!b->feasible0 || ev_min(ev_max(want, b->lo0), b->hi0) != r);
    out->r = r;
    out->delivered_nm = tau;
    out->axle_nm[0] = tau == 0.0 ? 0.0 : r * tau;
    out->axle_nm[1] = tau == 0.0 ? 0.0 : (1.0 - r) * tau;
    out->loss_w = f.loss_w + w.loss_w;
    out->power_elec_w = f.power_w + w.power_w;
    out->motor_w[0] = f.motor_w;
    out->inverter_w[0] = f.inverter_w;
    out->gearbox_w[0] = f.gearbox_w;
    out->motor_w[1] = w.motor_w;
    out->inverter_w[1] = w.inverter_w;
    out->gearbox_w[1] = w.gearbox_w;
    out->capped = b->capped;
    out->cap_bound = bound || b->capped_by_cap;
    *general = b->braking && -out->power_elec_w > charge_power_max_w;
    return EV_OK;
}

ev_status alloc_two_side(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                         const alloc_bounds *b, double charge_power_max_w, alloc_lean *out,
                         bool *general, ev_err *err)
{
    return split_side(v, map, s, b, charge_power_max_w, out, general, err);
}

/* What alloc_request_valid found wrong with req. */
static ev_status request_error(const alloc_request *req, ev_err *err)
{
    const double speed = req->speed_m_s, demand = req->side_torque_nm;
    if (!(speed >= 0.0 && isfinite(speed) && isfinite(demand)))
        return ev_err_set(err, EV_EINVAL, "speed_m_s", "request %.3g m/s, %.3g N m is not valid",
                          speed, demand);
    return ev_err_set(err, EV_EINVAL, "front_cap_nm", "wheel caps %g and %g N m must be >= 0",
                      req->front_cap_nm, req->rear_cap_nm);
}

ev_status alloc_side_rows(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                          const alloc_request *req, alloc_rows *rows, alloc_result *out,
                          ev_err *err)
{
    const double speed = req->speed_m_s, demand = req->side_torque_nm;
    if (!alloc_request_valid(speed, demand, req->front_cap_nm, req->rear_cap_nm))
        return request_error(req, err);
    if (alloc_strategy_needs_map(s) && !map)
        return ev_err_set(err, EV_EINVAL, "map", "%s needs the allocation map",
                          alloc_strategy_name(s));
    /* what a split leaves alone (fill_result writes every other field) */
    out->friction_nm = 0.0;
    out->capped = out->regen_limited = out->cap_bound = false;
    const caps cp = {req->front_cap_nm, req->rear_cap_nm};
    if (!v->front.dt != !v->rear.dt) {
        bool general = false;
        const ev_status st = one_drivetrain(v, req, rows, &cp, out, &general, err);
        if (!general)
            return st;
    }
    /* the bounds and the split (alloc_bounds_at, alloc_two_side); braking: the battery, and
     * friction takes the rest */
    alloc_rows own;
    if (!rows || rows->speed_m_s != speed) {
        alloc_rows_at(v, speed, &own);
        rows = &own;
    }
    alloc_bounds b;
    alloc_bounds_at(v, rows, speed, demand, req->decel_m_s2, cp.front, cp.rear, &b);
    alloc_lean l = {0}; /* set by split_side when it returns EV_OK (gcc -O2 cannot see it) */
    bool over = false;
    ev_status st = split_side(v, map, s, &b, req->charge_power_max_w, &l, &over, err);
    if (st != EV_OK)
        return st;
    result_of(&l, out);
    if (over) {
        /* the largest share of tau the battery can take, at the same split */
        side_env env;
        two_env(v, rows, true, &env);
        regen_ctx rc = {v, &env, b.tau, out->r, req->charge_power_max_w};
        const double a = ev_feasible_max(regen_excess, &rc, 0.0, 1.0,
                                         -out->power_elec_w - req->charge_power_max_w, 1e-15,
                                         1e-9 * fabs(req->charge_power_max_w));
        st = fill_result(v, &env, b.tau * a, out->r, out, err);
        out->regen_limited = true;
    }
    if (b.braking)
        out->friction_nm = demand - out->delivered_nm;
    return st;
}

/* ---------- braking rules ---------- */

#define BRAKING_WIRE(name, wire, desc) wire,
#define BRAKING_DESC(name, wire, desc) desc,
static const char *const braking_wire[] = {ALLOC_BRAKING_LIST(BRAKING_WIRE)};
static const char *const braking_desc[] = {ALLOC_BRAKING_LIST(BRAKING_DESC)};

const char *alloc_braking_name(alloc_braking_rule b)
{
    return (unsigned)b < ALLOC_BRAKING_COUNT ? braking_wire[b] : "?";
}

const char *alloc_braking_description(alloc_braking_rule b)
{
    return (unsigned)b < ALLOC_BRAKING_COUNT ? braking_desc[b] : "?";
}

/* R13-H Annex 5 (docs/allocation.md): the adhesion an axle may use at braking rate z, from
 * z >= 0.10 + 0.7 (k - 0.20) for k in [0.2, 0.8]: 0.2 up to z = 0.1, (z + 0.04) / 0.7 up to
 * z = 0.52; no bound beyond (adhesion alone). */
static double r13h_k_max(double z)
{
    if (z <= 0.10)
        return 0.20;
    if (z <= 0.52)
        return (z + 0.04) / 0.7;
    return HUGE_VAL;
}

void alloc_braking_caps(alloc_braking_rule rule, double z, double front_load_n, double rear_load_n,
                        double demand_n, double *front_n_out, double *rear_n_out)
{
    *front_n_out = *rear_n_out = HUGE_VAL;
    if (rule != ALLOC_BRAKING_R13H)
        return;
    const double nf = ev_fmax(front_load_n, 0.0), nr = ev_fmax(rear_load_n, 0.0);
    const double k = r13h_k_max(z);
    *front_n_out = k * nf;
    *rear_n_out = k * nr;
    if (z >= 0.15 && z <= 0.80 && nf + nr > 0.0) {
        /* the rear axle's adhesion utilisation not above the front's: T_r / N_r <= T_f / N_f
         * with T_f + T_r = demand, i.e. T_r <= demand N_r / (N_f + N_r); for z in [0.30, 0.45]
         * the inversion is allowed up to k_r = z + 0.05 */
        double rear = ev_fmax(demand_n, 0.0) * nr / (nf + nr);
        if (z >= 0.30 && z <= 0.45)
            rear = ev_fmax(rear, (z + 0.05) * nr);
        *rear_n_out = ev_fmin(*rear_n_out, rear);
    }
}

/* ---------- the primary axle ---------- */

alloc_axle_id alloc_primary_auto(const alloc_vehicle *v)
{
    if (!v->front.dt || !v->rear.dt)
        return v->front.dt ? ALLOC_FRONT : ALLOC_REAR;
    alloc_vehicle free_r = *v; /* the rule compares the axles, not the user's bounds */
    free_r.front_ratio_min = 0.0;
    free_r.front_ratio_max = 1.0;
    const double v_top = ev_fmin(dt_speed_max_m_s(v->front.dt), dt_speed_max_m_s(v->rear.dt));
    double sum_f = 0.0, sum_r = 0.0;
    for (int kv = 1; kv <= 6; kv++) {
        const double speed = ev_kmh_to_m_s(20.0 * kv);
        if (speed >= 0.95 * v_top)
            break;
        const double env =
            ev_fmin(wheel_env(&v->front, speed, false), wheel_env(&v->rear, speed, false));
        for (int kt = 1; kt <= 5; kt++) {
            const double tau = 0.05 * kt * env;
            double lf, lr;
            if (alloc_side_loss(&free_r, speed, tau, 1.0, &lf, NULL) != EV_OK ||
                alloc_side_loss(&free_r, speed, tau, 0.0, &lr, NULL) != EV_OK)
                continue;
            sum_f += lf;
            sum_r += lr;
        }
    }
    return sum_r < sum_f * (1.0 - 1e-3) ? ALLOC_REAR : ALLOC_FRONT;
}
