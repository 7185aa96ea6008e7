/*
 * sim.h - cycle simulation (MODEL.md 5): the quasi-static backward model (default) and a
 * forward model with a PI driver; energy totals, the loss breakdown per component, the
 * energy-balance residual, SOC, per-drivetrain figures and optional per-step traces.
 * Step convention: samples v_k at t_k; step k spans [t_k, t_k+1] with constant acceleration
 * (v_k+1 - v_k)/dt and mean speed (v_k + v_k+1)/2, at which forces and losses are evaluated.
 * Energy ledger per strategy, closed to rounding:
 *   E_terminal = E_motor + E_inverter + E_gearbox + E_rolling + E_aero + E_friction
 *                + dE_kinetic + dE_potential + E_aux - E_unmet - E_undelivered - E_drag_moved
 *   E_internal (OCV I dt) = E_terminal + E_battery
 * where E_unmet is traction the drivetrains or the battery could not deliver (its seconds are
 * trace_miss_s) and E_undelivered the aux, standby and drag draw an empty pack (at soc_min or
 * its discharge limit) could no longer deliver (its seconds are undelivered_s); E_rolling and
 * E_aero are the road load as given, and E_drag_moved (driveline_drag_j) the part of a
 * coast-down's road load the drivetrain models already count as their own losses.
 * Units: SI (J, m, s). Thread-safety: pure; a config may be shared, each run owns its result.
 */
#ifndef SIM_H
#define SIM_H

#include "alloc.h"
#include "bat.h"
#include "cyc.h"
#include "veh.h"

#include <stdbool.h>
#include <stddef.h>

#define SIM_HIST_N 16 /* torque-speed histogram bins per axis */

typedef struct sim_config {
    const veh_params *veh;
    const alloc_vehicle *alloc;
    const alloc_map *map; /* needed for CA and ICA */
    const bat_params *bat;
    double soc_initial;
    double aux_power_w;
    const double *yaw_moment_nm; /* per cycle sample, or NULL: straight line (torque vectoring) */
    bool forward;                /* forward model with a PI driver at dt_s */
    bool driveline_drag_in_road_load; /* coast-down road load holding the drivetrains' zero-
                                         torque drag: it is subtracted at each speed */
    double dt_s;                      /* forward step (default 0.01 s) */
} sim_config;

/* Per-axle figures (both wheels of the axle). */
typedef struct sim_axle {
    double energy_out_j;                   /* electrical energy drawn while driving */
    double energy_in_j;                    /* electrical energy returned while regenerating */
    double loss_j;                         /* motor + inverter + gearbox */
    double idle_s;                         /* moving with this axle idle */
    double active_s;                       /* this axle's drivetrains delivering torque */
    double hist_s[SIM_HIST_N][SIM_HIST_N]; /* time per (speed, wheel torque) bin */
    double hist_speed_max_m_s; /* bins span [0, max] in speed and [-min, max] in torque */
    double hist_torque_max_nm, hist_torque_min_nm;
} sim_axle;

typedef struct sim_result {
    double distance_m, duration_s;
    double terminal_j, internal_j; /* battery energy out, net */
    double regen_j;                /* electrical energy recovered by the drivetrains */
    double motor_j, inverter_j, gearbox_j, battery_j, friction_j, rolling_j, aero_j;
    double kinetic_j, potential_j, aux_j, unmet_j;
    double undelivered_j, undelivered_s; /* draw beyond an empty pack's limit, not delivered */
    double driveline_drag_j; /* of the coast-down road load (in rolling_j and aero_j), the
                                drivetrains' zero-torque drag their own losses already count:
                                subtracted once in the ledger */
    double residual;         /* energy balance, relative */
    double trace_miss_s;
    double beyond_grip_s; /* seconds the cycle asks more force than the tyres can transmit */
    double speed_error_rms_m_s, speed_error_max_m_s; /* forward model */
    double soc_end;
    bool soc_min_reached, soc_max_reached;
    double regen_limited_s;        /* seconds regen was held back by the battery */
    double single_axle_s;          /* moving with one axle driving or braking, the other idle */
    double adhesion_limited_s;     /* seconds an adhesion or braking-rule cap bound the split */
    size_t adhesion_limited_steps; /* and in how many steps */
    sim_axle axle[2];              /* front, rear */
    size_t n_steps;
} sim_result;

/* Per-step traces (caller-owned arrays; any may be NULL): a sample as each step starts and one
 * at the end, n_steps + 1 in all, sample k at index k. Thinned (interval_s > 0), only the first
 * sample, the last, and each one at least interval_s (less 1e-9 of it) after the last one kept
 * are written, one after the other from index 0, into arrays of capacity samples (at least
 * sim_trace_capacity()'s: a run that would keep more fails with EV_ERANGE, "traces"). */
typedef struct sim_trace {
    double *time_s, *speed_m_s;
    double *front_nm, *rear_nm; /* torque at one front and one rear wheel */
    double *r;                  /* front ratio */
    double *motor_w, *inverter_w, *gearbox_w, *battery_w;
    double *current_a, *soc;
    double interval_s; /* > 0: thinned; 0: every sample */
    size_t capacity;   /* thinned: the arrays' length */
    size_t n_kept;     /* written by the run: the samples it wrote */
} sim_trace;

/* Number of steps a run of cyc will take (backward: cycle samples - 1; forward: at dt_s). */
size_t sim_step_count(const sim_config *cfg, const cyc_trace *cyc);

/* The samples a trace of a run of cyc holds at most, thinned to interval_s (<= 0: not thinned,
 * sim_step_count() + 1). */
size_t sim_trace_capacity(const sim_config *cfg, const cyc_trace *cyc, double interval_s);

/* Run a cycle with a strategy. traces may be NULL; if given, each non-NULL array holds
 * sim_step_count() + 1 samples, or its capacity where thinned (sim_trace). */
ev_status sim_run(const sim_config *cfg, const cyc_trace *cyc, alloc_strategy s, sim_result *out,
                  sim_trace *traces, ev_err *err);

#define SIM_STRATEGIES_MAX 16
/* Run a cycle with n strategies s[0..n-1] (n <= SIM_STRATEGIES_MAX) into out[0..n-1], each
 * result the one sim_run gives, with traces[i] for s[i] (traces itself may be NULL). They are
 * stepped together: what a step's strategies share (its demand, the wheel caps, the
 * drivetrains' rows; the forward model's driver, whose force reads nothing a strategy decides)
 * is worked out once per step. The first error stops them all. */
ev_status sim_run_strategies(const sim_config *cfg, const cyc_trace *cyc, const alloc_strategy *s,
                             size_t n, sim_result *out, sim_trace *const *traces, ev_err *err);

/* n runs (n <= SIM_STRATEGIES_MAX) over one cycle stepped together, run i of cfg[i] with
 * strategy s[i] into out[i], each result the one sim_run gives (backward model only, no
 * traces). Runs given the same cfg pointer share each step's demand as in sim_run_strategies;
 * runs of different configurations (a batch's specs) share nothing, but side by side the
 * processor overlaps their steps. The first error stops them all. */
ev_status sim_run_group(const sim_config *const *cfg, const alloc_strategy *s, size_t n,
                        const cyc_trace *cyc, sim_result *out, ev_err *err);

#endif
