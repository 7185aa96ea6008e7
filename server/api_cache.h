/*
 * api_cache.h - a process's cache of built models: per model key (api_map_key, the SHA-256 of
 * the canonical inputs the drivetrain and map builders read), the drivetrain models and, built
 * on first need, the allocation maps. A bounded LRU in memory; concurrent requests for the same
 * missing entry build it once, the others wait. Specs that differ only in what the builders do
 * not read (mass, road load, battery size, cycle, the per-request options) share an entry: the
 * simulation applies those from each spec (api_simulate_with). The one cache of the process for
 * the CLI batch, sweeps, sizing, jobs and the daemon alike; the daemon puts SQLite behind it
 * (a store: maps are looked up there before they are built, and kept there once built).
 * Thread-safety: every function may be called from any thread.
 */
#ifndef API_CACHE_H
#define API_CACHE_H

#include "api_map.h"
#include "api_spec.h"

#include <stdbool.h>
#include <stddef.h>

typedef struct api_cache api_cache;

/* Where built maps are kept beyond the process (the daemon's SQLite): load answers a stored map
 * for a key or NULL (a missing or bad row: the map is built), save keeps one (failures are the
 * store's to count). Called outside the cache's lock, from any thread. */
typedef struct api_cache_store {
    alloc_map *(*load)(void *ctx, const char *key);
    void (*save)(void *ctx, const char *key, const alloc_map *map);
    void *ctx;
} api_cache_store;

/* A cache of at most capacity entries not in use (entries in use are kept until released),
 * with a store behind it (may be NULL). Ownership: free with api_cache_free(); NULL when out
 * of memory. */
api_cache *api_cache_create(size_t capacity);
api_cache *api_cache_create_stored(size_t capacity, const api_cache_store *store);
void api_cache_free(api_cache *c); /* accepts NULL; every entry must have been released */

/* The models of a spec, found or built; the maps too when need_map. *out is a copy of the
 * entry taken under the lock (its models are immutable and shared; the entry is held until
 * released). *hit (may be NULL) says whether nothing had to be built. 0, or -1 with err. */
int api_cache_get(api_cache *c, const api_spec *s, bool need_map, api_models *out, bool *hit,
                  api_error *err);
/* Let go of what api_cache_get gave. */
void api_cache_release(api_cache *c, const api_models *m);

/* Hits (of them store_hits, may be NULL: the map read from the store, the models rebuilt),
 * misses (built), entries held and the bytes of their drivetrain models (may be NULL), for
 * reports. */
void api_cache_counts(api_cache *c, long *hits, long *misses, size_t *entries, long *store_hits,
                      size_t *bytes);

/* Bound the drivetrain models the cache keeps to max_bytes (dt_model_bytes; 0: no bound, as
 * created): beyond it, unused models and entries go, oldest first; models in use stay. */
void api_cache_set_max_bytes(api_cache *c, size_t max_bytes);

#endif
