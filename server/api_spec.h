/*
 * api_spec.h - the spec of DESIGN.md "The spec": parse, resolve presets, check every field,
 * apply defaults, and echo the normalised spec. Values here are in the JSON's edge units
 * (km/h, rpm, %, Ah); api_spec_*_params() convert to the core's SI structs.
 * Errors name the JSON Pointer of the field, the bad value and what was expected.
 * Thread-safety: reentrant; an api_spec is owned by one caller.
 */
#ifndef API_SPEC_H
#define API_SPEC_H

#include "alloc.h"
#include "api_error.h"
#include "cyc.h"
#include "mot.h"
#include "veh.h"

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stddef.h>

#define API_POLY_TERMS_MAX   32  /* terms of a polynomial loss model */
#define API_TABLE_AXIS_MAX   256 /* points per axis of a loss or efficiency table */
#define API_SOC_TABLE_MAX    64  /* points of an OCV(SOC) or R0(SOC) table */
#define API_GRADE_SPEEDS_MAX 16

typedef enum api_layout { API_LAYOUT_INDEPENDENT, API_LAYOUT_AXLE, API_LAYOUT_NONE } api_layout;
typedef enum api_loss_model {
    API_LOSS_PHYSICAL,
    API_LOSS_POLYNOMIAL,
    API_LOSS_TABLE,
    API_LOSS_EFFICIENCY_TABLE
} api_loss_model;
typedef enum api_inv_model {
    API_INV_IGBT,
    API_INV_SIC,
    API_INV_CONSTANT,
    API_INV_IDEAL
} api_inv_model;

typedef struct api_poly_term {
    int i, j; /* powers of speed (rad/s) and |torque| (N·m); idle terms use i only */
    double k;
} api_poly_term;

typedef struct api_poly_list {
    size_t n; /* 0 for idle terms: idle loss = active loss at T = 0 (no idle discount) */
    api_poly_term t[API_POLY_TERMS_MAX];
} api_poly_list;

/* An axis of a loss or efficiency table: its n values (strictly increasing) in API_TABLE_AXIS_MAX
 * owned places (api_spec_free), NULL where none is given. Kept apart from the spec: a spec
 * holds a table rarely, and carried inline the axes were two thirds of its 18 KB, which every
 * spec decoded writes (docs/performance-history.md, twelfth round). */
typedef struct api_axis {
    size_t n;
    double *v;
} api_axis;

typedef struct api_losses {
    api_loss_model model;
    api_poly_list terms, idle_terms; /* polynomial */
    /* table / efficiency_table: values row-major [speed][torque] */
    api_axis speed_rpm, torque_nm;
    const cJSON *values_json, *idle_json; /* borrowed while decoding only */
    double *values;                       /* loss_w or efficiency; owned (api_spec_free) */
    bool has_idle;                        /* idle_loss_w given */
    double *idle_loss_w; /* [speed_rpm.n], owned (api_spec_free); NULL: not given */
    /* physical: the parameters given directly instead of derived (mot_tech_param_name) */
    const cJSON *params_json; /* borrowed while decoding only */
    mot_given params;
} api_losses;

typedef struct api_motor {
    mot_tech technology;
    double peak_torque_nm, peak_power_w, max_speed_rpm;
    double continuous_torque_nm, continuous_power_w;
    double rotor_inertia_kgm2;
    double generating_torque_scale; /* generating envelope = scale * motoring envelope */
    api_losses losses;
} api_motor;

typedef struct api_inverter {
    api_inv_model model;
    double v_ce0_v, r_ce_ohm, v_f0_v, r_f_ohm; /* igbt; sic uses r_ds_on_ohm as r_ce_ohm */
    double e_on_off_j, e_rr_j, v_ref_v, i_ref_a, switching_frequency_hz;
    double standby_w;
    double efficiency; /* constant */
} api_inverter;

typedef struct api_gearbox {
    double ratio, mesh_efficiency;
    double spin_loss_nm[2]; /* c0 + c1 w_in, N·m and N·m/(rad/s) */
    int decoupler;          /* gbx_decoupler */
    double inertia_kgm2;    /* at the gearbox input */
} api_gearbox;

typedef struct api_drivetrain {
    double dc_voltage_v; /* NaN: the battery's nominal voltage */
    api_motor motor;
    api_inverter inverter;
    api_gearbox gearbox;
} api_drivetrain;

typedef struct api_axle {
    api_layout layout;
    bool has_drivetrain;
    api_drivetrain drivetrain; /* unused when layout is none */
} api_axle;

typedef struct api_road_load {
    double a_n, b_n_per_mps, c_n_per_mps2;
    bool includes_driveline_drag;
} api_road_load;

typedef struct api_vehicle {
    double mass_kg, payload_kg, wheel_radius_m, wheelbase_m, cg_to_front_m, cg_height_m, track_m;
    double drag_coefficient, frontal_area_m2, rolling_resistance; /* NaN with road_load */
    double rolling_resistance_speed_s2_m2;
    bool has_road_load;
    api_road_load road_load;
    double wheel_inertia_kgm2, adhesion, air_density_kg_m3, aux_power_w, wind_speed_kmh;
    double speed_limit_kmh; /* NaN: no limiter */
} api_vehicle;

typedef struct api_soc_table {
    size_t n;
    double soc[API_SOC_TABLE_MAX];
    double value[API_SOC_TABLE_MAX];
} api_soc_table;

typedef struct api_battery {
    int cells_series, cells_parallel;
    double cell_capacity_ah, cell_mass_kg;
    double soc_initial, soc_min, soc_max;
    api_soc_table ocv_v, r0_ohm;
    double rc_resistance_ohm, rc_capacitance_f;
    double max_discharge_c_rate, max_charge_c_rate;
    double cell_voltage_min_v, cell_voltage_max_v;
    double charge_efficiency;
} api_battery;

typedef struct api_cycle {
    char name[64]; /* built-in name or "user" */
    const cyc_trace *builtin;
    size_t n; /* user traces: owned arrays below (SI) */
    double *time_s, *speed_m_s, *grade_rad;
    double *yaw_nm; /* yaw moment demand per sample (torque vectoring), or NULL */
} api_cycle;

typedef struct api_options {
    int model; /* 0 quasi-static (backward), 1 forward */
    double dt_s;
    bool traces;
    double trace_interval_s; /* NaN (null): every step */
    int primary_axle;        /* 0 auto, 1 front, 2 rear */
    double front_ratio_min, front_ratio_max;
    alloc_braking_rule braking;
    double regen_full_kmh, regen_min_kmh;
    struct {
        size_t n;
        double v[API_GRADE_SPEEDS_MAX];
    } gradeability_speeds_kmh;
} api_options;

typedef struct api_spec {
    char name[64];
    api_vehicle vehicle;
    api_axle front, rear;
    api_battery battery;
    api_cycle cycle;
    struct {
        size_t n;
        alloc_strategy v[ALLOC_STRATEGY_COUNT];
    } strategies;
    api_options options;
    cJSON *normalized; /* the spec as simulated, every default filled in; owned */
} api_spec;

/* Decode a spec from JSON text of len bytes: parse (400 with line and column on bad JSON),
 * resolve presets, check, apply defaults. On success fills *out (free with api_spec_free)
 * and returns 0; on failure fills err and returns -1 with *out left empty. */
int api_spec_parse(const char *text, size_t len, api_spec *out, api_error *err);

/* The same from a parsed document (not modified). */
int api_spec_decode(const cJSON *doc, api_spec *out, api_error *err);

/* Release what an api_spec owns; accepts a zeroed or already freed spec. */
void api_spec_free(api_spec *s);
/* Release what a motor's losses own (a table's values, axes and idle losses; api_spec_free's
 * part of each axle, for a drivetrain decoded alone). */
void api_losses_free(api_losses *l);

/* Parse JSON text with a 400 error that gives line and column. Ownership: new cJSON. */
cJSON *api_json_parse(const char *text, size_t len, api_error *err);

/* Number of drivetrains on an axle: 2 independent, 1 axle, 0 none. */
int api_axle_drivetrains(const api_axle *a);

/* True if any strategy of the spec needs the offline map (alloc_strategy_needs_map). */
bool api_spec_needs_map(const api_spec *s);

/* Build-time schema of the spec (JSON Schema 2020-12). Ownership: new cJSON. */
cJSON *api_spec_schema(void);

/* A preset resolved and normalised: kind "vehicle" gives a full spec, the others the object of
 * their kind. Returns NULL with err set if unknown. Ownership: new cJSON. */
cJSON *api_preset_get(const char *name, api_error *err);

/* [{"name", "kind", "description"}] of every preset. Ownership: new cJSON. */
cJSON *api_preset_list(void);

#endif
