/*
 * api_perf.h - `evtorque perf` / POST /api/v1/performance: the performance figures of a spec
 * as JSON in edge units (km/h, s, m, %), each with what limited it.
 * Thread-safety: reentrant.
 */
#ifndef API_PERF_H
#define API_PERF_H

#include "api_error.h"
#include "api_spec.h"

#include <cjson/cJSON.h>

/* Ownership: returns a new cJSON (the caller deletes it), or NULL with err set. */
cJSON *api_perf_run(const api_spec *s, api_error *err);

#endif
