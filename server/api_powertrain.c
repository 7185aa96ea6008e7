/*
 * api_powertrain.c - the spec's `powertrain` shorthand (DESIGN.md, docs/spec.md "A car from
 * public test data"): {"drive", "motors", "rated_power_kw"} expanded into complete front and
 * rear axles and, where the vehicle leaves them out, the geometry from the mass. The rules are
 * docs/spec.md's; the expansion is written into the document before it is decoded, so the
 * result's spec echoes it and decodes to the same car again.
 * Thread-safety: reentrant.
 */
#include "api_powertrain.h"

#include "api_decode.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Front share of the rated power of a two-motor AWD: the median of production dual-motor cars
 * (docs/spec.md). Three motors: one of three on the front; four: half. */
#define AWD2_FRONT_SHARE 0.40
#define MOTOR_MAX_RPM    16000.0     /* every derived motor */
#define BASE_OVER_MAX    (1.0 / 3.0) /* base speed over maximum speed */
#define DESIGN_TOP_KMH   200.0       /* the gear ratio puts maximum motor speed here */

typedef struct layout {
    int n[2];        /* drivetrains on the front and rear axle: 0, 1 (differential), 2 */
    double share[2]; /* share of the rated power on each axle */
    bool im[2];      /* an induction machine (the secondary axle of an AWD), else PMSM */
} layout;

static int layout_of(const char *drive, int motors, layout *l, api_error *err)
{
    memset(l, 0, sizeof *l);
    const bool front = !strcmp(drive, "front"), rear = !strcmp(drive, "rear");
    if (front || rear) {
        if (motors > 2)
            return api_fail(err, API_E_INCONSISTENT, "/powertrain/motors",
                            "/powertrain/motors: %d motors on one driven axle; at most 2 (one per "
                            "wheel), or \"drive\": \"awd\"",
                            motors);
        const int k = front ? 0 : 1;
        l->n[k] = motors;
        l->share[k] = 1.0;
        return 0;
    }
    if (motors < 2)
        return api_fail(err, API_E_INCONSISTENT, "/powertrain/motors",
                        "/powertrain/motors: an \"awd\" car needs 2 to 4 motors, got %d", motors);
    static const int nf[5] = {0, 0, 1, 1, 2}, nr[5] = {0, 0, 1, 2, 2};
    l->n[0] = nf[motors];
    l->n[1] = nr[motors];
    l->share[0] = motors == 2 ? AWD2_FRONT_SHARE : motors == 3 ? 1.0 / 3.0 : 0.5;
    l->share[1] = 1.0 - l->share[0];
    l->im[0] = true; /* the secondary axle idles cheaply: no magnets */
    return 0;
}

static double num_or(const cJSON *o, const char *key, double fallback)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsNumber(x) ? x->valuedouble : fallback;
}

static void put_default(cJSON *o, const char *key, double v)
{
    if (!cJSON_GetObjectItemCaseSensitive(o, key))
        cJSON_AddNumberToObject(o, key, v);
}

static double clamp(double x, double lo, double hi)
{
    return fmin(fmax(x, lo), hi);
}

/* Geometry from the mass where the vehicle leaves it out (docs/spec.md). */
static void geometry(cJSON *veh)
{
    const double m = num_or(veh, "mass_kg", 2000.0);
    const double r = clamp(0.31 + 0.04 * (m - 1500.0) / 1500.0, 0.30, 0.38);
    const double L = clamp(2.70 + 0.30 * (m - 1500.0) / 1500.0, 2.50, 3.40);
    put_default(veh, "wheel_radius_m", r);
    put_default(veh, "wheelbase_m", L);
    put_default(veh, "cg_to_front_m", 0.5 * num_or(veh, "wheelbase_m", L));
    put_default(veh, "cg_height_m", clamp(0.50 + 0.10 * (m - 1500.0) / 1500.0, 0.45, 0.70));
    put_default(veh, "track_m", 1.60);
    put_default(veh, "wheel_inertia_kgm2", clamp(0.8 + 0.6 * (m - 1500.0) / 1500.0, 0.7, 1.6));
}

/* One drivetrain of power_w at wheel radius r_w (docs/spec.md). Ownership: a new cJSON. */
static cJSON *drivetrain(double power_w, bool im, double r_w)
{
    const double w_max = MOTOR_MAX_RPM * 2.0 * EV_PI / 60.0;
    const double torque = power_w / (BASE_OVER_MAX * w_max);
    const double ratio = w_max * r_w / (DESIGN_TOP_KMH / 3.6);
    cJSON *d = cJSON_CreateObject(), *m = cJSON_AddObjectToObject(d, "motor");
    cJSON_AddStringToObject(m, "technology", im ? "im" : "pmsm");
    cJSON_AddNumberToObject(m, "peak_torque_nm", torque);
    cJSON_AddNumberToObject(m, "peak_power_w", power_w);
    cJSON_AddNumberToObject(m, "max_speed_rpm", MOTOR_MAX_RPM);
    cJSON_AddNumberToObject(m, "continuous_torque_nm", 0.5 * torque);
    cJSON_AddNumberToObject(m, "continuous_power_w", 0.5 * power_w);
    cJSON_AddNumberToObject(m, "rotor_inertia_kgm2", 0.04 * sqrt(power_w / 100e3));
    cJSON_AddStringToObject(cJSON_AddObjectToObject(m, "losses"), "model", "physical");
    cJSON_AddStringToObject(cJSON_AddObjectToObject(d, "inverter"), "model", "igbt");
    cJSON *g = cJSON_AddObjectToObject(d, "gearbox");
    cJSON_AddNumberToObject(g, "ratio", ratio);
    return d;
}

static int get_input(const cJSON *p, const char **drive, int *motors, double *power_kw,
                     api_error *err)
{
    for (const cJSON *c = p->child; c; c = c->next)
        if (strcmp(c->string, "drive") && strcmp(c->string, "motors") &&
            strcmp(c->string, "rated_power_kw")) {
            char path[96];
            return api_fail(err, API_E_UNKNOWN_KEY,
                            api_path_join(path, sizeof path, "/powertrain", c->string),
                            "unknown key \"%s\" in /powertrain; expected drive, motors, "
                            "rated_power_kw",
                            c->string);
        }
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(p, "drive");
    *drive = cJSON_GetStringValue(d);
    if (!*drive || (strcmp(*drive, "front") && strcmp(*drive, "rear") && strcmp(*drive, "awd")))
        return api_fail(err, d ? API_E_INVALID_VALUE : API_E_MISSING, "/powertrain/drive",
                        "/powertrain/drive: expected \"front\", \"rear\" or \"awd\"");
    const cJSON *m = cJSON_GetObjectItemCaseSensitive(p, "motors");
    if (!cJSON_IsNumber(m) || m->valuedouble != floor(m->valuedouble) || m->valuedouble < 1 ||
        m->valuedouble > 4)
        return api_fail(err, m ? API_E_OUT_OF_RANGE : API_E_MISSING, "/powertrain/motors",
                        "/powertrain/motors: expected an integer from 1 to 4");
    *motors = (int)m->valuedouble;
    const cJSON *pw = cJSON_GetObjectItemCaseSensitive(p, "rated_power_kw");
    double kw = 0.0;
    if (!pw)
        return api_fail(err, API_E_MISSING, "/powertrain/rated_power_kw",
                        "/powertrain/rated_power_kw: the total rated power, kW, is required");
    if (api_get_number(pw, "/powertrain/rated_power_kw", 1.0, 2000.0, &kw, err))
        return -1;
    *power_kw = kw;
    return 0;
}

int api_powertrain_expand(cJSON *work, bool user_axles, api_error *err)
{
    const cJSON *p = cJSON_GetObjectItemCaseSensitive(work, "powertrain");
    if (!p)
        return 0;
    if (!cJSON_IsObject(p))
        return api_fail(err, API_E_WRONG_TYPE, "/powertrain",
                        "/powertrain: expected {\"drive\", \"motors\", \"rated_power_kw\"}");
    if (user_axles)
        return api_fail(err, API_E_CONFLICT, "/powertrain",
                        "/powertrain and /front or /rear both describe the drivetrains: give one");
    const char *drive = "";
    int motors = 0;
    double kw = 0.0;
    layout l;
    if (get_input(p, &drive, &motors, &kw, err) || layout_of(drive, motors, &l, err))
        return -1;
    cJSON *veh = cJSON_GetObjectItemCaseSensitive(work, "vehicle");
    if (!veh)
        veh = cJSON_AddObjectToObject(work, "vehicle");
    if (!cJSON_IsObject(veh))
        return api_fail(err, API_E_WRONG_TYPE, "/vehicle", "/vehicle: expected an object");
    geometry(veh);
    const double r_w = num_or(veh, "wheel_radius_m", 0.33);
    static const char *const axles[2] = {"front", "rear"};
    for (int k = 0; k < 2; k++) {
        cJSON *a = cJSON_CreateObject();
        cJSON_AddStringToObject(a, "layout",
                                l.n[k] == 2   ? "independent"
                                : l.n[k] == 1 ? "axle"
                                              : "none");
        if (l.n[k])
            api_put(a, "drivetrain", drivetrain(1e3 * kw * l.share[k] / l.n[k], l.im[k], r_w));
        cJSON_DeleteItemFromObjectCaseSensitive(work, axles[k]);
        api_put(work, axles[k], a);
    }
    cJSON_DeleteItemFromObjectCaseSensitive(work, "powertrain");
    return 0;
}
