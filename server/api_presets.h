/*
 * api_presets.h - built-in presets (vehicles, drivetrains, inverters, batteries) as JSON text.
 * A motor or gearbox preset is the motor or gearbox of the drivetrain preset of that name.
 * Thread-safety: immutable data; reentrant.
 */
#ifndef API_PRESETS_H
#define API_PRESETS_H

#include <stddef.h>

typedef enum api_preset_kind {
    API_KIND_VEHICLE,    /* a whole spec */
    API_KIND_DRIVETRAIN, /* motor + inverter + gearbox */
    API_KIND_INVERTER,
    API_KIND_BATTERY
} api_preset_kind;

typedef struct api_preset {
    const char *name;
    api_preset_kind kind;
    const char *description;
    const char *json;
} api_preset;

size_t api_preset_count(void);
const api_preset *api_preset_at(size_t i);
/* The preset called name, or NULL. */
const api_preset *api_preset_find(const char *name);
const char *api_preset_kind_name(api_preset_kind k);

#endif
