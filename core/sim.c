/*
 * sim.c - backward (quasi-static) and forward (PI driver) cycle simulation with a closed
 * energy ledger (MODEL.md 5).
 * Units: SI. Thread-safety: pure.
 */
#include "sim.h"

#include "ev_num.h"

#include <math.h>
#include <string.h>

#define FORWARD_DT_DEFAULT 0.01
#define DRIVER_TAU_S       0.4 /* PI driver: proportional gain m_eff / tau */
#define DRIVER_TI_S        2.0 /* integral time */

/* One axle's bookkeeping constants for a run (init_axles). */
typedef struct axle_book {
    bool present;                      /* the axle has a drivetrain */
    double hist_v_scale, hist_t_scale; /* bins per m/s and per N m; 0: no histogram */
} axle_book;

/* The two sides of one step: their demands, results and how many times each counts. */
typedef struct sides {
    int n; /* 1: both sides alike (counted twice); 2: left and right differ */
    double mult;
    double tau[2];
    alloc_result r[2];
} sides;

typedef struct sim_ctx {
    const sim_config *cfg;
    alloc_strategy strategy;
    double m_eff, v_dt_max;
    double r_w, inv_r_w; /* wheel radius and its reciprocal (wheel speed from vehicle speed) */
    bat_state bat;
    sim_result *res;
    alloc_vehicle av; /* cfg->alloc with the DC link at the battery's terminal voltage */
    axle_book book[2];
    /* Standing still (no speed, torque or yaw moment) every strategy splits nothing at r = 0.5
     * and both drivetrains idle at zero speed: where neither inverter is then active, nothing
     * of the step (DC link, battery limits, caps) reaches that result, so it is worked out once
     * and kept (still_ok: it may be; still_known: it is in still). */
    bool still_ok, still_known;
    sides still;
    alloc_lean still_lean; /* still's side for a lean step (lean_of), where still_known */
    /* the run's trace: samples written, the time of the last one (thinned traces), and whether
     * one found no room (trace_put) */
    size_t trace_m;
    double trace_last_s;
    bool trace_full;
} sim_ctx;

/* What one step did, for traces and the forward model. */
typedef struct step_out {
    double front_nm, rear_nm, r, motor_w, inverter_w, gearbox_w, battery_w, current_a;
    double delivered_force_n; /* wheel force of drivetrains and friction brakes */
} step_out;

size_t sim_step_count(const sim_config *cfg, const cyc_trace *cyc)
{
    if (!cfg->forward)
        return cyc->n - 1;
    const double dt = cfg->dt_s > 0.0 ? cfg->dt_s : FORWARD_DT_DEFAULT;
    return (size_t)ceil((cyc->time_s[cyc->n - 1] - cyc->time_s[0]) / dt - 1e-9);
}

size_t sim_trace_capacity(const sim_config *cfg, const cyc_trace *cyc, double interval_s)
{
    const size_t n = sim_step_count(cfg, cyc) + 1;
    if (!(interval_s > 0.0))
        return n;
    /* kept samples but the last lie at least interval_s (1 - 1e-9) apart, each difference
     * rounded: 2e-9 covers both */
    const double d = cyc->time_s[cyc->n - 1] - cyc->time_s[0];
    const double most = floor(d / (interval_s * (1.0 - 2e-9))) + 3.0;
    return most < (double)n ? (size_t)most : n;
}

static double v_max_of(const alloc_vehicle *a)
{
    double v = HUGE_VAL;
    if (a->front.dt)
        v = ev_fmin(v, dt_speed_max_m_s(a->front.dt));
    if (a->rear.dt)
        v = ev_fmin(v, dt_speed_max_m_s(a->rear.dt));
    return v;
}

/* Per-wheel torque caps of one step (alloc_request's front_cap_nm and rear_cap_nm). */
typedef struct wheel_caps {
    double front, rear;
} wheel_caps;

static alloc_request request(double v, double tau, const wheel_caps *wc)
{
    alloc_request q = alloc_request_at(v, tau);
    q.front_cap_nm = wc->front;
    q.rear_cap_nm = wc->rear;
    return q;
}

/* Battery excess of a traction side torque, for ev_feasible_max; keeps the feasible result. */
typedef struct traction_ctx {
    sim_ctx *c;
    double v, p_dis, best_nm;
    wheel_caps wc;
    alloc_rows *rows;
    alloc_result best;
} traction_ctx;

static double traction_excess(const void *ctx, double tau)
{
    traction_ctx *t = (traction_ctx *)ctx; /* the caller's scratch: it records the best split */
    alloc_result r;
    const alloc_request q = request(t->v, tau, &t->wc);
    if (alloc_side_rows(&t->c->av, t->c->cfg->map, t->c->strategy, &q, t->rows, &r, NULL) != EV_OK)
        return HUGE_VAL;
    const double excess = 2.0 * r.power_elec_w + t->c->cfg->aux_power_w - t->p_dis;
    if (excess <= 0.0 && tau >= t->best_nm) {
        t->best_nm = tau;
        t->best = r;
    }
    return excess;
}

/* The charging power one side may take (alloc_request.charge_power_max_w) at side torque tau:
 * half of what the pack takes beyond the aux load (p_chg: its charge limit), none asked
 * (HUGE_VAL) for traction. */
static inline double side_charge_max_w(const sim_ctx *c, double tau, double p_chg)
{
    return tau < 0.0 ? ev_fmax(0.5 * (p_chg + c->cfg->aux_power_w), 0.0) : HUGE_VAL;
}

/* Whether a side's traction torque tau drawing power_w per side keeps, with the aux load,
 * within the pack's discharge limit p_dis (braking and idling always do). */
static inline bool within_discharge(const sim_ctx *c, double tau, double power_w, double p_dis)
{
    return tau <= 0.0 || 2.0 * power_w + c->cfg->aux_power_w <= p_dis;
}

/* Allocate a side torque at speed v (the rows' speed) and hold traction within the battery's
 * discharge power. */
static ev_status allocate(sim_ctx *c, double v, double tau, double decel, const wheel_caps *wc,
                          alloc_rows *rows, double p_dis, double p_chg, alloc_result *r,
                          ev_err *err)
{
    const double aux = c->cfg->aux_power_w;
    alloc_request req = request(v, tau, wc);
    req.decel_m_s2 = decel;
    req.charge_power_max_w = side_charge_max_w(c, tau, p_chg);
    ev_status st = alloc_side_rows(&c->av, c->cfg->map, c->strategy, &req, rows, r, err);
    if (st != EV_OK || within_discharge(c, tau, r->power_elec_w, p_dis))
        return st;
    /* the largest traction the battery allows (each trial is a full allocation, OPT's too) */
    const double hi = r->delivered_nm, excess = 2.0 * r->power_elec_w + aux - p_dis;
    traction_ctx t = {.c = c, .v = v, .p_dis = p_dis, .best_nm = -1.0, .wc = *wc, .rows = rows};
    const double lo = ev_feasible_max(traction_excess, &t, 0.0, hi, excess, 1e-9 * (1.0 + hi),
                                      1e-9 * fabs(p_dis));
    if (t.best_nm == lo) {
        *r = t.best;
    } else { /* nothing feasible, not even idling: zero traction */
        const alloc_request q = request(v, lo, wc);
        st = alloc_side_rows(&c->av, c->cfg->map, c->strategy, &q, rows, r, err);
    }
    r->capped = true;
    return st;
}

static void hist_add(const axle_book *b, sim_axle *ax, double v, double tau, double dt)
{
    if (!(b->hist_v_scale > 0.0))
        return;
    const int i = (int)ev_fmin(ev_fmax(v * b->hist_v_scale, 0.0), SIM_HIST_N - 1);
    const int j = (int)ev_fmin(ev_fmax((tau + ax->hist_torque_min_nm) * b->hist_t_scale, 0.0),
                               SIM_HIST_N - 1);
    ax->hist_s[i][j] += dt;
}

/* Axle k's bookkeeping of one side's wheel torque tau and drivetrain loss, counted mult times
 * (2: both sides alike), at wheel speed w. */
static inline void axle_add(sim_ctx *c, int k, double tau, double loss, double mult, double v,
                            double w, double dt)
{
    const double h = 0.5 * mult * dt; /* one wheel's share of the step's time */
    sim_axle *ax = &c->res->axle[k];
    const double p = mult * (tau * w + loss);
    ax->energy_out_j += ev_max(p, 0.0) * dt;
    ax->energy_in_j += ev_max(-p, 0.0) * dt;
    ax->loss_j += mult * loss * dt;
    if (tau != 0.0)
        ax->active_s += h;
    else if (v > 0.0)
        ax->idle_s += h;
    hist_add(&c->book[k], ax, v, tau, h);
}

/* Per-axle bookkeeping of one side's result (axle_add for each axle with a drivetrain). */
static inline void axle_account(sim_ctx *c, const alloc_result *r, double mult, double v, double w,
                                double dt)
{
    for (int k = 0; k < 2; k++) {
        if (!c->book[k].present)
            continue;
        const double loss = k == 0 ? r->front_motor_w + r->front_inverter_w + r->front_gearbox_w
                                   : r->rear_motor_w + r->rear_inverter_w + r->rear_gearbox_w;
        axle_add(c, k, k == 0 ? r->front_nm : r->rear_nm, loss, mult, v, w, dt);
    }
}

/* An alloc_result as the lean step reads it (alloc.c's result_of the other way). */
static alloc_lean lean_of(const alloc_result *r)
{
    return (alloc_lean){.r = r->r,
                        .delivered_nm = r->delivered_nm,
                        .axle_nm = {r->front_nm, r->rear_nm},
                        .loss_w = r->loss_w,
                        .power_elec_w = r->power_elec_w,
                        .motor_w = {r->front_motor_w, r->rear_motor_w},
                        .inverter_w = {r->front_inverter_w, r->rear_inverter_w},
                        .gearbox_w = {r->front_gearbox_w, r->rear_gearbox_w},
                        .capped = r->capped,
                        .cap_bound = r->cap_bound};
}

/* still: standing still (step_demand.still). */
static ev_status allocate_sides(sim_ctx *c, bool still, double v, double tau_total, double yaw,
                                double decel, const wheel_caps *wc, alloc_rows *rows, double p_dis,
                                double p_chg, sides *sd, ev_err *err)
{
    if (still && c->still_known) {
        *sd = c->still;
        return EV_OK;
    }
    const double r_w = c->r_w;
    sd->n = yaw != 0.0 ? 2 : 1;
    sd->mult = sd->n == 2 ? 1.0 : 2.0;
    sd->tau[0] = sd->tau[1] = 0.5 * tau_total;
    if (sd->n == 2) {
        const ev_status st =
            alloc_sides_for_yaw(c->cfg->alloc, tau_total, yaw, c->cfg->veh->track_m, r_w,
                                &sd->tau[0], &sd->tau[1], err);
        if (st != EV_OK)
            return st;
    }
    /* Beyond the drivetrains' speed limit (a cycle faster than the car) they give no torque,
     * neither traction (missed) nor regeneration (the friction brakes brake); they idle at
     * their limit. */
    const bool too_fast = v > c->v_dt_max;
    for (int k = 0; k < sd->n; k++) {
        const double t = too_fast ? 0.0 : sd->tau[k];
        const ev_status st = allocate(c, too_fast ? c->v_dt_max : v, t, decel, wc, rows, p_dis,
                                      p_chg, &sd->r[k], err);
        if (st != EV_OK)
            return st;
        if (too_fast && sd->tau[k] > 0.0)
            sd->r[k].capped = true;
    }
    if (still && c->still_ok) {
        c->still = *sd;
        c->still_lean = lean_of(&sd->r[0]); /* no yaw moment standing still: sides alike */
        c->still_known = true;
    }
    return EV_OK;
}

/* Sum of a side field over the step, both sides counted (n: the sides' count, sd->n, given
 * as a constant where the caller is specialised for it). */
#define SIDES_SUM(sd, n, field)                                                                    \
    ((n) == 2 ? (sd)->mult * ((sd)->r[0].field + (sd)->r[1].field) : (sd)->mult * (sd)->r[0].field)

/* Zero-torque drag (N) of every drivetrain at speed v: what a coast-down with the drivetrains
 * coupled measured of them (their idle loss over v), for taking out of its road load. */
static double driveline_drag_n(const alloc_vehicle *a, double v)
{
    if (!(v > 0.0))
        return 0.0;
    const alloc_axle *axles[2] = {&a->front, &a->rear};
    double p = 0.0;
    for (int k = 0; k < 2; k++) {
        dt_loss l;
        if (axles[k]->dt && dt_idle_loss(axles[k]->dt, ev_fmin(v, dt_speed_max_m_s(axles[k]->dt)),
                                         &l, NULL) == EV_OK)
            p += (axles[k]->shared ? 1.0 : 2.0) * l.loss_w;
    }
    return p / v;
}

/* What a step asks alike of every strategy run over the same speeds: the demand, the wheel caps
 * before the battery, and both drivetrains' rows at the allocation's speed. */
typedef struct step_demand {
    double v, a, dt, yaw;
    veh_road_load rl; /* with the drivetrains' own drag taken out (driveline_drag_in_road_load) */
    double roll_measured_n, aero_measured_n, moved_n;
    double force, tau; /* total wheel force and torque */
    wheel_caps wc;     /* adhesion and, braking, the rule */
    double grip_n;
    bool beyond_adhesion;
    bool still; /* standing still: no speed, torque or yaw moment */
    /* at the speed the allocation takes: v, or the drivetrains' limit; standing still, not
     * worked out (speed NaN: sim_ctx.still is the result, or the allocation works them out) */
    alloc_rows rows;
    alloc_rows *at;      /* the rows the allocation takes: rows, or an earlier lead's (demand_at) */
    alloc_bounds bounds; /* a lean step's on two drivetrains (step_bounds), where bounds_known */
    bool bounds_known;
} step_demand;

/* The demand of a step from v0 to v1 over dt on grade with yaw moment; its rows those of
 * rows_from (NULL: none; not copied, d->at points at them) where those are at the same speed,
 * else worked out. */
static inline void demand_at(const sim_ctx *c, double v0, double v1, double dt, double grade,
                             double yaw, step_demand *rows_from, step_demand *d)
{
    const sim_config *cfg = c->cfg;
    const double v = 0.5 * (v0 + v1), a = (v1 - v0) / dt, r_w = c->r_w;
    d->v = v;
    d->a = a;
    d->dt = dt;
    d->yaw = yaw;
    veh_road_load_eval(cfg->veh, v, grade, &d->rl);
    d->moved_n = 0.0;
    d->roll_measured_n = d->rl.roll_n; /* as booked */
    d->aero_measured_n = d->rl.aero_n;
    if (cfg->driveline_drag_in_road_load) { /* counted once: as drivetrain loss */
        d->moved_n = ev_fmin(driveline_drag_n(cfg->alloc, v), d->rl.roll_n + d->rl.aero_n);
        const double from_roll = ev_fmin(d->moved_n, d->rl.roll_n);
        d->rl.roll_n -= from_roll;
        d->rl.aero_n -= d->moved_n - from_roll;
    }
    d->force = c->m_eff * a + veh_road_load_total_n(&d->rl);
    d->tau = d->force * r_w;
    /* Per-wheel caps: adhesion on each axle's dynamic load (MODEL.md 1) and, braking, the rule
     * on the total braking force demanded. */
    double nf, nr;
    veh_normal_loads(cfg->veh, a, grade, &nf, &nr);
    const double mu = cfg->veh->adhesion;
    d->wc = (wheel_caps){0.5 * mu * nf * r_w, 0.5 * mu * nr * r_w};
    const double brake_n = ev_fmax(-d->force, 0.0);
    d->grip_n = mu * (nf + nr) * (1.0 + 1e-9);
    d->beyond_adhesion = brake_n > d->grip_n;
    if (d->force < 0.0) {
        double cf, cr;
        alloc_braking_caps(cfg->alloc->braking, brake_n / (cfg->veh->mass_kg * EV_G_M_S2), nf, nr,
                           brake_n, &cf, &cr);
        d->wc.front = ev_fmin(d->wc.front, 0.5 * cf * r_w);
        d->wc.rear = ev_fmin(d->wc.rear, 0.5 * cr * r_w);
    }
    d->still = v == 0.0 && d->tau == 0.0 && yaw == 0.0;
    d->bounds_known = false;
    const double v_rows = v > c->v_dt_max ? c->v_dt_max : v;
    d->at = &d->rows;
    if (d->still) { /* standing still: what allocates works them out if it must */
        d->rows.speed_m_s = NAN;
        d->rows.keep = false;
        d->rows.n_kept = 0;
    } else if (rows_from && rows_from->at->speed_m_s == v_rows)
        d->at = rows_from->at;
    else
        alloc_rows_at(&c->av, v_rows, &d->rows);
}

/* The vehicle's side of the ledger for the step of demand d: what no strategy changes (the road
 * load, the kinetic and potential energy, the aux load, the distance), booked once per step
 * for all the strategies stepped together (run_backward copies it to each). */
static void vehicle_book(const sim_ctx *c, const step_demand *d, sim_result *res)
{
    const double v = d->v, dt = d->dt;
    /* More longitudinal force than all four tyres can transmit: no powertrain can follow the
     * cycle here (a step from 0 to 500 km/h in 1 ms); reported, never silently absorbed. */
    if (fabs(d->force) > d->grip_n)
        res->beyond_grip_s += dt;
    /* rolling and aero are the road load as given (a coast-down's A + B V and C V^2); the part
     * of it the drivetrain models already count is the separate driveline_drag term */
    res->rolling_j += d->roll_measured_n * v * dt;
    res->aero_j += d->aero_measured_n * v * dt;
    res->kinetic_j += c->m_eff * d->a * v * dt;
    res->driveline_drag_j += d->moved_n * v * dt;
    res->potential_j += d->rl.grade_n * v * dt;
    res->aux_j += c->cfg->aux_power_w * dt;
    res->distance_m += v * dt;
}

/* What vehicle_book booked in src, into dst (a strategy stepped with src's). */
static void vehicle_copy(sim_result *dst, const sim_result *src)
{
    dst->beyond_grip_s = src->beyond_grip_s;
    dst->rolling_j = src->rolling_j;
    dst->aero_j = src->aero_j;
    dst->kinetic_j = src->kinetic_j;
    dst->driveline_drag_j = src->driveline_drag_j;
    dst->potential_j = src->potential_j;
    dst->aux_j = src->aux_j;
    dst->distance_m = src->distance_m;
}

/* What a step's sides sum to, for the ledger (ledger_add). */
typedef struct step_sums {
    double p_sides;                        /* electrical power of the drivetrains */
    double motor_w, inverter_w, gearbox_w; /* their losses */
    double unmet_j, friction_j;            /* traction not delivered; the friction brakes' */
    bool capped, limited, bound;           /* missed the trace; regen held back; a cap bound */
} step_sums;

/* The battery's side of a step whose drivetrains draw s->p_sides (p_dis: the pack's discharge
 * limit before it): the pack's terminal power (*p_term, short of the demand by *p_short) and
 * its point (*bp); the next step's DC link. */
static inline ev_status battery_step(sim_ctx *c, const step_sums *s, double p_dis, double *p_short,
                                     double *p_term, bat_point *bp, ev_err *err)
{
    const sim_config *cfg = c->cfg;
    /* The pack delivers no more than its discharge limit (zero at soc_min): what the aux load,
     * standby and drag losses would still draw beyond it is not delivered (MODEL.md 4). The
     * allocation already keeps traction within the limit, so this binds only when those loads
     * alone exceed it; a relative tolerance keeps the allocator's feasible points untouched. */
    const double p_want = s->p_sides + cfg->aux_power_w;
    const double p_allow = ev_fmax(p_dis, 0.0);
    *p_short = p_want > p_allow * (1.0 + 1e-9) + 1e-9 ? p_want - p_allow : 0.0;
    *p_term = p_want - *p_short;
    if (*p_short > 0.0 && p_dis <= 0.0)
        c->res->soc_min_reached = true;
    const ev_status st = bat_current_for_power(cfg->bat, &c->bat, *p_term, bp, NULL, err);
    if (st == EV_OK)
        c->av.dc_voltage_v = bp->terminal_v; /* the next step's DC link: this one's sag and SOC */
    return st;
}

/* The strategy's ledger of a step of demand d (the vehicle's is vehicle_book's): what its
 * sides summed to (s), the battery's (battery_step); the battery moved on. */
static inline void ledger_add(sim_ctx *c, const step_demand *d, const step_sums *s, double p_short,
                              double p_term, const bat_point *bp)
{
    sim_result *res = c->res;
    const double dt = d->dt;
    if (s->bound) { /* the rare conditions branched on, predicted: no select of 0 each step */
        res->adhesion_limited_s += dt;
        res->adhesion_limited_steps++;
    }
    res->terminal_j += p_term * dt;
    res->internal_j += bp->ocv_v * bp->current_a * dt;
    res->battery_j += bp->loss_w * dt;
    res->regen_j += ev_fmax(-s->p_sides, 0.0) * dt;
    res->motor_j += s->motor_w * dt;
    res->inverter_j += s->inverter_w * dt;
    res->gearbox_j += s->gearbox_w * dt;
    res->friction_j += s->friction_j;
    res->unmet_j += s->unmet_j;
    if (p_short > 0.0) {
        res->undelivered_j += p_short * dt;
        res->undelivered_s += dt;
    }
    if (s->capped)
        res->trace_miss_s += dt;
    if (s->limited)
        res->regen_limited_s += dt;
    bat_state_step(c->cfg->bat, &c->bat, bp->current_a, dt);
}

/* The ledger of a step whose sides sd the allocation gave (p_dis: the pack's discharge limit
 * before it), with n = sd->n: called with n a constant, so that the common case of both sides
 * alike is compiled without the second side's terms. */
static inline ev_status step_book(sim_ctx *c, const step_demand *d, const sides *sd, int n,
                                  double p_dis, step_out *o, ev_err *err)
{
    sim_result *res = c->res;
    const double v = d->v, dt = d->dt, force = d->force;
    step_sums s = {.p_sides = SIDES_SUM(sd, n, power_elec_w)};
    double p_short, p_term;
    bat_point bp;
    const ev_status st = battery_step(c, &s, p_dis, &p_short, &p_term, &bp, err);
    if (st != EV_OK)
        return st;
    const double w = v * c->inv_r_w;
    double unmet = 0.0, friction = 0.0;
    bool capped = d->beyond_adhesion, limited = false, bound = d->beyond_adhesion;
    for (int k = 0; k < n; k++) {
        const double miss = sd->tau[k] - sd->r[k].delivered_nm;
        unmet += sd->tau[k] > 0.0 ? sd->mult * miss * w * dt : 0.0;
        friction += sd->tau[k] < 0.0 ? -sd->mult * miss * w * dt : 0.0;
        capped = capped || sd->r[k].capped;
        limited = limited || sd->r[k].regen_limited;
        bound = bound || sd->r[k].cap_bound;
        axle_account(c, &sd->r[k], sd->mult, v, w, dt);
    }
    if (v > 0.0 && c->book[0].present && c->book[1].present) {
        const bool front_on = sd->r[0].front_nm != 0.0 || (n == 2 && sd->r[1].front_nm != 0.0);
        const bool rear_on = sd->r[0].rear_nm != 0.0 || (n == 2 && sd->r[1].rear_nm != 0.0);
        res->single_axle_s += front_on != rear_on ? dt : 0.0;
    }
    /* the sides' sums once (the ledger's and the trace's) */
    s.motor_w = SIDES_SUM(sd, n, front_motor_w) + SIDES_SUM(sd, n, rear_motor_w);
    s.inverter_w = SIDES_SUM(sd, n, front_inverter_w) + SIDES_SUM(sd, n, rear_inverter_w);
    s.gearbox_w = SIDES_SUM(sd, n, front_gearbox_w) + SIDES_SUM(sd, n, rear_gearbox_w);
    s.unmet_j = unmet;
    s.friction_j = friction;
    s.capped = capped;
    s.limited = limited;
    s.bound = bound;
    ledger_add(c, d, &s, p_short, p_term, &bp);
    if (!o) /* no trace and no driver reads it */
        return EV_OK;
    const double half = 0.5 * sd->mult;
    *o = (step_out){half * (sd->r[0].front_nm + (n == 2 ? sd->r[1].front_nm : 0.0)),
                    half * (sd->r[0].rear_nm + (n == 2 ? sd->r[1].rear_nm : 0.0)),
                    n == 2 ? 0.5 * (sd->r[0].r + sd->r[1].r) : sd->r[0].r,
                    s.motor_w,
                    s.inverter_w,
                    s.gearbox_w,
                    bp.loss_w,
                    bp.current_a,
                    force - unmet / (v * dt > 0.0 ? v * dt : 1.0)};
    return EV_OK;
}

/* A strategy's allocation of the step of demand d: its sides, and the pack's discharge limit
 * it was held to (*p_dis) for the ledger's step_book. */
/* The pack's discharge and charge limits before a step of total wheel torque tau (*p_dis,
 * *p_chg); the SOC window's flags where a limit at its end meets the step's demand. */
static inline void step_limits(sim_ctx *c, double tau, double *p_dis, double *p_chg)
{
    bat_power_limits(c->cfg->bat, &c->bat, p_dis, p_chg);
    if (tau > 0.0 && *p_dis <= 0.0) /* rare: branched on, not or-ed in each step */
        c->res->soc_min_reached = true;
    if (tau < 0.0 && *p_chg <= 0.0)
        c->res->soc_max_reached = true;
}

static ev_status step_alloc(sim_ctx *c, step_demand *d, sides *sd, double *p_dis, ev_err *err)
{
    double p_chg;
    step_limits(c, d->tau, p_dis, &p_chg);
    return allocate_sides(c, d->still, d->v, d->tau, d->yaw, ev_fmax(-d->a, 0.0), &d->wc, d->at,
                          *p_dis, p_chg, sd, err);
}

/* A step of a run with no yaw moment and no trace (lean_runs): its side from alloc_one_side or
 * alloc_two_side, what alloc_side_rows gives bit for bit, booked without the sides of the
 * general path; the steps that path must take (standing still, a charge or discharge limit
 * that binds, a request alloc_side_rows refuses) are its (general). */
typedef struct lean_side {
    alloc_lean a;
    double side_nm; /* the side's demand */
    bool capped;    /* a.capped, or traction asked beyond the drivetrains' speed */
    bool general;   /* the general path's sides hold the step */
} lean_side;

/* Whether every run of c[0..n-1] may take lean steps. */
static bool lean_runs(const sim_ctx *c, size_t n, sim_trace *const *t)
{
    for (size_t i = 0; i < n; i++)
        if ((t && t[i]) || c[i].cfg->yaw_moment_nm || (!c[i].av.front.dt && !c[i].av.rear.dt))
            return false;
    return true;
}

/* The bounds of the step of demand d on a car with two drivetrains (alloc_bounds_at), worked
 * out by the first of its runs that asks (they are every run's of the configuration). */
static const alloc_bounds *step_bounds(const sim_ctx *c, step_demand *d, double speed, double t)
{
    if (!d->bounds_known) {
        alloc_bounds_at(&c->av, d->at, speed, t, ev_fmax(-d->a, 0.0), d->wc.front, d->wc.rear,
                        &d->bounds);
        d->bounds_known = true;
    }
    return &d->bounds;
}

/* step_alloc on a lean run: *ls, or where ls->general, the general path's sides *sd. */
static ev_status lean_alloc(sim_ctx *c, step_demand *d, lean_side *ls, sides *sd, double *p_dis,
                            ev_err *err)
{
    ls->general = true;
    const double v = d->v, tau = d->tau;
    if (d->still && !c->still_known)
        return step_alloc(c, d, sd, p_dis, err);
    double p_chg;
    step_limits(c, tau, p_dis, &p_chg);
    if (d->still) { /* its kept result (allocate_sides), neither traction nor braking */
        ls->a = c->still_lean;
        ls->side_nm = 0.5 * tau;
        ls->capped = ls->a.capped;
        ls->general = false;
        return EV_OK;
    }
    /* allocate_sides' and allocate's request: one side, held to the drivetrains' speed */
    const bool too_fast = v > c->v_dt_max;
    const double side = 0.5 * tau, t = too_fast ? 0.0 : side; /* allocate_sides' */
    const double speed = too_fast ? c->v_dt_max : v;
    /* the general path says what is wrong */
    bool general = !alloc_request_valid(speed, t, d->wc.front, d->wc.rear);
    if (!general) {
        alloc_rows *rows = d->at; /* at speed: demand_at */
        const double charge_max = side_charge_max_w(c, t, p_chg);
        const alloc_vehicle *av = &c->av;
        const ev_status st =
            av->front.dt && av->rear.dt
                ? alloc_two_side(av, c->cfg->map, c->strategy, step_bounds(c, d, speed, t),
                                 charge_max, &ls->a, &general, err)
                : alloc_one_side(av, av->front.dt ? &rows->front : &rows->rear,
                                 rows->keep ? rows : NULL, speed, t,
                                 av->front.dt ? d->wc.front : d->wc.rear, charge_max, &ls->a,
                                 &general, err);
        if (st != EV_OK)
            return st;
        general = general || !within_discharge(c, t, ls->a.power_elec_w, *p_dis);
    }
    if (general) /* its battery limits again: the same, and one path into allocate_sides */
        return step_alloc(c, d, sd, p_dis, err);
    ls->general = false;
    ls->side_nm = side;
    ls->capped = ls->a.capped || (too_fast && side > 0.0);
    return EV_OK;
}

/* step_book on a lean step (ls not general): both sides alike. */
static inline ev_status lean_book(sim_ctx *c, const step_demand *d, const lean_side *ls,
                                  double p_dis, ev_err *err)
{
    const double v = d->v, dt = d->dt, mult = 2.0;
    const alloc_lean *r = &ls->a;
    step_sums s = {.p_sides = mult * r->power_elec_w};
    double p_short, p_term;
    bat_point bp;
    const ev_status st = battery_step(c, &s, p_dis, &p_short, &p_term, &bp, err);
    if (st != EV_OK)
        return st;
    const double w = v * c->inv_r_w, miss = ls->side_nm - r->delivered_nm;
    s.unmet_j = 0.0 + (ls->side_nm > 0.0 ? mult * miss * w * dt : 0.0);
    s.friction_j = 0.0 + (ls->side_nm < 0.0 ? -mult * miss * w * dt : 0.0);
    s.capped = d->beyond_adhesion || ls->capped;
    s.limited = false;
    s.bound = d->beyond_adhesion || r->cap_bound;
    for (int k = 0; k < 2; k++)
        if (c->book[k].present)
            axle_add(c, k, r->axle_nm[k], r->motor_w[k] + r->inverter_w[k] + r->gearbox_w[k], mult,
                     v, w, dt);
    if (v > 0.0 && c->book[0].present && c->book[1].present)
        c->res->single_axle_s += (r->axle_nm[0] != 0.0) != (r->axle_nm[1] != 0.0) ? dt : 0.0;
    s.motor_w = mult * r->motor_w[0] + mult * r->motor_w[1];
    s.inverter_w = mult * r->inverter_w[0] + mult * r->inverter_w[1];
    s.gearbox_w = mult * r->gearbox_w[0] + mult * r->gearbox_w[1];
    ledger_add(c, d, &s, p_short, p_term, &bp);
    return EV_OK;
}

/* The ledger of a step_alloc'ed step: battery and the strategy's books (the vehicle's are
 * vehicle_book's); what it did to *o (NULL: not wanted). */
static inline ev_status step_finish(sim_ctx *c, const step_demand *d, const sides *sd, double p_dis,
                                    step_out *o, ev_err *err)
{
    return sd->n == 1 ? step_book(c, d, sd, 1, p_dis, o, err)
                      : step_book(c, d, sd, 2, p_dis, o, err);
}

/* Sample k of run c's trace t (NULL: none) at time and speed v, what its last step did (o) and
 * its battery: at index k, or thinned (sim_trace) at the next index where it is kept; last: the
 * run's final sample, always kept. */
static void trace_put(sim_ctx *c, sim_trace *t, size_t k, double time, double v, const step_out *o,
                      bool last)
{
    if (!t)
        return;
    size_t at = k;
    if (t->interval_s > 0.0) {
        if (k > 0 && !last && time - c->trace_last_s < t->interval_s * (1.0 - 1e-9))
            return;
        if (c->trace_m >= t->capacity) {
            c->trace_full = true;
            return;
        }
        at = c->trace_m++;
        c->trace_last_s = time;
    }
    double *const arr[] = {t->time_s,    t->speed_m_s, t->front_nm,   t->rear_nm,
                           t->r,         t->motor_w,   t->inverter_w, t->gearbox_w,
                           t->battery_w, t->current_a, t->soc};
    const double val[] = {time,          v,
                          o->front_nm,   o->rear_nm,
                          o->r,          o->motor_w,
                          o->inverter_w, o->gearbox_w,
                          o->battery_w,  o->current_a,
                          c->bat.soc};
    for (size_t i = 0; i < sizeof val / sizeof val[0]; i++)
        if (arr[i])
            arr[i][at] = val[i];
}

static double grade_at(const cyc_trace *cyc, size_t k)
{
    return cyc->grade_rad ? 0.5 * (cyc->grade_rad[k] + cyc->grade_rad[k + 1]) : 0.0;
}

static double yaw_at(const sim_config *cfg, size_t k)
{
    return cfg->yaw_moment_nm ? 0.5 * (cfg->yaw_moment_nm[k] + cfg->yaw_moment_nm[k + 1]) : 0.0;
}

/* A step of n runs that take lean steps (lean_runs; their demands d[lead_of[i]] worked out):
 * every run's allocation, then every run's battery and ledger, as run_backward's. Kept out of
 * line: run_backward's general loop, inlined in it, stays as the inliner sees it without. */
static __attribute__((noinline)) ev_status lean_steps(sim_ctx *c, size_t n, const size_t *lead_of,
                                                      step_demand *d, ev_err *err)
{
    lean_side ls[SIM_STRATEGIES_MAX];
    sides sd[SIM_STRATEGIES_MAX];
    double p_dis[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++) {
        const ev_status st = lean_alloc(&c[i], &d[lead_of[i]], &ls[i], &sd[i], &p_dis[i], err);
        if (st != EV_OK)
            return st;
    }
    for (size_t i = 0; i < n; i++) {
        const ev_status st = ls[i].general
                                 ? step_finish(&c[i], &d[lead_of[i]], &sd[i], p_dis[i], NULL, err)
                                 : lean_book(&c[i], &d[lead_of[i]], &ls[i], p_dis[i], err);
        if (st != EV_OK)
            return st;
    }
    return EV_OK;
}

/* Whether runs a and b have the same rows at every speed: the same drivetrain models on the
 * same axles, and the same speed limit of the drivetrains. */
static bool same_rows(const sim_ctx *a, const sim_ctx *b)
{
    return a->av.front.dt == b->av.front.dt && a->av.rear.dt == b->av.rear.dt &&
           a->v_dt_max == b->v_dt_max;
}

/* Every run's allocation of a step on the general path (the demand of run i d[lead_of[i]]), then
 * every run's battery and ledger: each run's battery is a chain from step to step (the DC link
 * and SOC its allocation waits on), and side by side the processor overlaps them. Traces t
 * (NULL: none) take sample k at time and speed v, as the step starts; o[i] what run i's step
 * did, for its trace. */
static inline ev_status general_steps(sim_ctx *c, size_t n, const size_t *lead_of, step_demand *d,
                                      step_out *o, sim_trace *const *t, size_t k, double time,
                                      double v, ev_err *err)
{
    sides sd[SIM_STRATEGIES_MAX];
    double p_dis[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++) {
        const ev_status st = step_alloc(&c[i], &d[lead_of[i]], &sd[i], &p_dis[i], err);
        if (st != EV_OK)
            return st;
    }
    for (size_t i = 0; i < n; i++) {
        sim_trace *ti = t ? t[i] : NULL;
        trace_put(&c[i], ti, k, time, v, &o[i], false);
        const ev_status st =
            step_finish(&c[i], &d[lead_of[i]], &sd[i], p_dis[i], ti ? &o[i] : NULL, err);
        if (st != EV_OK)
            return st;
    }
    return EV_OK;
}

/* The runs' last trace samples (k, at time and speed v) and step counts; a run whose lead
 * (lead_of) booked the vehicle's side of its steps (vehicle_book) gets the lead's books. */
static void runs_end(sim_ctx *c, size_t n, const size_t *lead_of, const step_out *o,
                     sim_trace *const *t, size_t k, double time, double v, size_t n_steps)
{
    for (size_t i = 0; i < n; i++) {
        trace_put(&c[i], t ? t[i] : NULL, k, time, v, &o[i], true);
        if (t && t[i])
            t[i]->n_kept = t[i]->interval_s > 0.0 ? c[i].trace_m : k + 1;
        c[i].res->n_steps = n_steps;
        if (lead_of[i] != i)
            vehicle_copy(c[i].res, c[lead_of[i]].res);
    }
}

/* The backward model for n runs stepped together (c[i], traces t[i]; t may be NULL): the runs
 * of one configuration (lead[i], the first of them) share each step's demand, worked out once
 * (lead NULL: all of c[0]'s); then lean_steps or general_steps. */
static ev_status run_backward(sim_ctx *c, size_t n, const size_t *lead, const cyc_trace *cyc,
                              sim_trace *const *t, ev_err *err)
{
    step_out o[SIM_STRATEGIES_MAX] = {{0}};
    step_demand d[SIM_STRATEGIES_MAX];
    const bool lean = lean_runs(c, n, t);
    size_t lead_of[SIM_STRATEGIES_MAX], runs_of[SIM_STRATEGIES_MAX] = {0};
    for (size_t i = 0; i < n; i++) {
        lead_of[i] = lead ? lead[i] : 0;
        runs_of[lead_of[i]]++;
    }
    /* the first lead with the same drivetrain models: its rows are this lead's too (two cars
     * that differ in what the rows do not read, as a batch's masses), where neither keeps the
     * motor halves of several runs in them */
    size_t rows_of[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++) {
        rows_of[i] = i;
        for (size_t h = 0; h < i && rows_of[i] == i; h++)
            if (lead_of[h] == h && runs_of[h] == 1 && runs_of[i] == 1 && same_rows(&c[h], &c[i]))
                rows_of[i] = h;
    }
    for (size_t k = 0; k + 1 < cyc->n; k++) {
        const double dt = cyc->time_s[k + 1] - cyc->time_s[k];
        for (size_t g = 0; g < n; g++) {
            if (lead_of[g] != g)
                continue;
            demand_at(&c[g], cyc->speed_m_s[k], cyc->speed_m_s[k + 1], dt, grade_at(cyc, k),
                      yaw_at(c[g].cfg, k), rows_of[g] != g ? &d[rows_of[g]] : NULL, &d[g]);
            d[g].rows.keep = runs_of[g] > 1; /* the runs' evaluations at the step's speed share
                                                their motor halves (alloc_rows) */
            vehicle_book(&c[g], &d[g], c[g].res);
        }
        if (lean) {
            const ev_status st = lean_steps(c, n, lead_of, d, err);
            if (st != EV_OK)
                return st;
            continue;
        }
        const ev_status st =
            general_steps(c, n, lead_of, d, o, t, k, cyc->time_s[k], cyc->speed_m_s[k], err);
        if (st != EV_OK)
            return st;
    }
    runs_end(c, n, lead_of, o, t, cyc->n - 1, cyc->time_s[cyc->n - 1], cyc->speed_m_s[cyc->n - 1],
             cyc->n - 1);
    return EV_OK;
}

/* Cycle speed, slope and grade at time t (linear between samples). */
static void cycle_at(const cyc_trace *cyc, double t, size_t *k, double *v, double *slope,
                     double *grade)
{
    while (*k + 2 < cyc->n && cyc->time_s[*k + 1] <= t)
        (*k)++;
    const double t0 = cyc->time_s[*k], t1 = cyc->time_s[*k + 1];
    const double u = ev_fmin(ev_fmax((t - t0) / (t1 - t0), 0.0), 1.0);
    *slope = (cyc->speed_m_s[*k + 1] - cyc->speed_m_s[*k]) / (t1 - t0);
    *v = cyc->speed_m_s[*k] + u * (*slope) * (t1 - t0);
    *grade = cyc->grade_rad ? cyc->grade_rad[*k] + u * (cyc->grade_rad[*k + 1] - cyc->grade_rad[*k])
                            : 0.0;
}

/* The drivetrains' traction limit the forward model's driver holds its force to, at speed v. */
static double traction_limit_n(const sim_config *cfg, double v, double v_dt_max)
{
    return 2.0 * alloc_side_torque_max_nm(cfg->alloc, ev_fmin(v, v_dt_max)) /
           cfg->veh->wheel_radius_m;
}

/* A floor under the traction limit in speed bins up to the drivetrains' speed limit: the limit
 * does not rise with speed (alloc_side_torque_max_nm), so at a bin's upper edge it is the least
 * in the bin, and a force below that is below the limit anywhere in it. The driver works the
 * limit out only where its force is not (traction_floor_clear). */
#define TRACTION_BINS 256
typedef struct traction_floor {
    double bins_per_m_s;
    double edge[TRACTION_BINS + 1]; /* bin b: speeds edge[b] to edge[b + 1] */
    double floor_n[TRACTION_BINS];  /* the limit at edge[b + 1] */
} traction_floor;

static void traction_floor_init(const sim_config *cfg, double v_dt_max, traction_floor *f)
{
    f->bins_per_m_s = v_dt_max > 0.0 ? TRACTION_BINS / v_dt_max : 0.0;
    for (int b = 0; b <= TRACTION_BINS; b++)
        f->edge[b] = v_dt_max * (double)b / TRACTION_BINS;
    for (int b = 0; b < TRACTION_BINS; b++)
        f->floor_n[b] = traction_limit_n(cfg, f->edge[b + 1], v_dt_max);
}

/* Whether force is below the traction limit at speed v by the floor (false: not known). Only
 * the bin's upper edge matters (the limit there is the least for every speed below it); it is
 * compared, as the bin from v's product may lie one off. */
static inline bool traction_floor_clear(const traction_floor *f, double v, double force)
{
    const double x = v * f->bins_per_m_s;
    if (!(x >= 0.0 && x < TRACTION_BINS))
        return false;
    const int b = (int)x;
    return v <= f->edge[b + 1] && force < f->floor_n[b];
}

/* Forward model: a PI driver with road-load feed-forward commands a force; the vehicle
 * responds; the step then runs through the same ledger with the speeds it actually reached.
 * The new speed solves m_eff (v1 - v0)/dt = F_cmd - F_road((v0 + v1)/2) (a few fixed-point
 * passes), so the ledger closes exactly as in the backward model. The driver's force is held
 * to the drivetrains' traction limit and reads nothing a strategy decides, so the n runs of one
 * configuration c[0..n-1] (its strategies) reach the same speeds and are stepped together, as
 * the backward model's. */
static ev_status run_forward(sim_ctx *c, size_t n, const cyc_trace *cyc, sim_trace *const *t,
                             ev_err *err)
{
    const sim_config *cfg = c[0].cfg;
    const double dt = cfg->dt_s > 0.0 ? cfg->dt_s : FORWARD_DT_DEFAULT;
    const size_t n_steps = sim_step_count(cfg, cyc);
    const double m_eff = c[0].m_eff, v_dt_max = c[0].v_dt_max;
    const double kp = m_eff / DRIVER_TAU_S, ki = kp / DRIVER_TI_S;
    double v = cyc->speed_m_s[0], integ = 0.0, e2 = 0.0, e_max = 0.0;
    size_t seg = 0;
    const bool lean = lean_runs(c, n, t);
    static const size_t lead_of[SIM_STRATEGIES_MAX] = {0}; /* one configuration: c[0]'s demand */
    step_out o[SIM_STRATEGIES_MAX] = {{0}};
    step_demand d;
    traction_floor limit_floor;
    traction_floor_init(cfg, v_dt_max, &limit_floor);
    for (size_t k = 0; k < n_steps; k++) {
        const double time = cyc->time_s[0] + dt * (double)k;
        const double h = ev_fmin(dt, cyc->time_s[cyc->n - 1] - time);
        double v_ref, slope, grade, v_next, s2, g2;
        cycle_at(cyc, time, &seg, &v_ref, &slope, &grade);
        size_t seg2 = seg;
        cycle_at(cyc, time + h, &seg2, &v_next, &s2, &g2);
        const double err_v = v_ref - v;
        veh_road_load rl;
        veh_road_load_eval(cfg->veh, 0.5 * (v_ref + v_next), grade, &rl);
        const double f_want =
            m_eff * (v_next - v_ref) / h + veh_road_load_total_n(&rl) + kp * err_v + ki * integ;
        /* Traction is limited by the drivetrains (friction brakes can always brake); below the
         * floor, the force is below the limit and the limit is not needed */
        const bool clear = traction_floor_clear(&limit_floor, v, f_want);
        const double f_max = clear ? HUGE_VAL : traction_limit_n(cfg, v, v_dt_max);
        const double f_cmd = clear ? f_want : ev_fmin(f_want, f_max);
        /* The speed this force reaches, with the road load at the step's mean speed. */
        double v1 = v;
        for (int it = 0; it < 4; it++) {
            veh_road_load r2;
            veh_road_load_eval(cfg->veh, 0.5 * (v + v1), grade, &r2);
            v1 = ev_fmax(v + h * (f_cmd - veh_road_load_total_n(&r2)) / m_eff, 0.0);
        }
        const double u = (time - cyc->time_s[seg]) / (cyc->time_s[seg + 1] - cyc->time_s[seg]);
        const double yaw = cfg->yaw_moment_nm
                               ? cfg->yaw_moment_nm[seg] +
                                     u * (cfg->yaw_moment_nm[seg + 1] - cfg->yaw_moment_nm[seg])
                               : 0.0;
        demand_at(&c[0], v, v1, h, grade, yaw, NULL, &d);
        d.rows.keep = n > 1; /* the runs' evaluations at the step's speed share their motor
                                halves (alloc_rows) */
        vehicle_book(&c[0], &d, c[0].res);
        const ev_status st = lean ? lean_steps(c, n, lead_of, &d, err)
                                  : general_steps(c, n, lead_of, &d, o, t, k, time, v, err);
        if (st != EV_OK)
            return st;
        if (f_want > f_max)
            for (size_t i = 0; i < n; i++)
                c[i].res->trace_miss_s += h;
        else
            integ += err_v * h; /* anti-windup: no integration while saturated */
        e2 += err_v * err_v * h;
        e_max = ev_fmax(e_max, fabs(err_v));
        v = v1;
    }
    runs_end(c, n, lead_of, o, t, n_steps, cyc->time_s[cyc->n - 1], v, n_steps);
    for (size_t i = 0; i < n; i++) {
        c[i].res->speed_error_rms_m_s = sqrt(e2 / (cyc->time_s[cyc->n - 1] - cyc->time_s[0]));
        c[i].res->speed_error_max_m_s = e_max;
    }
    return EV_OK;
}

static void init_axles(sim_ctx *c)
{
    const alloc_axle *axles[2] = {&c->cfg->alloc->front, &c->cfg->alloc->rear};
    c->still_ok = true;
    for (int k = 0; k < 2; k++) {
        c->book[k] = (axle_book){.present = axles[k]->dt != NULL};
        if (!axles[k]->dt)
            continue;
        dt_point idle;
        c->still_ok = c->still_ok &&
                      dt_eval(axles[k]->dt, 0.0, 0.0, DT_IDLE, &idle, NULL) == EV_OK &&
                      !idle.motor.inverter_active;
        const double f = axles[k]->shared ? 0.5 : 1.0;
        sim_axle *ax = &c->res->axle[k];
        ax->hist_speed_max_m_s = dt_speed_max_m_s(axles[k]->dt);
        ax->hist_torque_max_nm = f * dt_wheel_torque_max_nm(axles[k]->dt, 0.0);
        ax->hist_torque_min_nm = f * dt_wheel_torque_min_nm(axles[k]->dt, 0.0);
        const double span_t = ax->hist_torque_max_nm + ax->hist_torque_min_nm;
        if (ax->hist_speed_max_m_s > 0.0 && span_t > 0.0) { /* else no histogram */
            c->book[k].hist_v_scale = SIM_HIST_N / ax->hist_speed_max_m_s;
            c->book[k].hist_t_scale = SIM_HIST_N / span_t;
        }
    }
}

/* A strategy's run set up: its context, its result cleared. */
static void ctx_init(sim_ctx *c, const sim_config *cfg, const cyc_trace *cyc, alloc_strategy s,
                     sim_result *out)
{
    memset(out, 0, sizeof *out);
    *c = (sim_ctx){.cfg = cfg,
                   .strategy = s,
                   .m_eff = veh_mass_eff_kg(cfg->veh),
                   .v_dt_max = v_max_of(cfg->alloc) * (1.0 - 1e-9),
                   .bat = bat_state_at(cfg->bat, cfg->soc_initial, 0.0),
                   .r_w = cfg->veh->wheel_radius_m,
                   .inv_r_w = 1.0 / cfg->veh->wheel_radius_m,
                   .res = out,
                   .av = *cfg->alloc};
    /* the DC link starts at the pack's open-circuit voltage (no current yet) */
    c->av.dc_voltage_v = bat_ocv_v(cfg->bat, cfg->soc_initial);
    init_axles(c);
    out->duration_s = cyc->time_s[cyc->n - 1] - cyc->time_s[0];
}

/* The energy balance's residual and the end SOC of a finished run. */
static void ctx_finish(const sim_ctx *c)
{
    sim_result *out = c->res;
    const double rhs = out->motor_j + out->inverter_j + out->gearbox_j + out->rolling_j +
                       out->aero_j + out->friction_j + out->kinetic_j + out->potential_j +
                       out->aux_j - out->unmet_j - out->undelivered_j - out->driveline_drag_j;
    const double scale = fabs(out->motor_j) + fabs(out->inverter_j) + fabs(out->gearbox_j) +
                         fabs(out->rolling_j) + fabs(out->aero_j) + fabs(out->friction_j) +
                         fabs(out->kinetic_j) + fabs(out->potential_j) + fabs(out->aux_j) +
                         fabs(out->unmet_j) + fabs(out->undelivered_j) +
                         fabs(out->driveline_drag_j);
    out->residual = scale > 0.0 ? (out->terminal_j - rhs) / scale : 0.0;
    out->soc_end = c->bat.soc;
}

/* A finished run's error where its thinned trace found no room (trace_put). */
static ev_status trace_room(const sim_ctx *c, const sim_trace *t, ev_err *err)
{
    if (!c->trace_full)
        return EV_OK;
    return ev_err_set(err, EV_ERANGE, "traces",
                      "a trace thinned to %g s keeps more than its %zu samples' room",
                      t->interval_s, t->capacity);
}

static ev_status check_run(const sim_config *cfg, const cyc_trace *cyc, alloc_strategy s,
                           ev_err *err)
{
    if (cyc->n < 2)
        return ev_err_set(err, EV_EINVAL, "cycle", "a cycle needs at least 2 samples");
    if (alloc_strategy_needs_map(s) && !cfg->map)
        return ev_err_set(err, EV_EINVAL, "map", "%s needs the allocation map",
                          alloc_strategy_name(s));
    return EV_OK;
}

/* Runs i of cfg[i] with strategy s[i] stepped together (lead: as run_backward's; the forward
 * model's runs share one configuration), into out[i], with traces[i] (traces may be NULL). */
static ev_status run_stepped(const sim_config *const *cfg, const alloc_strategy *s, size_t n,
                             const size_t *lead, const cyc_trace *cyc, sim_result *out,
                             sim_trace *const *traces, ev_err *err)
{
    sim_ctx c[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++)
        ctx_init(&c[i], cfg[i], cyc, s[i], &out[i]);
    const ev_status st = n == 0            ? EV_OK
                         : cfg[0]->forward ? run_forward(c, n, cyc, traces, err)
                                           : run_backward(c, n, lead, cyc, traces, err);
    if (st != EV_OK)
        return st;
    for (size_t i = 0; i < n; i++) {
        const ev_status room = trace_room(&c[i], traces ? traces[i] : NULL, err);
        if (room != EV_OK)
            return room;
    }
    for (size_t i = 0; i < n; i++)
        ctx_finish(&c[i]);
    return EV_OK;
}

ev_status sim_run(const sim_config *cfg, const cyc_trace *cyc, alloc_strategy s, sim_result *out,
                  sim_trace *traces, ev_err *err)
{
    const ev_status chk = check_run(cfg, cyc, s, err);
    if (chk != EV_OK)
        return chk;
    if (cfg->forward) /* the forward model's one path, sim_run_strategies' */
        return run_stepped(&cfg, &s, 1, NULL, cyc, out, &traces, err);
    sim_ctx c;
    ctx_init(&c, cfg, cyc, s, out);
    ev_status st = run_backward(&c, 1, NULL, cyc, &traces, err);
    if (st == EV_OK)
        st = trace_room(&c, traces, err);
    if (st != EV_OK)
        return st;
    ctx_finish(&c);
    return EV_OK;
}

ev_status sim_run_strategies(const sim_config *cfg, const cyc_trace *cyc, const alloc_strategy *s,
                             size_t n, sim_result *out, sim_trace *const *traces, ev_err *err)
{
    if (n > SIM_STRATEGIES_MAX)
        return ev_err_set(err, EV_EINVAL, "strategies", "%zu strategies, at most %d at once", n,
                          SIM_STRATEGIES_MAX);
    for (size_t i = 0; i < n; i++) {
        const ev_status chk = check_run(cfg, cyc, s[i], err);
        if (chk != EV_OK)
            return chk;
    }
    const sim_config *cfgs[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++)
        cfgs[i] = cfg;
    return run_stepped(cfgs, s, n, NULL, cyc, out, traces, err);
}

ev_status sim_run_group(const sim_config *const *cfg, const alloc_strategy *s, size_t n,
                        const cyc_trace *cyc, sim_result *out, ev_err *err)
{
    if (n > SIM_STRATEGIES_MAX)
        return ev_err_set(err, EV_EINVAL, "strategies", "%zu runs, at most %d at once", n,
                          SIM_STRATEGIES_MAX);
    size_t lead[SIM_STRATEGIES_MAX];
    for (size_t i = 0; i < n; i++) {
        if (cfg[i]->forward)
            return ev_err_set(err, EV_EINVAL, "forward",
                              "runs stepped together take the backward model");
        const ev_status chk = check_run(cfg[i], cyc, s[i], err);
        if (chk != EV_OK)
            return chk;
        lead[i] = i;
        for (size_t j = 0; j < i; j++)
            if (cfg[j] == cfg[i]) {
                lead[i] = j;
                break;
            }
    }
    return run_stepped(cfg, s, n, lead, cyc, out, NULL, err);
}
