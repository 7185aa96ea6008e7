/*
 * mot_tech.h - inside the motor module: the model's layout and the operations every physical
 * technology provides (MODEL.md 2.1). One file per technology (mot_pmsm.c, mot_im.c,
 * mot_srm.c) defines a const mot_tech_ops named in MOT_TECH_LIST (mot.h); mot.c keeps the
 * envelope, the derivation loop, the tables and the lookup, and never branches on technology.
 * Not for use outside core/mot*.c.
 * Units: SI. Thread-safety: ops are pure; a model is immutable once mot_model_create() returns.
 */
#ifndef MOT_TECH_H
#define MOT_TECH_H

#include "mot.h"

#define MOT_M_MAX_SVPWM 1.1547005383792515 /* 2 / sqrt(3): peak phase voltage V_dc / sqrt(3) */
#define MOT_VOLTAGE_USE 0.95               /* share of V_dc / sqrt(3) the current control may use */
/* The inverter's current limit keeps a margin over the design current at peak torque, so
 * that the air-gap torque covering iron and friction losses stays within it. */
#define MOT_CURRENT_MARGIN 1.03

/* Loss budgets of the derived physical designs, as shares of the peak power: copper at peak
 * torque, iron at base speed and rated flux, mechanical at maximum speed. Chosen so that the
 * peak efficiencies fall in MODEL.md's ranges (docs/drivetrain.md gives the figures). */
typedef struct mot_design_budget {
    double copper, rotor_copper, iron, mech;
} mot_design_budget;

/* A derived parameter reported for transparency: its name (unit in the name) and where it
 * lives in mot_physical. */
typedef struct mot_param_desc {
    const char *name;
    size_t offset; /* offsetof(mot_physical, field), a double */
    bool required; /* a spec giving the parameters directly must give this one */
} mot_param_desc;

#define MOT_HINT_N 7

typedef struct mot_tech_ops {
    /* Physical parameters from the ratings, with the voltage at base speed at design_v (<= 1)
     * times the limit; fills m->phys beyond v_max_v and base_speed_rad_s, which are set. */
    void (*derive)(mot_model *m, double design_v);
    /* Direct solution of an active operating point (no table). hint (may be NULL): MOT_HINT_N
     * numbers of the technology's, the solution of the nearby points solved before it (the
     * last few along a grid line) to start from (all zero: none), updated with this
     * point's; the answer is the same minimiser to the solvers' tolerances either way. */
    void (*solve)(const mot_model *m, double w, double torque_nm, double *hint, mot_point *out);
    /* A grid row's hint from the last row's (the one its torque chain left): NULL: none, the
     * row starts with all zero. */
    void (*next_row)(double *hint);
    /* Idle at speed: no torque demanded. */
    void (*idle)(const mot_model *m, double w, mot_point *out);
    /* The table's torque axis at speed w is the shaft torque plus this (NULL: plus 0), so that
     * a node lies where the loss has a kink off T = 0: the IM's loss-minimising flux makes its
     * loss a V in the electromagnetic torque, with its point at T = -T_friction(w). */
    double (*torque_shift)(const mot_model *m, double w);
    bool tabulated; /* solve is costly: tabulated on the model's grid at creation */
    /* that grid: n_speed speeds 0..w_max, n_half torque nodes on each side of zero; no finer
     * than the tabulation error bound needs (test_mot, docs/drivetrain.md) */
    int n_speed, n_half;
    /* the table holds the squares of current and modulation index: the IM's loss-minimising
     * flux makes current and voltage grow as the square root of the electromagnetic torque
     * from the table's zero column, which a linear interpolation of the quantities themselves
     * misses (it had the inverter's loss at light load up to 47 % low; test_mot) */
    bool drive_from_squares;
    bool idle_tabulated;          /* idle too (else evaluated directly at every call) */
    const mot_param_desc *params; /* derived parameters to report, and to take directly */
    size_t n_params;
} mot_tech_ops;

#define MOT_TECH_OPS_DECL(name, wire, desc, ops) extern const mot_tech_ops ops;
MOT_TECH_LIST(MOT_TECH_OPS_DECL)
#undef MOT_TECH_OPS_DECL

#define MOT_DRIVE_N 4 /* quantities in mot_model.drive */

struct mot_model {
    mot_spec spec;
    const mot_tech_ops *ops; /* physical models: the technology's operations, else NULL */
    mot_physical phys;
    double base_speed_rad_s;
    double est_current_max_a; /* table/polynomial: inverter current at the envelope */
    /* a table: measured (MOT_LOSS_TABLE) or tabulated physical model */
    size_t nw, nt;
    double *w, *t; /* axes */
    double *loss;  /* [nw * nt] a measured table's */
    /* a physical model's loss split: the iron loss of each node [nw * nt] and the mechanical of
     * each speed [nw] (it depends on speed alone); the copper loss is the rest of the total */
    double *fe, *mech;
    double *drive; /* physical: loss, current, modulation index and power factor of each node side
                    * by side [nw * nt * MOT_DRIVE_N], what a drivetrain's every evaluation reads:
                    * one place in memory per node */
    double *idle_loss; /* [nw] */
    mot_point *idle;   /* [nw] physical idle points */
    bool uniform;      /* physical grids: index by multiplication with the reciprocal steps */
    int n_neg;         /* torque points below zero (uniform) */
    /* uniform: 1 / the speed step, and 1 / the torque step below and above zero: a lookup
     * multiplies (a division on every evaluation's path was a fifth of its time) */
    double inv_dw, inv_dt_neg, inv_dt_pos;
};

/* Shared pieces of the physical models. */
double mot_mech_loss_w(const mot_physical *ph, double w);               /* (c1 w + c3 w^3) w */
double mot_iron_loss_w(const mot_physical *ph, double w_e, double psi); /* k_h f psi^2 + ... */
/* Mechanical loss coefficients for a loss of budget * peak power at maximum speed. */
void mot_derive_mech(mot_model *m, double budget);
/* Idle with no excitation: mechanical loss only, gates off. */
void mot_idle_unexcited(const mot_model *m, double w, mot_point *out);
/* Inverter quantities of a dq solution; clears feasible past the current limit. */
void mot_dq_point(const mot_physical *ph, double i_d, double i_q, double v_d, double v_q,
                  double dc_voltage_v, mot_point *out);

#endif
