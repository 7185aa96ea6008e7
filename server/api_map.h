/*
 * api_map.h - `evtorque map` / POST /api/v1/maps: the switching torque tau_sw(V) and the I-CA
 * maps r*(V, tau_side) for traction and braking, with the side loss under ED, SA and the
 * optimum at every grid point; and the building blocks the simulation shares (the allocation
 * vehicle of a spec, the map's content key).
 * Thread-safety: reentrant.
 */
#ifndef API_MAP_H
#define API_MAP_H

#include "alloc.h"
#include "api_error.h"
#include "api_spec.h"

#include <cjson/cJSON.h>

#define API_MAP_N_SPEED  41
#define API_MAP_N_TORQUE 41

/* Where a spec's drivetrain models come from: built for it (get NULL), or lent by a cache that
 * keeps them by their key (api_dt_key) and takes them back with put. */
typedef struct api_dt_source {
    dt_model *(*get)(void *ctx, const api_spec *s, int axle, api_error *err);
    void (*put)(void *ctx, dt_model *d);
    void *ctx;
} api_dt_source;

/* The drivetrains of a spec as an allocation problem. Owns its dt models, or holds them from
 * src. */
typedef struct api_alloc {
    dt_model *dt[2]; /* front, rear (NULL: none); the same model when same */
    bool same;       /* front and rear drivetrains are identical */
    alloc_vehicle vehicle;
    api_dt_source src;
} api_alloc;

/* The models of a spec built once for many (a cache entry): the allocation models, the map and
 * the key they were built for (api_map_key). */
typedef struct api_models {
    api_alloc alloc; /* drivetrain models and the allocation vehicle */
    alloc_map *map;  /* NULL until a strategy needed it */
    char key[65];
} api_models;

/* Build the drivetrain models and the allocation vehicle of a spec (the primary axle resolved
 * when the spec says auto). 0, or -1 with err. */
int api_alloc_init(const api_spec *s, api_alloc *out, api_error *err);
/* The same with the drivetrain models from src (src->get NULL: built here). */
int api_alloc_init_from(const api_spec *s, const api_dt_source *src, api_alloc *out,
                        api_error *err);

/* The content key of one axle's drivetrain model (axle 0 front, 1 rear): the SHA-256, as 64 hex
 * digits, of the canonical JSON of what the model is built from (the normalised drivetrain, the
 * wheel radius, the battery's nominal voltage for a drivetrain without its own DC link, the
 * model version). */
void api_dt_key(const api_spec *s, int axle, char key_out[65]);

/* The spec's per-request allocation options (ratio bounds, braking rule, regeneration fade,
 * stability levers) into av; what the map depends on of them is in its key. */
void api_alloc_options(const api_spec *s, alloc_vehicle *av);

/* The normalised spec with options.primary_axle resolved ("auto" becomes the axle it chose),
 * so that the echo simulates the same car again: a raw node of its text (printed as it is by
 * api_json_print). Ownership: a new cJSON. */
cJSON *api_spec_resolved(const api_spec *s, alloc_axle_id primary);

/* "front" or "rear". */
const char *api_axle_name(alloc_axle_id a);
void api_alloc_cleanup(api_alloc *a); /* accepts a zeroed or cleaned-up struct */

/* Content key of the maps: SHA-256 (hex) over the canonical JSON of everything that
 * determines them (normalised axles, wheel radius, battery voltage, allocation options,
 * grid, model version). Writes 65 bytes. */
void api_map_key(const api_spec *s, char key_out[65]);

/* Ownership: returns a new cJSON, or NULL with err set. */
cJSON *api_map_run(const api_spec *s, api_error *err);

/* The map JSON from models and a map built beforehand. Ownership: a new cJSON. */
cJSON *api_map_json(const api_spec *s, const api_alloc *models, const alloc_map *m);

#endif
