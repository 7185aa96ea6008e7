/*
 * api_sim.h - `evtorque simulate` / POST /api/v1/simulate: a spec's cycle driven with each
 * strategy; per strategy the battery energy, consumption, regen, the loss breakdown, wall
 * energy, range, the energy-balance residual and trace_miss_s; savings against ED and SA.
 * Thread-safety: reentrant (one call builds and frees its own models).
 */
#ifndef API_SIM_H
#define API_SIM_H

#include "api_cache.h"
#include "api_error.h"
#include "api_map.h"
#include "api_spec.h"
#include "sim.h"

#include <cjson/cJSON.h>

/* Ownership: returns a new cJSON, or NULL with err set. */
cJSON *api_simulate_run(const api_spec *s, api_error *err);

/* The same with drivetrain models and maps built beforehand for the spec's key (a cache's,
 * shared read-only by any number of threads); m->map may be NULL if no strategy needs it. */
cJSON *api_simulate_with(const api_spec *s, const api_models *m, api_error *err);

/* The most specs stepped together in one group (below). */
#define API_SIM_GROUP_MAX SIM_STRATEGIES_MAX

/* The answers of n specs (s[i] NULL: none, out[i] NULL) with their models: in groups of
 * consecutive specs whose strategies number at most SIM_STRATEGIES_MAX in all, those that can be
 * stepped together are (sim_run_group: their steps overlap in the processor, and cars with the
 * same drivetrains share each step's drivetrain rows); a spec that cannot (traces, the forward
 * model, another cycle than the group's first, a setup that fails), a group of fewer than two,
 * and any answer whose building ran out of memory are run alone (api_simulate_with: out[i], or
 * NULL with err[i]). The same answers either way. */
void api_simulate_some(const api_spec *const *s, const api_models *const *m, size_t n, cJSON **out,
                       api_error *err);

/* api_simulate_some with each answer handed over as soon as it is built, so that one answer's
 * tree is alive at a time: take(ctx, i, answer) once for every i with s[i] (answer owned by the
 * taker; NULL with err[i] set), in no set order. */
typedef void (*api_answer_take)(void *ctx, size_t i, cJSON *answer);
void api_simulate_each(const api_spec *const *s, const api_models *const *m, size_t n,
                       api_error *err, api_answer_take take, void *ctx);

/* The core results of every strategy of the spec, without traces: out[k] for each k in
 * s->strategies, and the battery's usable energy (J). The models and maps come from cache when
 * one is given (the spec must then be decoded, its normalised form its own: the key is made
 * from it), else are built for this run. 0, or -1 with err. */
int api_simulate_core(const api_spec *s, api_cache *cache, sim_result out[ALLOC_STRATEGY_COUNT],
                      double *usable_j, api_error *err);

/* {"STRATEGY": {"vs_ED", "vs_SA"}} for the spec's strategies from res[k].terminal_j (vs_ED
 * only when ED was run, vs_SA likewise). Ownership: a new cJSON. */
cJSON *api_savings_json(const api_spec *s, const sim_result res[ALLOC_STRATEGY_COUNT]);

/* Range of a result (m) with usable_j of the battery; NaN when the cycle draws no energy. */
double api_range_m(const sim_result *r, double usable_j);

/* The per-strategy summary of a result as CSV rows (header first). Ownership: malloc'd. */
char *api_simulate_csv(const cJSON *result);

#endif
