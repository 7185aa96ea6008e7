/*
 * veh.h - vehicle longitudinal dynamics (MODEL.md 1, thesis 3.1): road load with wind and
 * grade, rotating-mass factor, normal loads with load transfer, adhesion limits, and the
 * performance figures (top speed, gradeability, start grade, acceleration, braking).
 * Units: SI (kg, m, s, N, N·m, rad). Grade as the angle alpha in rad (grade_pct = 100 tan alpha).
 * Thread-safety: pure; a veh_params may be shared read-only by any number of threads.
 */
#ifndef VEH_H
#define VEH_H

#include "ev.h"

#include <stdbool.h>
#include <stddef.h>

typedef enum veh_road_model {
    VEH_ROAD_COEFFICIENTS = 0, /* f_r m g cos(alpha) + 1/2 rho C_d A (V - V_w)^2 */
    VEH_ROAD_COASTDOWN = 1     /* (a + b V) cos(alpha) + c (V - V_w)^2 (EPA target coefficients) */
} veh_road_model;

typedef struct veh_params {
    double mass_kg;        /* test mass: curb mass plus payload */
    double wheel_radius_m; /* dynamic rolling radius r_d */
    double wheelbase_m;    /* L = a + b */
    double cg_to_front_m;  /* a: centre of gravity to front axle */
    double cg_height_m;    /* h_g */
    double track_m;        /* used by torque vectoring; not by straight-line dynamics */
    veh_road_model road_model;
    double drag_coefficient;    /* C_d (VEH_ROAD_COEFFICIENTS) */
    double frontal_area_m2;     /* A (VEH_ROAD_COEFFICIENTS) */
    double rolling_f0;          /* f_r = f0 + f2 V^2 (VEH_ROAD_COEFFICIENTS) */
    double rolling_f2_s2_m2;    /* speed term f2 in s^2/m^2 */
    double coast_a_n;           /* coast-down a (VEH_ROAD_COASTDOWN) */
    double coast_b_n_s_m;       /* coast-down b in N/(m/s) */
    double coast_c_n_s2_m2;     /* coast-down c in N/(m/s)^2 */
    double air_density_kg_m3;   /* rho */
    double wind_speed_m_s;      /* V_w along the direction of travel: tail wind positive */
    double inertia_front_kg_m2; /* rotating inertia seen at the front wheels (sum over the axle) */
    double inertia_rear_kg_m2;  /* rotating inertia seen at the rear wheels (sum over the axle) */
    double adhesion;            /* tyre-road friction coefficient mu */
} veh_params;

/* The three road-load forces at one operating point, each in N (positive opposes motion). */
typedef struct veh_road_load {
    double roll_n;  /* rolling resistance (coast-down: the a + b V part) */
    double aero_n;  /* aerodynamic drag (coast-down: the c V^2 part) */
    double grade_n; /* m g sin(alpha) */
} veh_road_load;

/* Check every field once at the boundary. EV_EINVAL names the field and the value. */
ev_status veh_params_validate(const veh_params *p, ev_err *err);

/* Road load at speed_m_s (>= 0) on grade_rad (MODEL.md 1). Rolling is zero at standstill. */
void veh_road_load_eval(const veh_params *p, double speed_m_s, double grade_rad,
                        veh_road_load *out);

/* Sum of the three forces of a veh_road_load, N. */
double veh_road_load_total_n(const veh_road_load *rl);

/* Effective mass m + (J_front + J_rear) / r_d^2 (MODEL.md 1), kg. */
double veh_mass_eff_kg(const veh_params *p);

/* Normal loads with longitudinal load transfer (thesis eq. 3.12/3.13, 3.20/3.21) at
 * longitudinal acceleration accel_m_s2 (negative when braking) on grade_rad; each clamped to
 * [0, m g cos(alpha)] (a wheel cannot pull on the road). */
void veh_normal_loads(const veh_params *p, double accel_m_s2, double grade_rad, double *front_n_out,
                      double *rear_n_out);

/* Wheel torque envelope: the largest total wheel torque (N·m, >= 0) an axle can deliver at
 * vehicle speed speed_m_s. NULL means the axle is not driven. */
typedef double (*veh_torque_fn)(const void *ctx, double speed_m_s);

typedef struct veh_envelope {
    veh_torque_fn front;   /* front-axle envelope or NULL */
    const void *front_ctx; /* passed to front */
    veh_torque_fn rear;    /* rear-axle envelope or NULL */
    const void *rear_ctx;  /* passed to rear */
    double speed_max_m_s;  /* vehicle speed at which the drivetrains reach their speed limit */
} veh_envelope;

/* A placeholder drive from ratings: n_motors motors of peak torque and power behind a gear
 * ratio and mesh efficiency; torque min(T_peak, P_peak / w) below w_max, zero from w_max on. */
typedef struct veh_simple_drive {
    int n_motors;
    double peak_torque_nm;
    double peak_power_w;
    double max_speed_rad_s;
    double gear_ratio;
    double mesh_efficiency;
    double wheel_radius_m;
} veh_simple_drive;

/* veh_torque_fn for a veh_simple_drive (ctx is a const veh_simple_drive *). */
double veh_simple_drive_torque_nm(const void *ctx, double speed_m_s);
/* Vehicle speed at the motor speed limit of a veh_simple_drive, m/s. */
double veh_simple_drive_speed_max_m_s(const veh_simple_drive *d);

/* What limited a performance figure. */
typedef enum veh_limit {
    VEH_LIMIT_NONE = 0,
    VEH_LIMIT_ROAD_LOAD,   /* the envelope meets the road load */
    VEH_LIMIT_MOTOR_SPEED, /* the motors reach their speed limit first */
    VEH_LIMIT_ADHESION,    /* the tyres: mu times the axle load */
    VEH_LIMIT_DRIVETRAIN,  /* the drivetrain torque envelope */
    VEH_LIMIT_UNREACHABLE  /* the speed is never reached */
} veh_limit;

/* Name of a veh_limit for the JSON layer ("adhesion"); never NULL. */
const char *veh_limit_name(veh_limit l);

/* Largest acceleration at speed_m_s on grade_rad with the envelope, the axle adhesion limits
 * under load transfer, and the rotating inertia of each axle (MODEL.md 1). *adhesion_out
 * (may be NULL) tells whether an axle is on its adhesion limit. May be negative. */
double veh_accel_max_m_s2(const veh_params *p, const veh_envelope *env, double speed_m_s,
                          double grade_rad, bool *adhesion_out);

typedef struct veh_accel_run {
    bool reached;  /* false if the end speed is never reached */
    double time_s; /* from v_start to v_end */
    double distance_m;
    veh_limit limit; /* ADHESION or DRIVETRAIN, whichever governed longer; UNREACHABLE */
} veh_accel_run;

/* Full-throttle run on level road from v_start to v_end (thesis eq. 3.18), integrated over
 * speed with adaptive Simpson quadrature to a relative tolerance of 1e-9. */
ev_status veh_accel_time(const veh_params *p, const veh_envelope *env, double v_start_m_s,
                         double v_end_m_s, veh_accel_run *out, ev_err *err);

/* Top speed on level road (thesis eq. 3.15): the first speed from standstill where the
 * envelope meets the road load, capped by the drivetrain speed limit. */
ev_status veh_top_speed(const veh_params *p, const veh_envelope *env, double *speed_m_s_out,
                        veh_limit *limit_out, ev_err *err);

/* Steepest grade the vehicle can hold at constant speed_m_s (thesis eq. 3.16), with the
 * adhesion limits on that grade; speed 0 gives the steepest standing-start grade.
 * Returns 0 rad and VEH_LIMIT_ROAD_LOAD when even level road cannot be held. */
ev_status veh_gradeability(const veh_params *p, const veh_envelope *env, double speed_m_s,
                           double *grade_rad_out, veh_limit *limit_out, ev_err *err);

/* Braking distance from v_start to standstill on level road at the adhesion limit of all
 * wheels (ideal brake distribution, no reaction time), road load helping. */
ev_status veh_braking_distance(const veh_params *p, double v_start_m_s, double *distance_m_out,
                               ev_err *err);

#endif
