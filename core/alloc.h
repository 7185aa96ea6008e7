/*
 * alloc.h - front/rear torque distribution (thesis 3.2, MODEL.md 4, generalised to real AWD
 * cars). Per side of the car (straight line: each side takes half the total wheel torque,
 * eq. 3.23), r is the front share of the side torque (eq. 3.24), constrained by the motor
 * envelopes (eq. 3.27), each axle's adhesion (and when braking, the braking rule) through the
 * per-wheel caps of the request, and r in [r_min, r_max] (front_ratio_min, front_ratio_max).
 * The primary axle (front or rear) is the one SA and CA drive alone:
 *   ED  r = 0.5            SA  the primary axle alone, the other takes only what exceeds it
 *   CA  the primary axle alone below the switching torque tau_sw(V), ED above; tau_sw is where
 *       both lose the same, the idle loss of the unused axle included (eq. 3.30 generalised)
 *   ICA r*(V, tau) from an offline map, interpolated within a regime only (the map keeps the
 *       line where the optimum leaves single-axle operation)
 *   OPT the exact optimum per step
 * The loss in r may have several minima (an idle axle at r = 0 or 1; measured tables): every
 * minimisation scans, keeps ED and the primary axle alone as candidates (the primary wins a
 * tie), then refines the best bracket.
 * Layouts: an axle with independent drivetrains gives each wheel its own; an axle with an
 * open differential shares one drivetrain between the wheels (per side: half its loss at
 * twice the wheel torque); an axle with none makes r trivial (all strategies coincide).
 * Units: SI. Thread-safety: alloc_vehicle and alloc_map are read-only once built and may be
 * shared; every call is pure.
 */
#ifndef ALLOC_H
#define ALLOC_H

#include "dt.h"
#include "ev.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

/* Strategies: X(enum, wire name, description, needs the offline map). The server's names,
 * messages, JSON Schema, docs and the dashboard's lists derive from this table; adding one is
 * a row here and its rule in alloc.c's strategy_r(). Appended only. */
#define ALLOC_STRATEGY_LIST(X)                                                                     \
    X(ALLOC_ED, "ED", "even distribution: r = 0.5", false)                                         \
    X(ALLOC_SA, "SA", "single axle: the primary axle drives, the other takes what exceeds it",     \
      false)                                                                                       \
    X(ALLOC_CA, "CA",                                                                              \
      "switching control allocation: the primary axle alone below tau_sw(V), ED "                  \
      "above",                                                                                     \
      true)                                                                                        \
    X(ALLOC_ICA, "ICA", "implicit control allocation: r*(V, tau) from the offline map", true)      \
    X(ALLOC_OPT, "OPT", "the exact optimum of r at every step", false)

typedef enum alloc_strategy {
#define ALLOC_STRATEGY_ENUM(name, wire, desc, map) name,
    ALLOC_STRATEGY_LIST(ALLOC_STRATEGY_ENUM)
#undef ALLOC_STRATEGY_ENUM
        ALLOC_STRATEGY_COUNT
} alloc_strategy;

/* Wire name ("ED") and description of a strategy; "?" outside the list. */
const char *alloc_strategy_name(alloc_strategy s);
const char *alloc_strategy_description(alloc_strategy s);
/* The strategy of a wire name; false if there is none. */
bool alloc_strategy_from_name(const char *name, alloc_strategy *out);
/* True if the strategy looks its split up in the offline map (alloc_map_create). */
bool alloc_strategy_needs_map(alloc_strategy s);

/* The axles; the primary one is what SA and CA drive alone. */
typedef enum alloc_axle_id { ALLOC_FRONT, ALLOC_REAR } alloc_axle_id;

/* Braking distribution rules: X(enum, wire name, description). Appended only. */
#define ALLOC_BRAKING_LIST(X)                                                                      \
    X(ALLOC_BRAKING_R13H, "r13h",                                                                  \
      "UN ECE R13-H Annex 5: each axle's adhesion utilisation within (z + 0.04) / 0.7 for "        \
      "braking "                                                                                   \
      "rates z up to 0.52, and the rear axle's not above the front's for z in [0.15, 0.80] (the "  \
      "inversion of z in [0.30, 0.45] allowed up to k = z + 0.05); below, regeneration goes "      \
      "where "                                                                                     \
      "the losses say, within adhesion")                                                           \
    X(ALLOC_BRAKING_FRONT_FIRST, "front_first",                                                    \
      "the front axle locks first at every deceleration: r >= b/L + (h/L) z (the thesis' rule)")   \
    X(ALLOC_BRAKING_ADHESION, "adhesion", "adhesion alone: each axle up to mu times its load")

typedef enum alloc_braking_rule {
#define ALLOC_BRAKING_ENUM(name, wire, desc) name,
    ALLOC_BRAKING_LIST(ALLOC_BRAKING_ENUM)
#undef ALLOC_BRAKING_ENUM
        ALLOC_BRAKING_COUNT
} alloc_braking_rule;

/* Wire name ("r13h") and description of a braking rule; "?" outside the list. */
const char *alloc_braking_name(alloc_braking_rule b);
const char *alloc_braking_description(alloc_braking_rule b);

typedef struct alloc_axle {
    const dt_model *dt; /* NULL when the axle has no drivetrain */
    bool shared;        /* one drivetrain with an open differential for both wheels */
} alloc_axle;

typedef struct alloc_vehicle {
    alloc_axle front, rear;
    alloc_axle_id primary;      /* the axle SA and CA drive alone (alloc_primary_auto) */
    double front_ratio_min;     /* r_min in [0, 1] */
    double front_ratio_max;     /* r_max in [r_min, 1] */
    alloc_braking_rule braking; /* how braking may be distributed (alloc_braking_caps) */
    double regen_full_m_s;      /* full regenerative braking above this speed */
    double regen_min_m_s;       /* none below */
    double stability_b_over_l;  /* b / L: static front-axle load share (CG to rear over L) */
    double stability_h_over_l;  /* h_g / L */
    /* The DC link now: the battery's terminal voltage, set by the simulation at each step for
     * the inverters' losses (dt_eval_at); 0 (maps, performance): each drivetrain's own. */
    double dc_voltage_v;
} alloc_vehicle;

/* The primary axle by rule (docs/allocation.md): the axle whose single-axle operation (it
 * drives, the other idles) loses less, summed over light loads (speeds 20 to 120 km/h in
 * 20 km/h steps below the top speed, side torques 5 to 25 % of the smaller axle envelope in
 * 5 % steps); a tie within 0.1 % goes to the front (the thesis' SA). An axle without a
 * drivetrain is never primary. front_ratio_min/max are not read. */
alloc_axle_id alloc_primary_auto(const alloc_vehicle *v);

/* The front ratio of the primary axle alone (1 or 0), clamped into [r_min, r_max]. */
double alloc_single_axle_r(const alloc_vehicle *v);

/* Regimes of the switching torque at one speed. */
typedef enum alloc_regime {
    ALLOC_SWITCH,    /* the primary axle alone below tau_sw, ED above */
    ALLOC_SA_ALWAYS, /* no root: the primary axle alone is better at every torque */
    ALLOC_ED_ALWAYS, /* no root: ED is better at every torque */
    ALLOC_NO_DRIVE   /* nothing to choose at this speed (no envelope, or one axle) */
} alloc_regime;

/* The offline maps: r*(V, tau_side) for traction and braking, tau_sw(V) for both, and the
 * line where the optimum r* leaves single-axle operation (interpolation stays within a regime).
 * Plain data in one allocation; r is NaN where the torque exceeds what the car can deliver. */
typedef struct alloc_map {
    size_t n_speed, n_torque;
    double *speed_m_s;   /* [n_speed], 0 .. top speed */
    double *traction_nm; /* [n_torque], 0 .. largest side torque at standstill, spaced
                            quadratically (node j at t_max (j / (n - 1))^2) */
    double *braking_nm;  /* [n_torque], 0 .. -largest side braking torque, likewise */
    double *r_traction;  /* [n_speed * n_torque] */
    double *r_braking;
    double *tau_sw_traction_nm; /* [n_speed], NaN without a root */
    double *tau_sw_braking_nm;  /* [n_speed], negative, NaN without a root */
    double *single_traction_nm; /* [n_speed]: below |this| r* is single-axle (0: never) */
    double *single_braking_nm;  /* [n_speed], negative, likewise */
    int *regime_traction;       /* alloc_regime per speed */
    int *regime_braking;
    /* [n_speed * n_torque], derived from r (not stored): at [i * n_torque + j], whether cell
     * (i, j)'s four corners all hold an r* and are all single-axle or all not, so that its r*
     * is their plain bilinear blend (alloc_map_r) */
    unsigned char *plain_traction, *plain_braking;
} alloc_map;

typedef struct alloc_request {
    double speed_m_s;          /* >= 0 */
    double side_torque_nm;     /* demanded wheel torque of one side: T_total / 2 (+ yaw share) */
    double decel_m_s2;         /* deceleration (>= 0) for the front_first braking rule */
    double charge_power_max_w; /* battery charge limit for this side (>= 0; HUGE_VAL: none) */
    double front_cap_nm;       /* largest torque magnitude at one front wheel this step from
                                  adhesion (and, braking, the rule): HUGE_VAL none */
    double rear_cap_nm;        /* the same at one rear wheel */
} alloc_request;

/* A request with no battery limit and no caps. */
alloc_request alloc_request_at(double speed_m_s, double side_torque_nm);

/* The largest braking force (N, >= 0) each axle may take under the rule at braking rate z
 * (total braking force over m g), with the axles' normal loads (N) and the total braking force
 * demand_n: R13-H Annex 5 as described in ALLOC_BRAKING_LIST; HUGE_VAL where the rule sets no
 * bound (front_first is applied as a bound on r instead; adhesion adds its own cap). */
void alloc_braking_caps(alloc_braking_rule rule, double z, double front_load_n, double rear_load_n,
                        double demand_n, double *front_n_out, double *rear_n_out);

typedef struct alloc_result {
    double r;                 /* front share of the delivered side torque */
    double front_nm, rear_nm; /* at one front and one rear wheel */
    double delivered_nm;      /* side torque delivered by the drivetrains */
    double friction_nm;       /* side torque left to the friction brakes (<= 0) */
    double loss_w;            /* drivetrain losses charged to this side */
    double power_elec_w;      /* electrical power of this side's drivetrains */
    double front_motor_w, front_inverter_w, front_gearbox_w;
    double rear_motor_w, rear_inverter_w, rear_gearbox_w;
    bool capped;        /* traction demand beyond the envelopes: delivered < demanded */
    bool regen_limited; /* regeneration held back by the battery */
    bool cap_bound;     /* a wheel cap (adhesion or braking rule) limited the split */
} alloc_result;

/* Largest traction side torque (and braking, as a positive number) the drivetrains can give
 * at speed with r within its bounds. The traction limit does not rise with speed, rounded as
 * it is: each motor's envelope is its ratings' (mot_torque_max_nm: T_peak, then P_peak / w),
 * the gearbox's spin torque, which it loses, only grows, and every step after them is a
 * rounded difference, product, quotient or minimum that keeps that order (the forward model's
 * driver relies on it: sim.c traction_floor; test_alloc checks it). The braking limit gains the
 * spin torque and does rise. */
double alloc_side_torque_max_nm(const alloc_vehicle *v, double speed_m_s);
double alloc_side_torque_min_nm(const alloc_vehicle *v, double speed_m_s);

/* Drivetrain loss of one side for side torque tau split at r (idle where a share is zero).
 * EV_ERANGE if a share is outside its envelope. */
ev_status alloc_side_loss(const alloc_vehicle *v, double speed_m_s, double tau_nm, double r,
                          double *loss_w_out, ev_err *err);

/* The exact optimum r over its feasible interval (scan, candidates, refinement); for tests and
 * for OPT. *loss_w_out may be NULL. EV_ERANGE if no r is feasible. */
ev_status alloc_optimum(const alloc_vehicle *v, double speed_m_s, double tau_nm, double r_lo_extra,
                        double *r_out, double *loss_w_out, ev_err *err);

/* Switching torque at one speed (eq. 3.30 generalised: the side torque where the primary axle
 * alone, the other idling, loses as much as ED); braking when braking is true (then *tau_out
 * is negative). */
alloc_regime alloc_switching_torque(const alloc_vehicle *v, double speed_m_s, bool braking,
                                    double *tau_out);

/* Build the maps on n_speed x n_torque grids. Ownership: a malloc'd map, free with
 * alloc_map_free(); NULL with err set. */
alloc_map *alloc_map_create(const alloc_vehicle *v, size_t n_speed, size_t n_torque, ev_err *err);
void alloc_map_free(alloc_map *m); /* accepts NULL */

/* Serialised form of a map for storage: a header (magic, version, grid sizes) and every array,
 * native byte order. alloc_map_serialize writes at most cap bytes and returns the size needed
 * (call with cap 0 to ask). alloc_map_deserialize checks the header and sizes and returns a new
 * map (alloc_map_free), or NULL with err set on anything malformed. */
size_t alloc_map_serialize(const alloc_map *m, void *buf, size_t cap);
alloc_map *alloc_map_deserialize(const void *buf, size_t len, ev_err *err);

/* Torque vectoring (beyond the thesis): the side torques that give total wheel torque
 * total_nm and yaw moment yaw_nm (positive: left turn, more torque on the right side) with
 * track track_m and wheel radius radius_m: tau = T/2 -/+ M_z r_d / track. EV_EINVAL when a yaw
 * moment is asked of a vehicle with an open differential on a driven axle. */
ev_status alloc_sides_for_yaw(const alloc_vehicle *v, double total_nm, double yaw_nm,
                              double track_m, double radius_m, double *left_nm_out,
                              double *right_nm_out, ev_err *err);

/* Online lookups: r* interpolated bilinearly among the corners in the query's regime (single
 * axle below the map's single-axle line, split above; NaN outside the map), and the CA choice. */
double alloc_map_r(const alloc_map *m, double speed_m_s, double tau_nm);
bool alloc_map_ca_single_axle(const alloc_map *m, double speed_m_s, double tau_nm);

/* Split a side torque tau that the drivetrains can deliver with a strategy, r clamped into its
 * feasible interval (lower bound raised to lo_extra): no fade, no battery limit. EV_ERANGE if
 * tau is beyond the envelopes. */
ev_status alloc_split(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s, double speed,
                      double tau, double lo_extra, alloc_result *out, ev_err *err);

/* Whether alloc_side takes a request: speed finite and >= 0, side torque finite, wheel caps
 * >= 0 (HUGE_VAL: none). */
static inline bool alloc_request_valid(double speed_m_s, double side_torque_nm, double front_cap_nm,
                                       double rear_cap_nm)
{
    return speed_m_s >= 0.0 && speed_m_s < HUGE_VAL && fabs(side_torque_nm) < HUGE_VAL &&
           front_cap_nm >= 0.0 && rear_cap_nm >= 0.0;
}

/* Allocate one side's demand with a strategy; map is needed for CA and ICA. Traction beyond
 * the envelopes is capped (result says so); braking is regenerative up to the envelopes, the
 * low-speed fade and the battery, friction takes the rest. */
ev_status alloc_side(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                     const alloc_request *req, alloc_result *out, ev_err *err);

/* Both axles' drivetrain rows at one speed (dt_row_at), what every allocation at that speed
 * reads first: worked out once by alloc_rows_at for several allocations at one speed (the
 * strategies of one simulation step). They depend on the vehicle's drivetrains only, not on
 * its DC link. The allocations lent them keep there the motor halves (dt_eval_row_half) of
 * their results' evaluations, which hold at that speed whatever the DC link: an allocation that
 * asks the same wheel torque of a drivetrain as an earlier one (CA splitting as ED or SA did,
 * ICA where its map says a single axle) works out only the inverter at its own DC link. */
#define ALLOC_ROWS_KEPT 6
typedef struct alloc_kept {
    const dt_row *row; /* the drivetrain: &front or &rear */
    double torque_nm;  /* the drivetrain's wheel torque; exactly 0: idle */
    dt_half motor;     /* dt_eval_row_half's */
} alloc_kept;

typedef struct alloc_rows {
    double speed_m_s;
    dt_row front, rear; /* set where the axle has a drivetrain */
    bool keep;          /* keep the motor halves (alloc_rows_at: false; set it where several
                           allocations at the speed may ask the same torques) */
    int n_kept;
    alloc_kept kept[ALLOC_ROWS_KEPT];
} alloc_rows;

void alloc_rows_at(const alloc_vehicle *v, double speed_m_s, alloc_rows *out);
/* alloc_side with rows lent: used where rows->speed_m_s is req->speed_m_s, else (or NULL)
 * worked out here; the same result either way (bit for bit). */
ev_status alloc_side_rows(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                          const alloc_request *req, alloc_rows *rows, alloc_result *out,
                          ev_err *err);

/* A side's allocation reduced to what a ledger reads (alloc_one_side, alloc_two_side): what
 * alloc_side_rows gives, bit for bit, in these fields. */
typedef struct alloc_lean {
    double r;            /* front share of the delivered side torque */
    double delivered_nm; /* side torque the drivetrains deliver */
    double axle_nm[2];   /* at one wheel of the front [0] and the rear [1] axle (alloc_result's
                            front_nm and rear_nm) */
    double loss_w;       /* drivetrain losses charged to the side */
    double power_elec_w; /* electrical power of the side's drivetrains */
    double motor_w[2], inverter_w[2], gearbox_w[2]; /* front, rear; 0 where no drivetrain */
    bool capped, cap_bound;                         /* as alloc_result's */
} alloc_lean;

/* The side of a car with one drivetrain (front or rear, not both), what alloc_side_rows gives
 * it: the drivetrain takes the side's torque within its envelope and the wheel cap cap_nm,
 * braking faded at low speed, whatever the strategy. row: the drivetrain's row at speed; kept:
 * rows lent that keep motor halves (alloc_rows.keep) or NULL. No check of the request
 * (alloc_side_rows makes them). *general: the charging power is beyond charge_power_max_w,
 * which only alloc_side_rows' general path holds it to; out is then not to be used. */
ev_status alloc_one_side(const alloc_vehicle *v, const dt_row *row, alloc_rows *kept, double speed,
                         double demand, double cap_nm, double charge_power_max_w, alloc_lean *out,
                         bool *general, ev_err *err);

/* What alloc_side_rows works out of a request before it asks the strategy (alloc_bounds_at): the
 * envelopes, the torque the drivetrains can take, the bounds on r with the caps and without;
 * alike for every strategy asked the same request at one step. */
typedef struct alloc_bounds {
    alloc_rows *rows;           /* the drivetrains' rows at speed, lent */
    double speed, tau;          /* the request's speed; the side torque to split */
    double env_front, env_rear; /* the wheel envelopes before the caps */
    double lo, hi;              /* r's feasible interval with the caps */
    double lo0, hi0;            /* and without them (where caps_set and tau != 0) */
    bool braking, feasible;     /* tau within the drivetrains (else EV_ERANGE) */
    bool feasible0, caps_set;   /* the interval without caps exists; a cap is set on a split
                                   between two drivetrains */
    bool capped, capped_by_cap; /* traction held back; by a cap (alloc_result.cap_bound) */
} alloc_bounds;

/* The bounds of the request of speed, demand, decel (decel_m_s2) and wheel caps cap_front and
 * cap_rear, its rows lent (at speed); no check of the request (alloc_request_valid). */
void alloc_bounds_at(const alloc_vehicle *v, alloc_rows *rows, double speed, double demand,
                     double decel, double cap_front, double cap_rear, alloc_bounds *out);

/* The strategy's split of the request whose bounds b are (alloc_bounds_at, on a vehicle that
 * differs at most in its DC link) and its evaluation, without the request and the result
 * alloc_side_rows assembles (alloc_side_rows takes its split from here; the simulation calls it
 * for a car with two drivetrains); *general: the charging power is beyond charge_power_max_w,
 * which alloc_side_rows holds it to. */
ev_status alloc_two_side(const alloc_vehicle *v, const alloc_map *map, alloc_strategy s,
                         const alloc_bounds *b, double charge_power_max_w, alloc_lean *out,
                         bool *general, ev_err *err);

#endif
