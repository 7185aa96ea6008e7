/*
 * api_cycle_catalog.c - JSON views of driving cycles in edge units (km, km/h, %).
 * Thread-safety: reentrant.
 */
#include "api_cycle_catalog.h"

#include <pthread.h>
#include <stdio.h>
#include <string.h>

/* The built-in cycles' statistics, worked out once for the process (every simulation's result
 * reports its cycle's). */
#define BUILTIN_MAX 32
static cyc_stats builtin_stats[BUILTIN_MAX];
static pthread_once_t builtin_once = PTHREAD_ONCE_INIT;

static void builtin_stats_init(void)
{
    for (size_t i = 0; i < cyc_builtin_count() && i < BUILTIN_MAX; i++)
        cyc_stats_eval(cyc_builtin_at(i), &builtin_stats[i]);
}

/* c's statistics: a built-in cycle's samples (the same arrays, not resampled) from the table. */
static void stats_of(const cyc_trace *c, cyc_stats *out)
{
    pthread_once(&builtin_once, builtin_stats_init);
    for (size_t i = 0; i < cyc_builtin_count() && i < BUILTIN_MAX; i++) {
        const cyc_trace *b = cyc_builtin_at(i);
        if (c->n == b->n && c->time_s == b->time_s && c->speed_m_s == b->speed_m_s &&
            c->grade_rad == b->grade_rad) {
            *out = builtin_stats[i];
            return;
        }
    }
    cyc_stats_eval(c, out);
}

cJSON *api_cycle_json(const cyc_trace *c, bool arrays)
{
    cyc_stats st;
    stats_of(c, &st);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", c->name);
    cJSON_AddStringToObject(o, "title", c->title ? c->title : "");
    cJSON_AddNumberToObject(o, "samples", (double)c->n);
    cJSON_AddNumberToObject(o, "duration_s", st.duration_s);
    cJSON_AddNumberToObject(o, "distance_km", st.distance_m / 1000.0);
    cJSON_AddNumberToObject(o, "max_speed_kmh", ev_m_s_to_kmh(st.max_speed_m_s));
    cJSON_AddNumberToObject(o, "mean_speed_kmh", ev_m_s_to_kmh(st.mean_speed_m_s));
    cJSON_AddNumberToObject(o, "idle_s", st.idle_s);
    cJSON_AddNumberToObject(o, "max_accel_m_s2", st.max_accel_m_s2);
    cJSON_AddNumberToObject(o, "max_decel_m_s2", st.max_decel_m_s2);
    if (!arrays)
        return o;
    cJSON *t = cJSON_AddArrayToObject(o, "time_s"), *v = cJSON_AddArrayToObject(o, "speed_kmh");
    cJSON *g = c->grade_rad ? cJSON_AddArrayToObject(o, "grade_pct") : NULL;
    for (size_t k = 0; k < c->n; k++) {
        api_push(t, cJSON_CreateNumber(c->time_s[k]));
        api_push(v, cJSON_CreateNumber(ev_m_s_to_kmh(c->speed_m_s[k])));
        if (g)
            api_push(g, cJSON_CreateNumber(ev_grade_rad_to_pct(c->grade_rad[k])));
    }
    return o;
}

cJSON *api_cycle_list(void)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < cyc_builtin_count(); i++)
        api_push(a, api_cycle_json(cyc_builtin_at(i), false));
    return a;
}

cJSON *api_cycle_get(const char *name, api_error *err)
{
    const cyc_trace *c = cyc_builtin_find(name);
    if (c)
        return api_cycle_json(c, true);
    char list[400] = "";
    for (size_t i = 0; i < cyc_builtin_count(); i++)
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "",
                 cyc_builtin_at(i)->name);
    api_fail(err, API_E_NOT_FOUND, "", "unknown cycle \"%s\"; built-in cycles: %s", name, list);
    return NULL;
}
