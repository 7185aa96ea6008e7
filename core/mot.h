/*
 * mot.h - traction motor (MODEL.md 2.1): torque envelope from ratings, and loss models in all
 * four quadrants with an active and an idle loss:
 *   polynomial  P = sum k w^i |T|^j (idle: sum k w^i, default the active loss at T = 0)
 *   table       measured loss over speed x torque, bilinear (efficiency maps are converted)
 *   physical    PMSM dq model (MTPA, field weakening under voltage and current limits),
 *               induction machine with loss-minimising flux, switched reluctance from scaled
 *               reference coefficients; parameters derived from ratings and DC voltage.
 * Each evaluation also gives what the inverter needs: peak phase current, modulation index and
 * power factor (from the dq solution for PMSM/IM; estimated from torque and speed otherwise).
 * Speeds are motor-shaft rad/s >= 0, torques N·m at the shaft (negative: generating).
 * Thread-safety: pure; a mot_model is immutable after mot_model_create() and may be shared.
 */
#ifndef MOT_H
#define MOT_H

#include "ev.h"

#include <stdbool.h>
#include <stddef.h>

/* Physical motor technologies: X(enum, wire name, description, ops). Each has its own file
 * (mot_pmsm.c ...) defining the const mot_tech_ops named in the last column (mot_tech.h);
 * adding one is that file, one row here and one source in CMakeLists.txt. Appended only. */
#define MOT_TECH_LIST(X)                                                                           \
    X(MOT_PMSM, "pmsm", "permanent-magnet synchronous: dq model, MTPA and field weakening",        \
      mot_pmsm_ops)                                                                                \
    X(MOT_IM, "im", "induction machine: rotor-flux oriented, loss-minimising flux", mot_im_ops)    \
    X(MOT_SRM, "srm", "switched reluctance: loss coefficients scaled from a reference map",        \
      mot_srm_ops)

typedef enum mot_tech {
#define MOT_TECH_ENUM(name, wire, desc, ops) name,
    MOT_TECH_LIST(MOT_TECH_ENUM)
#undef MOT_TECH_ENUM
        MOT_TECH_COUNT
} mot_tech;

/* Wire name ("pmsm") and description of a technology; "?" outside the list. */
const char *mot_tech_name(mot_tech t);
const char *mot_tech_description(mot_tech t);
/* The technology of a wire name; false if there is none. */
bool mot_tech_from_name(const char *name, mot_tech *out);
typedef enum mot_loss_kind { MOT_LOSS_PHYSICAL, MOT_LOSS_POLYNOMIAL, MOT_LOSS_TABLE } mot_loss_kind;

#define MOT_POLY_MAX 32

typedef struct mot_ratings {
    double peak_torque_nm, peak_power_w, max_speed_rad_s;
    double continuous_torque_nm, continuous_power_w;
    double generating_scale; /* generating envelope = scale * motoring envelope */
} mot_ratings;

typedef struct mot_poly {
    size_t n, n_idle; /* n_idle 0: idle loss = active loss at T = 0 */
    int i[MOT_POLY_MAX], j[MOT_POLY_MAX];
    double k[MOT_POLY_MAX];
    int idle_i[MOT_POLY_MAX];
    double idle_k[MOT_POLY_MAX];
} mot_poly;

/* A loss table over speed x torque (row-major [speed][torque]) and idle loss per speed. */
typedef struct mot_table_spec {
    size_t n_speed, n_torque;
    const double *speed_rad_s; /* strictly increasing, >= 0 */
    const double *torque_nm;   /* strictly increasing */
    const double *values;      /* loss W, or efficiency in (0, 1] when is_efficiency; NaN: a hole
                                * (not measured), filled from the nearest cells (mot.c) */
    bool is_efficiency;
    const double *idle_loss_w; /* per speed, or NULL: the loss at T = 0 */
} mot_table_spec;

/* What the motor model is built from. */
struct mot_point; /* below */

#define MOT_GIVEN_MAX 16 /* physical parameters a technology may take directly */

/* Physical parameters given directly (the spec's losses.parameters). */
typedef struct mot_given {
    bool set;
    double values[MOT_GIVEN_MAX]; /* by mot_tech_param_name's order; NaN: not given (0 used) */
    int pole_pairs;
    double current_max_a; /* peak phase current limit, A */
} mot_given;

typedef struct mot_spec {
    mot_tech tech;
    mot_ratings ratings;
    mot_loss_kind kind;
    mot_poly poly;        /* MOT_LOSS_POLYNOMIAL */
    mot_table_spec table; /* MOT_LOSS_TABLE (copied by mot_model_create) */
    double dc_voltage_v;  /* DC link, for the voltage limit and the inverter */
    /* MOT_LOSS_PHYSICAL with the parameters given (given.set): used as they are instead of
     * derived from the ratings; v_max_v and base_speed_rad_s are still set here. */
    /* The loss outside the motor that follows its operating point (the inverter's), for a
     * machine that has a choice of operating point for the same torque (the IM's flux), so it
     * chooses the one with the least loss of the two together. May be NULL; used only while
     * the model is created (not kept). ac_power_w: mechanical power plus the motor's loss. */
    double (*drive_loss_w)(const void *ctx, const struct mot_point *p, double ac_power_w);
    const void *drive_loss_ctx;
    mot_given given;
} mot_spec;

/* The i-th physical parameter of a technology (the ones `evtorque losses` reports and a spec
 * may give directly, in the order of mot_spec.given), NULL past the last; *required whether a
 * spec giving parameters must give it (the others default to 0: no iron or mechanical loss).
 * Besides these, pole pairs and the current limit are always required. */
const char *mot_tech_param_name(mot_tech tech, size_t i, bool *required);

/* Derived physical parameters (SI), reported for transparency. */
typedef struct mot_physical {
    int pole_pairs;
    double r_s_ohm;                      /* stator resistance per phase */
    double psi_m_wb;                     /* PMSM magnet flux linkage (peak) */
    double l_d_h, l_q_h;                 /* PMSM dq inductances */
    double l_m_h, l_s_h, l_r_h, r_r_ohm; /* IM */
    double i_d_rated_a;                  /* IM rated magnetising current */
    double i_max_a;                      /* peak phase current limit */
    double v_max_v;                      /* peak phase voltage limit */
    double k_h, k_e;                     /* iron: P = k_h f psi^2 + k_e f^2 psi^2 (PMSM, IM) */
    double c1_nm_s_rad, c3_nm_s3_rad3;   /* mechanical loss torque c1 w + c3 w^3 */
    double srm_cu_w, srm_fe_w;           /* SRM reference copper and iron loss at rated point */
    double base_speed_rad_s;
} mot_physical;

/* One evaluated operating point. */
struct mot_point {
    double loss_w; /* total motor loss, >= 0 */
    double copper_w, iron_w, mech_w;
    double current_peak_a;   /* for the inverter */
    double modulation_index; /* peak phase voltage / (V_dc / 2) */
    double power_factor;     /* negative when generating */
    bool inverter_active;    /* false: gates off (idle with no current) */
    bool feasible;           /* within the voltage and current limits */
};
typedef struct mot_point mot_point;

typedef struct mot_model mot_model;

/* Build a motor model; physical models derive their parameters and are tabulated on a fine
 * grid (mot_model_physical_direct() evaluates them without the table). Ownership: returns a
 * malloc'd model, free with mot_model_free(); NULL with err set on invalid input. */
mot_model *mot_model_create(const mot_spec *spec, ev_err *err);
/* Accepts NULL. */
void mot_model_free(mot_model *m);
/* The bytes a model holds (its tables and itself): what a cache of models bounds. */
size_t mot_model_bytes(const mot_model *m);

/* Largest motoring torque at speed (>= 0), N·m: T_peak to base speed, P_peak / w above,
 * zero from w_max on; generating: the same times generating_scale (returned positive). */
double mot_torque_max_nm(const mot_model *m, double speed_rad_s);
double mot_torque_min_nm(const mot_model *m, double speed_rad_s);

/* Active operating point at (speed, torque). EV_ERANGE if the speed is outside
 * [0, w_max] or the torque outside the envelope (then nothing is written). */
ev_status mot_eval(const mot_model *m, double speed_rad_s, double torque_nm, mot_point *out,
                   ev_err *err);
/* The same without splitting a tabulated physical model's loss into copper, iron and mechanical
 * (those stay 0): the total and what the inverter needs, for the drivetrain's every step (three
 * interpolations fewer). */
ev_status mot_eval_drive(const mot_model *m, double speed_rad_s, double torque_nm, mot_point *out,
                         ev_err *err);

/* A motor at one speed: what every evaluation at that speed shares (the envelope, the table's
 * speed cell), worked out once by mot_row_at; mot_eval_row at a torque then gives exactly what
 * mot_eval_drive gives at (speed, torque). */
typedef struct mot_row {
    double w;            /* speed, rad/s */
    double t_max, t_min; /* envelope there (both >= 0) */
    bool in_table;       /* the speed lies on the table's speed axis (tabulated models) */
    size_t i;            /* its speed cell and the weight of the cell's upper speed */
    double u;
    double t_shift; /* the table's torque minus the shaft torque there (a physical model's) */
} mot_row;

void mot_row_at(const mot_model *m, double speed_rad_s, mot_row *out);
ev_status mot_eval_row(const mot_model *m, const mot_row *row, double torque_nm, mot_point *out,
                       ev_err *err);
/* What a drivetrain's loss reads of mot_eval_row's point, the same bits: the loss and the
 * inverter's inputs, without the loss's split and the feasibility flag (a step's and a map's
 * evaluations, which read nothing else, so skip writing them). */
typedef struct mot_drive {
    double loss_w, current_peak_a, modulation_index, power_factor;
    bool inverter_active;
} mot_drive;
ev_status mot_eval_row_drive(const mot_model *m, const mot_row *row, double torque_nm,
                             mot_drive *out, ev_err *err);

/* Idle (no torque demanded) at speed: PMSM magnet iron loss with gates off, or field-weakening
 * current with the inverter active above the back-EMF speed; IM de-fluxed and SRM unexcited:
 * mechanical loss only. Polynomial: idle_terms; table: idle_loss_w. */
ev_status mot_eval_idle(const mot_model *m, double speed_rad_s, mot_point *out, ev_err *err);
/* mot_eval_idle of what a drivetrain's idle loss reads (the loss, the inverter's inputs and the
 * copper loss, its AC power), the same bits; a tabulated or an unexcited idle without the rest
 * of the point. */
ev_status mot_eval_idle_drive(const mot_model *m, double speed_rad_s, mot_drive *out,
                              double *copper_w, ev_err *err);

/* The direct physical solution (no table), for tests and for tabulation. */
ev_status mot_model_physical_direct(const mot_model *m, double speed_rad_s, double torque_nm,
                                    mot_point *out);

/* Derived parameters of a physical model (zeroed for others). */
const mot_physical *mot_model_physical(const mot_model *m);
/* The technology-specific derived parameters worth reporting (e.g. "flux_linkage_wb"):
 * their number, and the name (a static string) and value of parameter i (NULL past the end). */
size_t mot_model_derived_count(const mot_model *m);
const char *mot_model_derived(const mot_model *m, size_t i, double *value_out);
const mot_spec *mot_model_spec(const mot_model *m);

#endif
