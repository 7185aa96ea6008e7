/*
 * api_powertrain.h - the spec's `powertrain` shorthand: a car from public test data (drive
 * layout, motor count, total rated power) expanded into complete drivetrains and geometry by
 * the rules of docs/spec.md.
 * Thread-safety: reentrant.
 */
#ifndef API_POWERTRAIN_H
#define API_POWERTRAIN_H

#include "api_error.h"

#include <cjson/cJSON.h>
#include <stdbool.h>

/* If work (the spec with presets resolved) has "powertrain", replace it by "front" and "rear"
 * and fill the vehicle's missing geometry. user_axles: the document as the user wrote it gives
 * front or rear, a conflict with powertrain. 0, or -1 with err naming the field. */
int api_powertrain_expand(cJSON *work, bool user_axles, api_error *err);

#endif
