/*
 * srv_cache.h - the daemon's model cache: the process's api_cache (per map key, api_map_key:
 * SHA-256 over everything the drivetrain and map builders read; the built drivetrain models
 * and, when a strategy needs them, the allocation maps; an in-memory LRU, single flight) with
 * SQLite behind it as its store, where maps are kept as BLOBs with a SHA-256 of their bytes
 * (verified on read; a bad row is recomputed, never served).
 * Thread-safety: every function may be called from any thread.
 */
#ifndef SRV_CACHE_H
#define SRV_CACHE_H

#include "api_cache.h"
#include "api_map.h"
#include "api_spec.h"

#include <stdbool.h>

typedef struct srv_cache srv_cache;

/* Open with a database path (NULL or "" for memory only) and an LRU capacity. A database
 * that cannot be opened or written leaves the cache working in memory (degraded, reported by
 * srv_cache_persistent()). Ownership: free with srv_cache_close(). */
srv_cache *srv_cache_open(const char *db_path, int capacity, char *why, size_t why_cap);
void srv_cache_close(srv_cache *c); /* accepts NULL */
bool srv_cache_persistent(const srv_cache *c);
/* Whether the last map store succeeded (false without a database); the count of refused
 * stores since start and the latest failure's text ("" if the last store worked). A refused
 * store (full disk, read-only file, I/O error) leaves the map served from memory. */
bool srv_cache_writable(srv_cache *c, long *write_errors, char *why, size_t why_cap);
/* What PRAGMA quick_check found, at start and after an I/O or corruption error: "ok";
 * "rebuilt" (the database failed at start, was moved aside to PATH.corrupt-TIME, a new one
 * started and the jobs copied over as far as they read); "corrupt" (failed after an error
 * while running: no longer used for maps until the next start). What happened in note. */
const char *srv_cache_integrity(srv_cache *c, char *note, size_t note_cap);

/* The models of a spec, built or found, the maps too when need_map; *hit tells whether nothing
 * had to be built (memory, or the maps from the database). Release with srv_cache_release().
 * 0, or -1 with err. */
int srv_cache_get(srv_cache *c, const api_spec *s, bool need_map, api_models *out, bool *hit,
                  api_error *err);
void srv_cache_release(srv_cache *c, const api_models *m);

/* Counters for /metrics. */
/* Lookups so far: hits (of them db_hits, may be NULL: the map read from SQLite, the models
 * rebuilt), misses (everything built), and the entries held in memory. */
void srv_cache_counts(srv_cache *c, long *hits, long *misses, long *entries, long *db_hits,
                      size_t *model_bytes);

/* The daemon's SQLite handle for jobs (shares the cache's connection and its lock), or NULL. */
struct sqlite3;
struct sqlite3 *srv_cache_db(srv_cache *c);
void srv_cache_db_lock(srv_cache *c);
void srv_cache_db_unlock(srv_cache *c);

#endif
