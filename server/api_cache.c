/*
 * api_cache.c - the in-memory model cache (api_cache.h): a list in use order (most recent
 * first), each entry with a reference count and a building flag the waiters sleep on.
 * Thread-safety: one mutex guards the list, every entry's state and the counters; building
 * happens outside it, marked by the entry's flag.
 */
#include "api_cache.h"

#include "api_model.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* A drivetrain model shared by the entries whose axles have the same key (api_dt_key): a car
 * that changes one drivetrain keeps the other's model. */
typedef struct dt_entry {
    char key[65];
    dt_model *dt; /* NULL while building */
    size_t bytes; /* dt_model_bytes(dt) */
    int refs;     /* entries holding it */
    bool building;
    struct dt_entry *next;
} dt_entry;

typedef struct entry {
    api_models m;
    int refs;      /* holders */
    bool building; /* a thread is building models or maps for it */
    bool built;    /* models ready (the map may still be missing) */
    struct entry *next;
} entry;

struct api_cache {
    pthread_mutex_t lock; /* guards every field below and every entry */
    pthread_cond_t done;  /* a build finished */
    entry *head;          /* most recently used first */
    dt_entry *dts;        /* drivetrain models, most recently used first */
    size_t n, capacity;
    size_t bytes, max_bytes; /* of the drivetrain models held; 0: no bound */
    long hits, misses, store_hits;
    api_cache_store store; /* load NULL: none */
};

api_cache *api_cache_create_stored(size_t capacity, const api_cache_store *store)
{
    api_cache *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    pthread_mutex_init(&c->lock, NULL);
    pthread_cond_init(&c->done, NULL);
    c->capacity = capacity ? capacity : 1;
    if (store)
        c->store = *store;
    return c;
}

api_cache *api_cache_create(size_t capacity)
{
    return api_cache_create_stored(capacity, NULL);
}

/* Drivetrain models no entry holds that are kept for the next spec (each up to about 1 MB of
 * tables; the entries' own keep theirs alive). */
#define DT_UNUSED_MAX 4

static void dt_entry_free(api_cache *c, dt_entry *d)
{
    c->bytes -= d->bytes;
    dt_model_free(d->dt);
    free(d);
}

/* Free unused drivetrain models beyond DT_UNUSED_MAX, oldest first (called locked). */
static void evict_dts(api_cache *c)
{
    size_t k = 0;
    for (dt_entry **p = &c->dts; *p;) {
        dt_entry *d = *p;
        if (d->refs == 0 && !d->building && k++ >= DT_UNUSED_MAX) {
            *p = d->next;
            dt_entry_free(c, d);
        } else {
            p = &d->next;
        }
    }
}

/* The oldest unused drivetrain model freed; false when every one is held (called locked). */
static bool evict_oldest_dt(api_cache *c)
{
    dt_entry **victim = NULL;
    for (dt_entry **p = &c->dts; *p; p = &(*p)->next)
        if ((*p)->refs == 0 && !(*p)->building)
            victim = p;
    if (!victim)
        return false;
    dt_entry *d = *victim;
    *victim = d->next;
    dt_entry_free(c, d);
    return true;
}

/* api_dt_source.get: the model of the spec's axle from the cache, built once for all who ask at
 * the same time (called unlocked, from an entry's build). */
static dt_model *dt_get(void *ctx, const api_spec *s, int axle, api_error *err)
{
    api_cache *c = ctx;
    char key[65];
    api_dt_key(s, axle, key);
    pthread_mutex_lock(&c->lock);
    dt_entry *d = NULL;
    for (dt_entry **p = &c->dts; *p; p = &(*p)->next)
        if (strcmp((*p)->key, key) == 0) { /* to the front */
            d = *p;
            *p = d->next;
            d->next = c->dts;
            c->dts = d;
            break;
        }
    if (!d) {
        d = calloc(1, sizeof *d);
        if (!d) {
            pthread_mutex_unlock(&c->lock);
            api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory for a drivetrain cache entry");
            return NULL;
        }
        memcpy(d->key, key, sizeof d->key);
        d->next = c->dts;
        c->dts = d;
    }
    d->refs++;
    while (d->building)
        pthread_cond_wait(&c->done, &c->lock);
    if (!d->dt) {
        d->building = true;
        pthread_mutex_unlock(&c->lock);
        static const char *const paths[2] = {"/front", "/rear"};
        dt_model *built = api_dt_create(s, axle ? &s->rear : &s->front, paths[axle], err);
        pthread_mutex_lock(&c->lock);
        d->dt = built;
        d->bytes = dt_model_bytes(built);
        c->bytes += d->bytes;
        d->building = false;
        pthread_cond_broadcast(&c->done);
    }
    dt_model *out = d->dt;
    if (!out) /* the build failed: nothing to hold; the entry goes with the next eviction */
        d->refs--;
    pthread_mutex_unlock(&c->lock);
    return out;
}

/* An entry lets go of a model (called locked). */
static void dt_put_locked(api_cache *c, const dt_model *m)
{
    for (dt_entry *d = c->dts; d; d = d->next)
        if (d->dt == m) {
            d->refs--;
            return;
        }
}

/* api_dt_source.put: a build that failed after taking a model gives it back (unlocked). */
static void dt_put(void *ctx, dt_model *m)
{
    api_cache *c = ctx;
    pthread_mutex_lock(&c->lock);
    dt_put_locked(c, m);
    pthread_mutex_unlock(&c->lock);
}

/* An entry and what it holds (called locked, or while the cache is freed). */
static void entry_free(api_cache *c, entry *e)
{
    alloc_map_free(e->m.map);
    const api_alloc *a = &e->m.alloc;
    for (int k = 0; k < 2; k++)
        if (a->dt[k] && !(k == 1 && a->same))
            dt_put_locked(c, a->dt[k]);
    free(e);
}

void api_cache_free(api_cache *c)
{
    if (!c)
        return;
    for (entry *e = c->head, *next; e; e = next) {
        next = e->next;
        entry_free(c, e);
    }
    for (dt_entry *d = c->dts, *next; d; d = next) {
        next = d->next;
        dt_entry_free(c, d);
    }
    pthread_cond_destroy(&c->done);
    pthread_mutex_destroy(&c->lock);
    free(c);
}

/* The least recently used entry no one holds dropped; false when every one is held (called
 * locked). */
static bool evict_oldest_entry(api_cache *c)
{
    entry **victim = NULL;
    for (entry **p = &c->head; *p; p = &(*p)->next)
        if ((*p)->refs == 0 && !(*p)->building)
            victim = p;
    if (!victim)
        return false;
    entry *e = *victim;
    *victim = e->next;
    c->n--;
    entry_free(c, e);
    return true;
}

/* Drop unused entries from the tail while the list is over capacity, then unused drivetrain
 * models (oldest first) and unused entries while their models are over max_bytes (called
 * locked). */
static void evict(api_cache *c)
{
    entry **p = &c->head;
    for (size_t k = 0; *p; k++) {
        entry *e = *p;
        if (k >= c->capacity && e->refs == 0 && !e->building) {
            *p = e->next;
            c->n--;
            entry_free(c, e);
        } else {
            p = &e->next;
        }
    }
    while (c->max_bytes && c->bytes > c->max_bytes && (evict_oldest_dt(c) || evict_oldest_entry(c)))
        ;
    evict_dts(c);
}

void api_cache_set_max_bytes(api_cache *c, size_t max_bytes)
{
    pthread_mutex_lock(&c->lock);
    c->max_bytes = max_bytes;
    evict(c);
    pthread_mutex_unlock(&c->lock);
}

/* The entry of key, moved to the front, or a new one; NULL when out of memory (locked). */
static entry *find_or_add(api_cache *c, const char *key)
{
    for (entry **p = &c->head; *p; p = &(*p)->next)
        if (strcmp((*p)->m.key, key) == 0) {
            entry *e = *p;
            *p = e->next;
            e->next = c->head;
            c->head = e;
            return e;
        }
    entry *e = calloc(1, sizeof *e);
    if (!e)
        return NULL;
    memcpy(e->m.key, key, sizeof e->m.key);
    e->next = c->head;
    c->head = e;
    c->n++;
    return e;
}

/* Build what the entry lacks, outside the lock: the maps from the store when it has them
 * (*from_store), else built and given to it. 0, or -1 with err. */
static int build(api_cache *c, entry *e, const api_spec *s, bool need_map, bool *from_store,
                 api_error *err)
{
    *from_store = false;
    const api_dt_source src = {dt_get, dt_put, c};
    if (!e->built && api_alloc_init_from(s, &src, &e->m.alloc, err))
        return -1;
    e->built = true;
    if (need_map && !e->m.map && c->store.load) {
        e->m.map = c->store.load(c->store.ctx, e->m.key);
        *from_store = e->m.map != NULL;
    }
    if (need_map && !e->m.map) {
        ev_err ce;
        e->m.map = alloc_map_create(&e->m.alloc.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, &ce);
        if (!e->m.map)
            return api_fail_core(err, "", &ce);
        if (c->store.save)
            c->store.save(c->store.ctx, e->m.key, e->m.map);
    }
    return 0;
}

int api_cache_get(api_cache *c, const api_spec *s, bool need_map, api_models *out, bool *hit,
                  api_error *err)
{
    char key[65];
    api_map_key(s, key);
    pthread_mutex_lock(&c->lock);
    entry *e = find_or_add(c, key);
    if (!e) {
        pthread_mutex_unlock(&c->lock);
        return api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory for a model cache entry");
    }
    e->refs++;
    while (e->building)
        pthread_cond_wait(&c->done, &c->lock);
    const bool ready = e->built && (!need_map || e->m.map);
    if (hit)
        *hit = ready;
    ready ? c->hits++ : c->misses++;
    int rc = 0;
    if (!ready) {
        e->building = true;
        pthread_mutex_unlock(&c->lock);
        bool from_store = false;
        rc = build(c, e, s, need_map, &from_store, err);
        pthread_mutex_lock(&c->lock);
        e->building = false;
        pthread_cond_broadcast(&c->done);
        if (from_store) { /* the maps came from the store: a hit of another kind */
            c->misses--;
            c->hits++;
            c->store_hits++;
            if (hit)
                *hit = true;
        }
    }
    if (rc) {
        e->refs--;
        pthread_mutex_unlock(&c->lock);
        return -1;
    }
    *out = e->m;
    evict(c);
    pthread_mutex_unlock(&c->lock);
    return 0;
}

void api_cache_release(api_cache *c, const api_models *m)
{
    if (!m)
        return;
    pthread_mutex_lock(&c->lock);
    for (entry *e = c->head; e; e = e->next)
        if (strcmp(e->m.key, m->key) == 0) {
            e->refs--;
            break;
        }
    evict(c);
    pthread_mutex_unlock(&c->lock);
}

void api_cache_counts(api_cache *c, long *hits, long *misses, size_t *entries, long *store_hits,
                      size_t *bytes)
{
    pthread_mutex_lock(&c->lock);
    if (store_hits)
        *store_hits = c->store_hits;
    *hits = c->hits;
    *misses = c->misses;
    *entries = c->n;
    if (bytes)
        *bytes = c->bytes;
    pthread_mutex_unlock(&c->lock);
}
