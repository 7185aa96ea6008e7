/*
 * api_presets.c - the built-in presets as JSON text, looked up by kind and name; their
 * resolution in a document ({"preset": NAME, ...overrides}, merged object by object, presets
 * naming presets), and the normalised preset and the list that the CLI and daemon serve.
 * Every value and its source is in docs/presets.md.
 * Thread-safety: immutable data; reentrant.
 */
#include "api_presets.h"

#include "api_decode.h"
#include "api_spec.h"
#include "api_spec_impl.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))

#define NMC_OCV                                                                                    \
    "\"ocv_v\": {\"soc\": [0, 0.1, 0.25, 0.5, 0.75, 0.9, 1], "                                     \
    "\"value\": [3.50, 3.57, 3.63, 3.71, 3.93, 4.08, 4.19]}"

static const api_preset presets[] = {
    {"quad-suv", API_KIND_VEHICLE,
     "Mid-size SUV with four identical on-board 80 kW PMSM drivetrains (the thesis' car)",
     "{\"name\": \"quad-suv\","
     " \"vehicle\": {\"mass_kg\": 2250, \"payload_kg\": 0, \"wheel_radius_m\": 0.36,"
     "  \"wheelbase_m\": 2.66, \"cg_to_front_m\": 1.30, \"cg_height_m\": 0.60, \"track_m\": 1.62,"
     "  \"drag_coefficient\": 0.35, \"frontal_area_m2\": 2.55, \"rolling_resistance\": 0.010,"
     "  \"road_load\": null, \"wheel_inertia_kgm2\": 1.1, \"adhesion\": 0.9,"
     "  \"air_density_kg_m3\": 1.2, \"aux_power_w\": 300},"
     " \"front\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\"}},"
     " \"rear\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\"}},"
     " \"battery\": {\"preset\": \"quad-suv-pack\"},"
     " \"options\": {\"front_ratio_min\": 0.5, \"braking_distribution\": \"front_first\"}}"},
    {"quad-suv-disconnect", API_KIND_VEHICLE,
     "The quad-suv with a wheel-side disconnect on every drivetrain and r free in [0, 1]: an idle "
     "axle stands still",
     "{\"preset\": \"quad-suv\", \"name\": \"quad-suv-disconnect\","
     " \"front\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\","
     "  \"gearbox\": {\"decoupler\": \"wheel_side\"}}},"
     " \"rear\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\","
     "  \"gearbox\": {\"decoupler\": \"wheel_side\"}}},"
     " \"options\": {\"front_ratio_min\": 0, \"braking_distribution\": \"r13h\"}}"},
    {"ioniq5-awd", API_KIND_VEHICLE,
     "E-GMP-style AWD (Hyundai Ioniq 5 72.6 kWh AWD): PMSM rear 155 kW primary, PMSM front 70 kW "
     "behind a wheel-side disconnect, 800 V SiC",
     "{\"name\": \"ioniq5-awd\","
     " \"vehicle\": {\"mass_kg\": 2100, \"payload_kg\": 0, \"wheel_radius_m\": 0.36,"
     "  \"wheelbase_m\": 3.0, \"cg_to_front_m\": 1.47, \"cg_height_m\": 0.55, \"track_m\": 1.64,"
     "  \"drag_coefficient\": 0.29, \"frontal_area_m2\": 2.58, \"rolling_resistance\": 0.009,"
     "  \"wheel_inertia_kgm2\": 1.0, \"adhesion\": 0.9, \"air_density_kg_m3\": 1.2,"
     "  \"aux_power_w\": 300, \"speed_limit_kmh\": 185},"
     " \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"egmp-front\"}},"
     " \"rear\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"egmp-rear\"}},"
     " \"battery\": {\"preset\": \"egmp-72kwh-pack\"},"
     " \"options\": {\"primary_axle\": \"rear\"}}"},
    {"model3-awd", API_KIND_VEHICLE,
     "Tesla Model 3 Long Range AWD: induction motor front, PMSM rear, EPA coast-down road load",
     "{\"name\": \"model3-awd\","
     " \"vehicle\": {\"mass_kg\": 1928, \"payload_kg\": 0, \"wheel_radius_m\": 0.334,"
     "  \"wheelbase_m\": 2.875, \"cg_to_front_m\": 1.524, \"cg_height_m\": 0.46, \"track_m\": 1.58,"
     "  \"drag_coefficient\": null, \"frontal_area_m2\": null, \"rolling_resistance\": null,"
     "  \"road_load\": {\"a_n\": 156, \"b_n_per_mps\": 0.86, \"c_n_per_mps2\": 0.329},"
     "  \"wheel_inertia_kgm2\": 1.0, \"adhesion\": 0.9, \"air_density_kg_m3\": 1.2,"
     "  \"aux_power_w\": 300, \"speed_limit_kmh\": 233},"
     " \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"model3-front\"}},"
     " \"rear\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"model3-rear\"}},"
     " \"battery\": {\"preset\": \"model3-lr-pack\"},"
     " \"options\": {\"primary_axle\": \"rear\"}}"},
    {"pmsm-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m permanent-magnet drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 16000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.03, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"im-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m induction-machine drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"im\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 15000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.05, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"srm-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m switched-reluctance drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"srm\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 16000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.035, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"model3-front", API_KIND_DRIVETRAIN,
     "Tesla Model 3 AWD front drive unit: induction motor 163 N m / 137 kW, ratio 9",
     "{\"motor\": {\"technology\": \"im\", \"peak_torque_nm\": 163, \"peak_power_w\": 137000,"
     "  \"max_speed_rpm\": 18000, \"continuous_torque_nm\": 80, \"continuous_power_w\": 60000,"
     "  \"rotor_inertia_kgm2\": 0.04, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 9.0, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"model3-rear", API_KIND_DRIVETRAIN,
     "Tesla Model 3 rear drive unit: PMSM 330 N m / 194 kW, SiC inverter, ratio 9",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 330, \"peak_power_w\": 194000,"
     "  \"max_speed_rpm\": 18000, \"continuous_torque_nm\": 160, \"continuous_power_w\": 80000,"
     "  \"rotor_inertia_kgm2\": 0.04, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"sic-800v\"},"
     " \"gearbox\": {\"ratio\": 9.0, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"egmp-front", API_KIND_DRIVETRAIN,
     "E-GMP front drive unit: PMSM 255 N m / 70 kW, SiC inverter, ratio 10.65, wheel-side "
     "disconnect",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 255, \"peak_power_w\": 70000,"
     "  \"max_speed_rpm\": 15000, \"continuous_torque_nm\": 120, \"continuous_power_w\": 35000,"
     "  \"rotor_inertia_kgm2\": 0.03, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"sic-800v\"},"
     " \"gearbox\": {\"ratio\": 10.65, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": \"wheel_side\", \"inertia_kgm2\": 0.005}}"},
    {"egmp-rear", API_KIND_DRIVETRAIN,
     "E-GMP rear drive unit: PMSM 350 N m / 155 kW, SiC inverter, ratio 10.65",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 350, \"peak_power_w\": 155000,"
     "  \"max_speed_rpm\": 15000, \"continuous_torque_nm\": 170, \"continuous_power_w\": 75000,"
     "  \"rotor_inertia_kgm2\": 0.04, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"sic-800v\"},"
     " \"gearbox\": {\"ratio\": 10.65, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": \"none\", \"inertia_kgm2\": 0.005}}"},
    {"igbt-400v", API_KIND_INVERTER,
     "Two-level IGBT inverter, MODEL.md 2.2 defaults at 400 V / 450 A", "{\"model\": \"igbt\"}"},
    {"sic-800v", API_KIND_INVERTER, "Two-level SiC MOSFET inverter, characterised at 800 V / 400 A",
     "{\"model\": \"sic\"}"},
    {"quad-suv-pack", API_KIND_BATTERY, "96s4p NMC pouch cells of 50 Ah: 72.6 kWh, 346 kg of cells",
     "{\"cells_series\": 96, \"cells_parallel\": 4, \"cell_capacity_ah\": 50, \"cell_mass_kg\": "
     "0.9,"
     " \"soc_initial\": 0.9, " NMC_OCV ","
     " \"r0_ohm\": {\"soc\": [0, 0.2, 0.5, 0.8, 1], \"value\": [0.0020, 0.0014, 0.0012, 0.0012, "
     "0.0013]}}"},
    {"egmp-72kwh-pack", API_KIND_BATTERY,
     "192s2p NMC pouch cells of 52.1 Ah: 72.6 kWh nominal at 697 V, 346 kg of cells",
     "{\"cells_series\": 192, \"cells_parallel\": 2, \"cell_capacity_ah\": 52.1, \"cell_mass_kg\": "
     "0.9,"
     " \"soc_initial\": 0.9, " NMC_OCV ","
     " \"r0_ohm\": {\"soc\": [0, 0.2, 0.5, 0.8, 1], \"value\": [0.0018, 0.0013, 0.0011, 0.0011, "
     "0.0012]}}"},
    {"model3-lr-pack", API_KIND_BATTERY,
     "96s46p cylindrical 2170 NMC cells of 4.8 Ah: 80.1 kWh, 300 kg of cells",
     "{\"cells_series\": 96, \"cells_parallel\": 46, \"cell_capacity_ah\": 4.8, \"cell_mass_kg\": "
     "0.068,"
     " \"soc_initial\": 0.9, " NMC_OCV ","
     " \"r0_ohm\": {\"soc\": [0, 0.2, 0.5, 0.8, 1], \"value\": [0.032, 0.024, 0.020, 0.020, "
     "0.022]},"
     " \"max_charge_c_rate\": 1.5}"},
};

static const char *const kind_names[] = {"vehicle", "drivetrain", "inverter", "battery"};

const char *api_preset_kind_name(api_preset_kind k)
{
    return k < sizeof kind_names / sizeof kind_names[0] ? kind_names[k] : "unknown";
}

size_t api_preset_count(void)
{
    return sizeof presets / sizeof presets[0];
}

const api_preset *api_preset_at(size_t i)
{
    return i < api_preset_count() ? &presets[i] : NULL;
}

const api_preset *api_preset_find(const char *name)
{
    for (size_t i = 0; name && i < api_preset_count(); i++)
        if (strcmp(presets[i].name, name) == 0)
            return &presets[i];
    return NULL;
}

/* ---------- presets ---------- */

#define PRESET_DEPTH_MAX 8

/* Deep merge of over into base (both objects): objects merge key by key, unless the override
 * names a preset of its own, which replaces the whole object; anything else is replaced. */
static int merge_into(cJSON *base, const cJSON *over)
{
    for (const cJSON *c = over->child; c; c = c->next) {
        cJSON *b = cJSON_GetObjectItemCaseSensitive(base, c->string);
        if (b && cJSON_IsObject(b) && cJSON_IsObject(c) &&
            !cJSON_GetObjectItemCaseSensitive(c, "preset")) {
            if (merge_into(b, c))
                return -1;
            continue;
        }
        cJSON *dup = cJSON_Duplicate(c, 1);
        if (!dup)
            return -1;
        if (!(b ? api_replace(base, c->string, dup) : api_put(base, c->string, dup)))
            return -1;
    }
    return 0;
}

/* Each preset's JSON parsed once for the process (the texts are constants, and parsing one was
 * a tenth of a spec's decoding): read only once parsed; NULL where that parse ran out of
 * memory, and then parsed at each use as before. */
static cJSON *parsed[ARRAY_LEN(presets)];
static pthread_once_t parsed_once = PTHREAD_ONCE_INIT;

static void parse_presets(void)
{
    for (size_t i = 0; i < ARRAY_LEN(presets); i++)
        parsed[i] = cJSON_Parse(presets[i].json);
}

/* A new copy of preset p's parsed JSON, or of its member (NULL: the whole), or NULL (no such
 * member, or out of memory). */
static cJSON *preset_json(const api_preset *p, const char *member)
{
    pthread_once(&parsed_once, parse_presets);
    const cJSON *once = parsed[p - presets];
    if (once) {
        const cJSON *part = member ? cJSON_GetObjectItemCaseSensitive(once, member) : once;
        return part ? cJSON_Duplicate(part, true) : NULL;
    }
    cJSON *whole = cJSON_Parse(p->json);
    if (!whole || !member)
        return whole;
    cJSON *part = cJSON_DetachItemFromObjectCaseSensitive(whole, member);
    cJSON_Delete(whole);
    return part;
}

/* The JSON a preset gives for an object of kind ("spec", "vehicle", "drivetrain", "motor",
 * "inverter", "gearbox", "battery"), or NULL if that preset has no such part. New cJSON. */
static cJSON *preset_part(const api_preset *p, const char *kind)
{
    static const struct {
        const char *kind;
        api_preset_kind from;
        const char *member; /* NULL: the whole preset */
    } parts[] = {
        {"spec", API_KIND_VEHICLE, NULL},
        {"vehicle", API_KIND_VEHICLE, "vehicle"},
        {"battery", API_KIND_VEHICLE, "battery"},
        {"battery", API_KIND_BATTERY, NULL},
        {"drivetrain", API_KIND_DRIVETRAIN, NULL},
        {"motor", API_KIND_DRIVETRAIN, "motor"},
        {"gearbox", API_KIND_DRIVETRAIN, "gearbox"},
        {"inverter", API_KIND_DRIVETRAIN, "inverter"},
        {"inverter", API_KIND_INVERTER, NULL},
    };
    for (size_t i = 0; i < ARRAY_LEN(parts); i++) {
        if (strcmp(parts[i].kind, kind) || parts[i].from != p->kind)
            continue;
        return preset_json(p, parts[i].member);
    }
    return NULL;
}

static int unknown_preset(const char *kind, const cJSON *name, const char *path, api_error *err)
{
    char list[400] = "", ppath[256], v[64];
    for (size_t i = 0; i < api_preset_count(); i++) {
        const api_preset *p = api_preset_at(i);
        cJSON *part = preset_part(p, kind);
        if (part)
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? ", " : "",
                     p->name);
        cJSON_Delete(part);
    }
    api_path_join(ppath, sizeof ppath, path, "preset");
    return api_fail(err, API_E_UNKNOWN_PRESET, ppath,
                    "%s: %s is not a %s preset; expected one "
                    "of: %s",
                    ppath, api_value_repr(name, v, sizeof v), kind, list);
}

/* Replace {"preset": NAME, ...overrides} in place by the preset merged with the overrides,
 * until no preset key is left at this level. */
static int expand_here(cJSON *obj, const char *kind, const char *path, api_error *err)
{
    for (int depth = 0; cJSON_IsObject(obj); depth++) {
        cJSON *name = cJSON_GetObjectItemCaseSensitive(obj, "preset");
        if (!name)
            return 0;
        const api_preset *p = cJSON_IsString(name) ? api_preset_find(name->valuestring) : NULL;
        cJSON *base = p ? preset_part(p, kind) : NULL;
        if (!base)
            return unknown_preset(kind, name, path, err);
        if (depth >= PRESET_DEPTH_MAX) {
            cJSON_Delete(base);
            return api_fail(err, API_E_PRESET_LOOP, path, "%s: presets nest deeper than %d", path,
                            PRESET_DEPTH_MAX);
        }
        cJSON_DeleteItemFromObjectCaseSensitive(obj, "preset");
        if (merge_into(base, obj)) {
            cJSON_Delete(base);
            return api_fail(err, API_E_OUT_OF_MEMORY, path, "out of memory");
        }
        /* Move the merged members into obj. */
        while (obj->child)
            cJSON_Delete(cJSON_DetachItemViaPointer(obj, obj->child));
        while (base->child) {
            cJSON *c = cJSON_DetachItemViaPointer(base, base->child);
            api_put(obj, c->string, c);
        }
        cJSON_Delete(base);
    }
    return 0;
}

/* Expand presets in obj (of kind) and in the members that may hold presets of their own. */
int api_preset_expand(cJSON *obj, const char *kind, const char *path, api_error *err)
{
    static const struct {
        const char *parent, *member, *kind;
    } nested[] = {
        {"spec", "vehicle", "vehicle"},
        {"spec", "front", "axle"},
        {"spec", "rear", "axle"},
        {"spec", "battery", "battery"},
        {"axle", "drivetrain", "drivetrain"},
        {"drivetrain", "motor", "motor"},
        {"drivetrain", "inverter", "inverter"},
        {"drivetrain", "gearbox", "gearbox"},
    };
    if (strcmp(kind, "axle") != 0 && expand_here(obj, kind, path, err))
        return -1;
    if (!cJSON_IsObject(obj))
        return 0;
    if (strcmp(kind, "spec") == 0 && !cJSON_GetObjectItemCaseSensitive(obj, "rear")) {
        const cJSON *front = cJSON_GetObjectItemCaseSensitive(obj, "front");
        if (front)
            api_put(obj, "rear", cJSON_Duplicate(front, 1));
    }
    for (size_t i = 0; i < ARRAY_LEN(nested); i++) {
        if (strcmp(nested[i].parent, kind) != 0)
            continue;
        cJSON *m = cJSON_GetObjectItemCaseSensitive(obj, nested[i].member);
        char mpath[256];
        if (m && api_preset_expand(m, nested[i].kind,
                                   api_path_join(mpath, sizeof mpath, path, nested[i].member), err))
            return -1;
    }
    return 0;
}

/* Normalise a preset of any kind through the decoder of its kind. */
cJSON *api_preset_get(const char *name, api_error *err)
{
    const api_preset *p = api_preset_find(name);
    if (!p) {
        api_fail(err, API_E_NOT_FOUND, "", "unknown preset \"%s\"; evtorque presets lists them",
                 name);
        return NULL;
    }
    static const api_odesc *const descs[] = {&api_spec_desc, &api_drivetrain_desc,
                                             &api_inverter_desc, &api_battery_desc};
    static const char *const kinds[] = {"spec", "drivetrain", "inverter", "battery"};
    cJSON *doc = preset_json(p, NULL), *norm = NULL;
    union {
        api_spec spec;
        api_drivetrain dt;
        api_inverter inv;
        api_battery bat;
    } *dst = calloc(1, sizeof *dst);
    int rc = doc && dst ? api_preset_expand(doc, kinds[p->kind], "", err) : -1;
    if (rc == 0)
        rc = api_decode_object(doc, descs[p->kind], dst, "", &norm, err);
    if (dst && p->kind == API_KIND_VEHICLE)
        api_spec_free(&dst->spec);
    else if (dst && p->kind == API_KIND_DRIVETRAIN)
        api_losses_free(&dst->dt.motor.losses);
    free(dst);
    cJSON_Delete(doc);
    return rc == 0 ? norm : NULL;
}

cJSON *api_preset_list(void)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < api_preset_count(); i++) {
        const api_preset *p = api_preset_at(i);
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", p->name);
        cJSON_AddStringToObject(o, "kind", api_preset_kind_name(p->kind));
        cJSON_AddStringToObject(o, "description", p->description);
        api_push(a, o);
    }
    return a;
}
