/*
 * api_sim.h - `evtorque simulate` / POST /api/v1/simulate: a spec's cycle driven with each
 * strategy; per strategy the battery energy, consumption, regen, the loss breakdown, wall
 * energy, range, the energy-balance residual and trace_miss_s; savings against ED and SA.
 * Thread-safety: reentrant (one call builds and frees its own models).
 */
#ifndef API_SIM_H
#define API_SIM_H

#include <cjson/cJSON.h>

#include "api_error.h"
#include "api_spec.h"

#include "api_map.h"

/* Ownership: returns a new cJSON, or NULL with err set. */
cJSON *api_simulate_run(const api_spec *s, api_error *err);

/* The same with drivetrain models and maps built beforehand (a cache's, shared read-only by
 * any number of threads); map may be NULL if no strategy needs it. */
cJSON *api_simulate_with(const api_spec *s, const api_alloc *models, const alloc_map *map,
                         api_error *err);

/* The per-strategy summary of a result as CSV rows (header first). Ownership: malloc'd. */
char *api_simulate_csv(const cJSON *result);

#endif
