/*
 * test_spec.c - the spec decoder (DESIGN.md "The spec"): a table of bad specs, each with the
 * JSON Pointer its error must name; presets, overrides and defaults; the normalised echo
 * decodes back to itself; conversion to the core's SI parameters against hand values.
 */
#include "api_decode.h"
#include "api_model.h"
#include "api_sim.h"
#include "api_spec.h"
#include "check.h"

#include <math.h>
#include <stdlib.h>

#define Q  "{\"preset\": \"quad-suv\", "
#define FD "\"front\": {\"drivetrain\": "
#define POLY_DT(losses)                                                                            \
    "{\"name\": \"t\", \"vehicle\": {\"mass_kg\": 2000, \"wheel_radius_m\": 0.3, "                 \
    "\"wheelbase_m\": 2.7, \"cg_to_front_m\": 1.3, \"cg_height_m\": 0.5, "                         \
    "\"drag_coefficient\": 0.3, \"frontal_area_m2\": 2.2, \"rolling_resistance\": 0.01}, "         \
    "\"front\": {\"layout\": \"independent\", \"drivetrain\": {\"motor\": {\"peak_torque_nm\": "   \
    "200, \"peak_power_w\": 80000, \"max_speed_rpm\": 16000, \"losses\": " losses "}, "            \
    "\"gearbox\": {\"ratio\": 10}}}}"
#define TABLE_AXES "\"speed_rpm\": [0, 5000, 10000], \"torque_nm\": [-100, 0, 100], "

typedef struct bad_case {
    const char *json;
    const char *path; /* JSON Pointer the error must name */
    int http;
} bad_case;

static const bad_case bad[] = {
    {Q "\"vehicle\": {\"mass_kg\": 0}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"mass_kg\": -5}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"mass_kg\": \"heavy\"}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"mass_kg\": 1e999}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"mass_kg\": null}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"wheel_radius_m\": 50}}", "/vehicle/wheel_radius_m", 422},
    {Q "\"vehicle\": {\"mass_kgs\": 5}}", "/vehicle/mass_kgs", 422},
    /* a key given twice is refused before any unknown one; an unknown key after known ones */
    {Q "\"vehicle\": {\"mass_kg\": 1500, \"zz\": 1, \"mass_kg\": 1600}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"zz\": 1, \"mass_kg\": 1500, \"mass_kg\": 1600}}", "/vehicle/mass_kg", 422},
    {Q "\"vehicle\": {\"payload_kg\": 5, \"mass_kg\": 1500, \"zz\": 1}}", "/vehicle/zz", 422},
    {Q "\"vehical\": {}}", "/vehical", 422},
    {Q "\"vehicle\": {\"cg_to_front_m\": 3.0}}", "/vehicle/cg_to_front_m", 422},
    {Q "\"vehicle\": {\"adhesion\": 0}}", "/vehicle/adhesion", 422},
    {Q "\"vehicle\": {\"drag_coefficient\": -0.3}}", "/vehicle/drag_coefficient", 422},
    {Q "\"vehicle\": {\"payload_kg\": -1}}", "/vehicle/payload_kg", 422},
    {Q "\"vehicle\": {\"wind_speed_kmh\": 500}}", "/vehicle/wind_speed_kmh", 422},
    {Q "\"vehicle\": {\"cg_height_m\": 2.99}}", "/vehicle/cg_height_m", 422},
    {Q "\"vehicle\": {\"road_load\": {\"a_n\": -1}}}", "/vehicle/road_load/a_n", 422},
    {Q "\"vehicle\": {\"road_load\": {\"a\": 1}}}", "/vehicle/road_load/a", 422},
    {Q "\"vehicle\": {\"drag_coefficient\": null}}", "/vehicle/drag_coefficient", 422},
    {Q "\"front\": {\"layout\": \"tandem\"}}", "/front/layout", 422},
    {Q FD "{\"preset\": \"pmsm-90kw\"}}}", "/front/drivetrain/preset", 422},
    {Q FD "5}}", "/front/drivetrain", 422},
    {Q FD "{\"motor\": {\"peak_torque_nm\": 0}}}}", "/front/drivetrain/motor/peak_torque_nm", 422},
    {Q FD "{\"motor\": {\"technology\": \"dc\"}}}}", "/front/drivetrain/motor/technology", 422},
    {Q FD "{\"motor\": {\"peak_power_w\": 1e9}}}}", "/front/drivetrain/motor/peak_power_w", 422},
    {Q FD "{\"motor\": {\"max_speed_rpm\": 70000}}}}", "/front/drivetrain/motor/max_speed_rpm",
     422},
    {Q FD "{\"dc_voltage_v\": 5}}}", "/front/drivetrain/dc_voltage_v", 422},
    {Q FD "{\"motor\": {\"continuous_torque_nm\": 500}}}}",
     "/front/drivetrain/motor/continuous_torque_nm", 422},
    {Q FD "{\"motor\": {\"losses\": {\"model\": \"magic\"}}}}}",
     "/front/drivetrain/motor/losses/model", 422},
    {Q FD "{\"motor\": {\"losses\": {\"model\": \"physical\", \"terms\": [[0, 0, 1]]}}}}}",
     "/front/drivetrain/motor/losses/terms", 422},
    {POLY_DT("{\"model\": \"polynomial\", \"terms\": [[4, 0, 1]]}"),
     "/front/drivetrain/motor/losses/terms/0", 422},
    {POLY_DT("{\"model\": \"polynomial\", \"terms\": [[0, 1]]}"),
     "/front/drivetrain/motor/losses/terms/0", 422},
    {POLY_DT("{\"model\": \"polynomial\"}"), "/front/drivetrain/motor/losses/terms", 422},
    {POLY_DT("{\"model\": \"polynomial\", \"terms\": [[0, 0, 1]], \"idle_terms\": [[0, 0, 1]]}"),
     "/front/drivetrain/motor/losses/idle_terms/0", 422},
    {POLY_DT(
         "{\"model\": \"table\", \"speed_rpm\": [0, 5000, 5000], \"torque_nm\": [-100, 0, 100], "
         "\"loss_w\": [[1, 1, 1], [1, 1, 1], [1, 1, 1]]}"),
     "/front/drivetrain/motor/losses/speed_rpm/2", 422},
    /* holes are measured maps' way (null: not measured, filled from the nearest cell); a
     * table of holes only is refused */
    {POLY_DT("{\"model\": \"table\", " TABLE_AXES
             "\"loss_w\": [[null, null, null], [null, null, null], [null, null, null]]}"),
     "/front/drivetrain/motor/losses/loss_w", 422},
    {POLY_DT("{\"model\": \"table\", " TABLE_AXES
             "\"loss_w\": [[1, 1, 1], [1, -1, 1], [1, 1, 1]]}"),
     "/front/drivetrain/motor/losses/loss_w/1/1", 422},
    {POLY_DT("{\"model\": \"table\", " TABLE_AXES "\"loss_w\": [[1, 1, 1], [1, 1, 1]]}"),
     "/front/drivetrain/motor/losses/loss_w", 422},
    {POLY_DT("{\"model\": \"efficiency_table\", " TABLE_AXES
             "\"efficiency\": [[0.9, 1.2, 0.9], [0.9, 0.9, 0.9], [0.9, 0.9, 0.9]]}"),
     "/front/drivetrain/motor/losses/efficiency/0/1", 422},
    {POLY_DT("{\"model\": \"efficiency_table\", " TABLE_AXES
             "\"efficiency\": [[0.9, 0.9, 0.9], [0.9, 0.9], [0.9, 0.9, 0.9]]}"),
     "/front/drivetrain/motor/losses/efficiency/1", 422},
    {POLY_DT("{\"model\": \"efficiency_table\", " TABLE_AXES
             "\"efficiency\": [[0.9, 0.0, 0.9], [0.9, 0.9, 0.9], [0.9, 0.9, 0.9]]}"),
     "/front/drivetrain/motor/losses/efficiency/0/1", 422},
    {POLY_DT("{\"model\": \"table\", " TABLE_AXES "\"loss_w\": [[1, 1, 1], [1, 1, 1], [1, 1, 1]], "
             "\"idle_loss_w\": [1, 2]}"),
     "/front/drivetrain/motor/losses/idle_loss_w", 422},
    {Q FD "{\"inverter\": {\"model\": \"gto\"}}}}", "/front/drivetrain/inverter/model", 422},
    {Q FD "{\"inverter\": {\"model\": \"constant\", \"efficiency\": 1.5}}}}",
     "/front/drivetrain/inverter/efficiency", 422},
    {Q FD "{\"inverter\": {\"model\": \"igbt\", \"efficiency\": 0.97}}}}",
     "/front/drivetrain/inverter/efficiency", 422},
    {Q "\"rear\": {\"drivetrain\": {\"gearbox\": {\"ratio\": 0}}}}",
     "/rear/drivetrain/gearbox/ratio", 422},
    {Q "\"rear\": {\"drivetrain\": {\"gearbox\": {\"spin_loss_nm\": [0.1]}}}}",
     "/rear/drivetrain/gearbox/spin_loss_nm", 422},
    {Q "\"rear\": {\"drivetrain\": {\"gearbox\": {\"mesh_efficiency\": 1.1}}}}",
     "/rear/drivetrain/gearbox/mesh_efficiency", 422},
    {Q "\"rear\": {\"drivetrain\": {\"gearbox\": {\"decoupler\": \"yes\"}}}}",
     "/rear/drivetrain/gearbox/decoupler", 422},
    {Q "\"battery\": {\"cells_series\": 96.5}}", "/battery/cells_series", 422},
    {Q "\"battery\": {\"soc_initial\": 1.5}}", "/battery/soc_initial", 422},
    {Q "\"battery\": {\"soc_min\": 0.95}}", "/battery/soc_initial", 422},
    {Q "\"battery\": {\"ocv_v\": {\"soc\": [0, 0.5, 1], \"value\": [3.5, 3.4, 4.2]}}}",
     "/battery/ocv_v/value/1", 422},
    {Q "\"battery\": {\"ocv_v\": {\"soc\": [0.1, 0.5, 1], \"value\": [3.5, 3.7, 4.2]}}}",
     "/battery/ocv_v/soc", 422},
    {Q "\"battery\": {\"preset\": \"pmsm-80kw\"}}", "/battery/preset", 422},
    {Q "\"battery\": {\"cell_capacity_ah\": 0}}", "/battery/cell_capacity_ah", 422},
    {Q "\"battery\": {\"max_charge_c_rate\": 0}}", "/battery/max_charge_c_rate", 422},
    {Q "\"battery\": {\"cell_voltage_min_v\": 4.3}}", "/battery/cell_voltage_min_v", 422},
    {Q "\"battery\": {\"r0_ohm\": {\"soc\": [0, 1], \"value\": [0.001, -0.001]}}}",
     "/battery/r0_ohm/value/1", 422},
    {Q "\"battery\": {\"rc_resistance_ohm\": -1}}", "/battery/rc_resistance_ohm", 422},
    {Q "\"battery\": {\"cells_parallel\": 0}}", "/battery/cells_parallel", 422},
    {Q "\"battery\": {\"charge_efficiency\": 0.2}}", "/battery/charge_efficiency", 422},
    {Q FD "{\"inverter\": {\"model\": \"sic\", \"v_ce0_v\": 1}}}}",
     "/front/drivetrain/inverter/v_ce0_v", 422},
    {Q FD "{\"inverter\": {\"switching_frequency_hz\": 0}}}}",
     "/front/drivetrain/inverter/switching_frequency_hz", 422},
    {Q FD "{\"motor\": {\"rotor_inertia_kgm2\": -0.1}}}}",
     "/front/drivetrain/motor/rotor_inertia_kgm2", 422},
    {Q FD "{\"motor\": {\"generating_torque_scale\": 3}}}}",
     "/front/drivetrain/motor/generating_torque_scale", 422},
    {Q "\"cycle\": \"wltc_class4\"}", "/cycle", 422},
    {Q "\"cycle\": 7}", "/cycle", 422},
    {Q "\"cycle\": {\"time_s\": [0, 1, 2], \"speed_kmh\": [0, 1]}}", "/cycle/speed_kmh", 422},
    {Q "\"cycle\": {\"time_s\": [0, 1, 2], \"speed_kmh\": [0, -1, 0]}}", "/cycle/speed_kmh/1", 422},
    {Q "\"cycle\": {\"time_s\": [0, 1, 1], \"speed_kmh\": [0, 1, 0]}}", "/cycle/time_s/2", 422},
    {Q "\"cycle\": {\"time_s\": [0, 1], \"speed_kmh\": [0, 0], \"grade\": [0, 0]}}", "/cycle/grade",
     422},
    {Q "\"cycle\": {\"csv\": \"time_s,speed_kmh\\n0,0\\n1,abc\\n\"}}", "/cycle/csv", 422},
    {Q "\"cycle\": {\"csv\": \"t,v\\n0,0\\n\"}}", "/cycle/csv", 422},
    {Q "\"strategies\": [\"ED\", \"XX\"]}", "/strategies/1", 422},
    {Q "\"strategies\": [\"ED\", \"ED\"]}", "/strategies/1", 422},
    {Q "\"strategies\": []}", "/strategies", 422},
    {Q "\"options\": {\"dt_s\": 0}}", "/options/dt_s", 422},
    {Q "\"options\": {\"front_ratio_min\": 1.5}}", "/options/front_ratio_min", 422},
    {Q "\"options\": {\"model\": \"sideways\"}}", "/options/model", 422},
    {Q "\"options\": {\"regen_min_kmh\": 20}}", "/options/regen_min_kmh", 422},
    {Q "\"name\": 5}", "/name", 422},
    {Q "\"vehicle\": {\"mass_kg\": 2000, \"mass_kg\": 2100}}", "/vehicle/mass_kg", 422},
    {"{\"preset\": \"quad-suv2\"}", "/preset", 422},
    {"{\"preset\": 5}", "/preset", 422},
    {"{\"name\": \"x\"}", "/vehicle", 422},
    {"[]", "", 422},
    {"{\"preset\": \"quad-suv\",", "", 400},
    {"", "", 400},
    {"{} {}", "", 400},
};

/* A finite number as api_json_number's definition writes it: 0 with its sign, an integer below
 * 1e15 as its digits, else the first of %.15g, %.16g, %.17g that reads back as the same double. */
static void by_definition(double d, char want[40])
{
    if (d == 0.0)
        snprintf(want, 40, signbit(d) ? "-0" : "0");
    else if (fabs(d) < 1e15 && d == (double)(long long)d)
        snprintf(want, 40, "%lld", (long long)d);
    else
        for (int p = 15; p <= 17; p++) {
            snprintf(want, 40, "%.*g", p, d);
            if (strtod(want, NULL) == d)
                break;
        }
}

/* api_json_number against its definition (by_definition); over integers, halves, user-like
 * decimals, random bit patterns of every magnitude, powers of two and their neighbours, and
 * subnormals. */
static void numbers_print_in_their_shortest_round_trip_form(void)
{
    unsigned long long x = 0x9e3779b97f4a7c15ull;
    int wrong = 0;
    for (int k = 0; k < 400000; k++) {
        double d;
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        switch (k % 6) {
        case 0:
            memcpy(&d, &x, sizeof d);
            break; /* any bit pattern */
        case 1:
            d = (double)(x % 100000) / 1000.0;
            break; /* user-like decimals */
        case 2:
            d = (double)(x % 1000000) * 0.5 - 2e5;
            break; /* halves and integers */
        case 4:    /* powers of two and their neighbours: unevenly spaced doubles around them */
            d = nextafter(ldexp(1.0, (int)(x % 2098) - 1074), (x >> 40) % 3 ? 0.0 : HUGE_VAL);
            if ((x >> 40) % 3 == 1)
                d = ldexp(1.0, (int)(x % 2098) - 1074);
            break;
        case 5: /* subnormals */
            d = ldexp((double)(x >> 12), -1074);
            break;
        default:
            d = ldexp((double)(x >> 11), (int)(x % 200) - 150);
            break;
        }
        if (!isfinite(d))
            continue;
        char want[40], got[32];
        by_definition(d, want);
        api_json_number(d, got);
        if (strcmp(want, got) && wrong++ < 5)
            printf("  %.17g: want %s, got %s\n", d, want, got);
    }
    CHECK(wrong == 0);
    /* printed three times, in three orders: the numbers the printer remembers (by their bits,
     * 512 of them, so that 4096 numbers share every place several times) still give their own
     * text by the definition, and its length */
    enum { AGAIN = 4096 };
    static double again[AGAIN];
    for (int k = 0; k < AGAIN; k++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        again[k] = k % 2 ? (double)(x % 100000) / 1000.0 + 0.0005 : ldexp((double)(x >> 11), -40);
    }
    int changed = 0;
    for (int pass = 0; pass < 3; pass++)
        for (int k = 0; k < AGAIN; k++) {
            const int i = pass == 0 ? k : pass == 1 ? AGAIN - 1 - k : (k * 7) % AGAIN;
            char want[40], got[32];
            by_definition(again[i], want);
            const size_t n = api_json_number(again[i], got);
            changed += strcmp(got, want) != 0 || n != strlen(want);
        }
    CHECK(changed == 0);
    char b[32];
    api_json_number(0.288, b);
    CHECK(!strcmp(b, "0.288"));
    api_json_number(2.2, b);
    CHECK(!strcmp(b, "2.2"));
    api_json_number(1e300, b);
    CHECK(!strcmp(b, "1e+300"));
    api_json_number(-1.5e-7, b);
    CHECK(!strcmp(b, "-1.5e-07"));
    /* zero keeps its sign; what JSON cannot write is null; the length returned is strlen */
    CHECK(api_json_number(0.0, b) == 1 && !strcmp(b, "0"));
    CHECK(api_json_number(-0.0, b) == 2 && !strcmp(b, "-0"));
    CHECK(api_json_number(NAN, b) == 4 && !strcmp(b, "null"));
    CHECK(api_json_number(-HUGE_VAL, b) == 4 && !strcmp(b, "null"));
    CHECK(api_json_number(0.288, b) == 5);
    /* integers below 1e15 as their digits (%lld), from 1e15 on as %.15g's exponent form */
    CHECK(api_json_number(17.0, b) == 2 && !strcmp(b, "17"));
    CHECK(api_json_number(-3600.0, b) == 5 && !strcmp(b, "-3600"));
    CHECK(api_json_number(999999999999999.0, b) == 15 && !strcmp(b, "999999999999999"));
    CHECK(api_json_number(-123456789012345.0, b) == 16 && !strcmp(b, "-123456789012345"));
    CHECK(api_json_number(1e15, b) == 5 && !strcmp(b, "1e+15"));
    CHECK(api_json_number(4503599627370497.0, b) == 16 && !strcmp(b, "4503599627370497"));
}

/* A JSON Pointer from a path and a key: '~' as "~0" and '/' as "~1" (RFC 6901), cut short of
 * the buffer's end with its NUL; worked out by hand. */
static void paths_join_with_escapes_and_stay_in_the_buffer(void)
{
    char b[64];
    CHECK(!strcmp(api_path_join(b, sizeof b, "/front", "drivetrain"), "/front/drivetrain"));
    CHECK(!strcmp(api_path_join(b, sizeof b, "", "a/b~c"), "/a~1b~0c"));
    CHECK(!strcmp(api_path_join(b, sizeof b, "/x", "~"), "/x/~0"));
    /* 8 bytes: a key's character goes in while the length n so far has n + 3 < 8, so "/ab/"
     * and one; 9 bytes: one and an escape; a path too long keeps 6 characters and the '/' */
    char s[8], s9[9];
    CHECK(!strcmp(api_path_join(s, sizeof s, "/ab", "cdefgh"), "/ab/c"));
    CHECK(!strcmp(api_path_join(s, sizeof s, "/ab", "c/d"), "/ab/c"));
    CHECK(!strcmp(api_path_join(s9, sizeof s9, "/ab", "c/d"), "/ab/c~1"));
    CHECK(!strcmp(api_path_join(s9, sizeof s9, "/ab", "cdefgh"), "/ab/cd"));
    CHECK(!strcmp(api_path_join(s, sizeof s, "/abcdefgh", "k"), "/abcde/"));
}

static void every_bad_spec_names_its_json_path(void)
{
    const size_t n = sizeof bad / sizeof bad[0];
    CHECK(n >= 30);
    for (size_t i = 0; i < n; i++) {
        api_spec s;
        api_error err = {0};
        const int rc = api_spec_parse(bad[i].json, strlen(bad[i].json), &s, &err);
        const bool ok = rc == -1 && strcmp(err.path, bad[i].path) == 0 && err.http == bad[i].http;
        if (!ok)
            printf("  case %zu: rc %d http %d path '%s' (want '%s' %d): %s\n", i, rc, err.http,
                   err.path, bad[i].path, bad[i].http, err.message);
        CHECK(ok);
        CHECK(rc == 0 || (err.message[0] != '\0' && err.code != API_E_NONE));
        CHECK(s.normalized == NULL);
        api_spec_free(&s);
    }
}

static cJSON *at(const cJSON *root, const char *p1, const char *p2, const char *p3)
{
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(root, p1);
    if (p2)
        o = cJSON_GetObjectItemCaseSensitive(o, p2);
    if (p3)
        o = cJSON_GetObjectItemCaseSensitive(o, p3);
    return (cJSON *)o;
}

static int parse(const char *json, api_spec *s)
{
    api_error err = {0};
    const int rc = api_spec_parse(json, strlen(json), s, &err);
    if (rc)
        printf("  unexpected error at '%s': %s\n", err.path, err.message);
    return rc;
}

static void a_preset_gives_a_complete_spec_with_every_default_echoed(void)
{
    api_spec s;
    CHECK(parse("{\"preset\": \"quad-suv\"}", &s) == 0);
    const cJSON *n = s.normalized;
    CHECK(cJSON_GetNumberValue(at(n, "vehicle", "mass_kg", NULL)) == 2250);
    CHECK(cJSON_GetNumberValue(at(n, "vehicle", "aux_power_w", NULL)) == 300);
    CHECK(strcmp(cJSON_GetStringValue(at(n, "front", "layout", NULL)), "independent") == 0);
    CHECK(cJSON_GetNumberValue(at(n, "battery", "cells_series", NULL)) == 96);
    CHECK(cJSON_GetNumberValue(at(n, "battery", "charge_efficiency", NULL)) == 0.86);
    CHECK(strcmp(cJSON_GetStringValue(at(n, "cycle", NULL, NULL)), "wltc_class3b") == 0);
    CHECK(cJSON_GetArraySize(at(n, "strategies", NULL, NULL)) == 5);
    CHECK(cJSON_GetNumberValue(at(n, "options", "front_ratio_min", NULL)) == 0.5); /* the thesis' */
    CHECK(cJSON_GetNumberValue(at(n, "options", "front_ratio_max", NULL)) == 1.0);
    CHECK(strcmp(cJSON_GetStringValue(at(n, "options", "primary_axle", NULL)), "auto") == 0);
    CHECK(strcmp(cJSON_GetStringValue(at(n, "options", "braking_distribution", NULL)),
                 "front_first") == 0);
    CHECK(cJSON_GetNumberValue(at(n, "options", "dt_s", NULL)) == 1.0);
    const cJSON *motor = at(at(n, "front", "drivetrain", "motor"), NULL, NULL, NULL);
    (void)motor;
    CHECK(cJSON_GetNumberValue(
              at(at(n, "front", "drivetrain", NULL), "motor", "peak_torque_nm", NULL)) == 200);
    CHECK(strcmp(cJSON_GetStringValue(
                     at(at(n, "front", "drivetrain", NULL), "inverter", "model", NULL)),
                 "igbt") == 0);
    CHECK(cJSON_GetNumberValue(
              at(at(n, "front", "drivetrain", NULL), "inverter", "standby_w", NULL)) == 30);
    CHECK(s.front.drivetrain.motor.technology == MOT_PMSM);
    CHECK(s.cycle.builtin != NULL && s.strategies.n == 5 && s.strategies.v[4] == ALLOC_OPT);
    CHECK(cJSON_GetObjectItemCaseSensitive(n, "preset") == NULL);
    api_spec_free(&s);
}

static void overrides_merge_object_by_object(void)
{
    api_spec s;
    CHECK(parse(Q "\"vehicle\": {\"mass_kg\": 2500}, \"front\": {\"drivetrain\": {\"preset\": "
                  "\"srm-80kw\", \"gearbox\": {\"ratio\": 9}}}}",
                &s) == 0);
    CHECK(s.vehicle.mass_kg == 2500);
    CHECK(s.vehicle.cg_height_m == 0.60); /* kept from the preset */
    CHECK(s.front.drivetrain.motor.technology == MOT_SRM);
    CHECK(s.front.drivetrain.gearbox.ratio == 9.0);
    CHECK(s.rear.drivetrain.motor.technology == MOT_PMSM);
    CHECK(s.rear.drivetrain.gearbox.ratio == 10.5);
    api_spec_free(&s);
    CHECK(parse(Q FD "{\"motor\": {\"preset\": \"im-80kw\"}}}}", &s) == 0);
    CHECK(s.front.drivetrain.motor.technology == MOT_IM);
    CHECK(s.front.drivetrain.motor.max_speed_rpm == 15000);
    CHECK(s.front.drivetrain.gearbox.ratio == 10.5);
    api_spec_free(&s);
}

static void layout_none_removes_the_axles_drivetrains(void)
{
    api_spec s;
    CHECK(parse(Q "\"front\": {\"layout\": \"none\"}}", &s) == 0);
    CHECK(api_axle_drivetrains(&s.front) == 0 && api_axle_drivetrains(&s.rear) == 2);
    CHECK(at(s.normalized, "front", "drivetrain", NULL) == NULL);
    api_spec_free(&s);
}

static void omitted_rear_is_the_same_as_front(void)
{
    api_spec s;
    CHECK(parse(POLY_DT("{\"model\": \"polynomial\", \"terms\": [[0, 0, 150], [1, 1, 0.001]], "
                        "\"idle_terms\": [[1, 0.5]]}"),
                &s) == 0);
    const api_losses *l = &s.rear.drivetrain.motor.losses;
    CHECK(l->model == API_LOSS_POLYNOMIAL && l->terms.n == 2 && l->idle_terms.n == 1);
    CHECK(l->terms.t[1].i == 1 && l->terms.t[1].j == 1 && l->terms.t[1].k == 0.001);
    CHECK(l->idle_terms.t[0].i == 1 && l->idle_terms.t[0].k == 0.5);
    CHECK(s.rear.drivetrain.inverter.model == API_INV_IGBT);
    CHECK(s.battery.cells_series == 96 && s.battery.ocv_v.n == 7 &&
          s.battery.ocv_v.value[6] == 4.19);
    api_spec_free(&s);
}

static void tables_decode_row_by_speed(void)
{
    api_spec s;
    CHECK(parse(POLY_DT("{\"model\": \"table\", " TABLE_AXES "\"loss_w\": [[1, 2, 3], [4, 5, 6], "
                        "[7, 8, 9]], \"idle_loss_w\": [0, 10, 20]}"),
                &s) == 0);
    const api_losses *l = &s.front.drivetrain.motor.losses;
    CHECK(l->speed_rpm.n == 3 && l->torque_nm.n == 3 && l->values[1 * 3 + 2] == 6.0);
    CHECK(l->has_idle && l->idle_loss_w[2] == 20.0);
    api_spec_free(&s);
}

static void the_normalised_spec_decodes_to_itself(void)
{
    static const char *const specs[] = {
        "{\"preset\": \"quad-suv\"}", "{\"preset\": \"model3-awd\"}",
        Q "\"cycle\": {\"name\": \"hill\", \"time_s\": [0, 10, 20], \"speed_kmh\": [0, 36, 0], "
          "\"grade_pct\": [0, 5, 5]}}",
        POLY_DT("{\"model\": \"efficiency_table\", " TABLE_AXES "\"efficiency\": [[0.9, 0.9, "
                "0.9], [0.9, 0.95, 0.9], [0.9, 0.9, 0.9]]}")};
    for (size_t i = 0; i < sizeof specs / sizeof specs[0]; i++) {
        api_spec a, b;
        CHECK(parse(specs[i], &a) == 0);
        char *text = cJSON_PrintUnformatted(a.normalized);
        CHECK(parse(text, &b) == 0);
        CHECK(cJSON_Compare(a.normalized, b.normalized, 1));
        cJSON_free(text);
        api_spec_free(&a);
        api_spec_free(&b);
    }
}

static void user_cycles_from_arrays_and_csv_are_converted_to_si(void)
{
    api_spec s;
    CHECK(parse(Q "\"cycle\": {\"time_s\": [0, 10, 20], \"speed_kmh\": [0, 36, 0], "
                  "\"grade_pct\": [0, 10, 10]}}",
                &s) == 0);
    cyc_trace t;
    api_spec_cycle_trace(&s, &t);
    CHECK(t.n == 3 && t.speed_m_s[1] == 10.0);
    CHECK_NEAR_REL(t.grade_rad[1], atan(0.1), 1e-15);
    api_spec_free(&s);
    CHECK(parse(Q "\"cycle\": {\"csv\": \"speed_kmh,time_s\\r\\n0,0\\r\\n72, 5\\n\\n0,10\\n\"}}",
                &s) == 0);
    api_spec_cycle_trace(&s, &t);
    CHECK(t.n == 3 && t.time_s[1] == 5.0 && t.speed_m_s[1] == 20.0 && t.grade_rad == NULL);
    api_spec_free(&s);
}

static void vehicle_parameters_in_si_with_reflected_inertia(void)
{
    api_spec s;
    CHECK(parse(Q "\"vehicle\": {\"payload_kg\": 150, \"wind_speed_kmh\": -36}}", &s) == 0);
    veh_params p;
    api_spec_vehicle_params(&s, &p);
    CHECK(p.mass_kg == 2400.0);
    CHECK_NEAR_REL(p.wind_speed_m_s, -10.0, 1e-15);
    /* two wheels of 1.1 kg m^2 plus two drivetrains of (0.03 + 0.005) kg m^2 times 10.5^2 */
    CHECK_NEAR_REL(p.inertia_front_kg_m2, 2 * 1.1 + 2 * 0.035 * 110.25, 1e-12);
    CHECK(p.road_model == VEH_ROAD_COEFFICIENTS && p.rolling_f0 == 0.010);
    api_spec_free(&s);
    CHECK(parse("{\"preset\": \"model3-awd\"}", &s) == 0);
    api_spec_vehicle_params(&s, &p);
    CHECK(p.road_model == VEH_ROAD_COASTDOWN && p.coast_a_n == 156 && p.coast_c_n_s2_m2 == 0.329);
    CHECK_NEAR_REL(p.inertia_rear_kg_m2, 2 * 1.0 + 1 * 0.045 * 81.0, 1e-12);
    api_spec_free(&s);
}

static void malformed_json_reports_line_and_column(void)
{
    api_spec s;
    api_error err = {0};
    const char *text = "{\n  \"preset\": \"quad-suv\",\n  \"vehicle\": ,\n}";
    CHECK(api_spec_parse(text, strlen(text), &s, &err) == -1);
    CHECK(err.http == 400);
    CHECK(strstr(err.message, "line 3") != NULL);
    CHECK(strstr(err.message, "column 14") != NULL);
}

static void every_preset_normalises(void)
{
    cJSON *list = api_preset_list();
    CHECK(cJSON_GetArraySize(list) >= 11);
    for (const cJSON *p = list->child; p; p = p->next) {
        api_error err = {0};
        cJSON *j = api_preset_get(cJSON_GetStringValue(cJSON_GetObjectItem(p, "name")), &err);
        CHECK(j != NULL);
        cJSON_Delete(j);
    }
    cJSON_Delete(list);
    api_error err = {0};
    CHECK(api_preset_get("nope", &err) == NULL && err.http == 404);
}

/* An answer built while an allocation failed is never passed on as whole: the check after
 * building says so whichever allocation failed, and the answer of a clean build passes. Two
 * strategies: the second copies the histogram edges the first printed. */
static void an_answer_built_short_of_memory_is_refused(void)
{
    static const char text[] =
        "{\"preset\": \"quad-suv\", \"cycle\": \"sc03\", \"strategies\": [\"ED\", \"SA\"]}";
    api_spec s;
    api_error err = {0};
    CHECK(api_spec_parse(text, strlen(text), &s, &err) == 0);
    api_json_intact();
    cJSON *whole = api_json_checked(api_simulate_run(&s, &err), &err);
    CHECK(whole != NULL);
    cJSON_Delete(whole);
    int refused = 0, failed = 0, whole_when_clean = 1;
    for (unsigned long n = 1; n < 2000; n += 5) { /* the answer makes about 210 */
        api_json_fail_nth(n);
        api_error e = {0};
        cJSON *out = api_json_checked(api_simulate_run(&s, &e), &e);
        if (api_json_fail_pending()) { /* the answer needs fewer allocations: it is whole */
            whole_when_clean &= out != NULL;
        } else {
            failed++;
            const bool ok = out == NULL && e.http == 500;
            if (!ok)
                printf("  allocation %lu failing: answer %p, code %s: %s\n", n, (void *)out,
                       api_code_name(e.code), e.message);
            refused += ok;
        }
        cJSON_Delete(out);
        api_json_fail_nth(0);
        api_json_intact();
    }
    printf("  %d of the answer's allocations made to fail\n", failed);
    CHECK(failed > 20 && whole_when_clean);
    CHECK(refused == failed);
    api_spec_free(&s);
}

int main(void)
{
    api_json_hooks_install();
    every_bad_spec_names_its_json_path();
    numbers_print_in_their_shortest_round_trip_form();
    paths_join_with_escapes_and_stay_in_the_buffer();
    a_preset_gives_a_complete_spec_with_every_default_echoed();
    overrides_merge_object_by_object();
    layout_none_removes_the_axles_drivetrains();
    omitted_rear_is_the_same_as_front();
    tables_decode_row_by_speed();
    the_normalised_spec_decodes_to_itself();
    user_cycles_from_arrays_and_csv_are_converted_to_si();
    vehicle_parameters_in_si_with_reflected_inertia();
    malformed_json_reports_line_and_column();
    every_preset_normalises();
    an_answer_built_short_of_memory_is_refused();
    return CHECK_DONE();
}
