/*
 * test_cache.c - the process's model cache (api_cache.h): specs that differ only in what the
 * builders do not read share one entry, other drivetrains get their own, a map is built on
 * first need, eight threads asking for the same cold entry build it once, and the results
 * equal a simulation that built its own models; a store behind it (the daemon's SQLite) is
 * given each built map once and serves it after a restart.
 */
#include "api_cache.h"
#include "api_model.h"
#include "api_sim.h"
#include "check.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int parse(const char *text, api_spec *s)
{
    api_error err;
    return api_spec_parse(text, strlen(text), s, &err);
}

typedef struct worker_arg {
    api_cache *c;
    const api_spec *s;
    int rc;
} worker_arg;

static void *worker(void *p)
{
    worker_arg *a = p;
    api_models m;
    api_error err;
    a->rc = api_cache_get(a->c, a->s, true, &m, NULL, &err);
    if (a->rc == 0)
        api_cache_release(a->c, &m);
    return NULL;
}

/* A store that keeps one map in serialized form, as the daemon's SQLite does. */
typedef struct test_store {
    void *bytes;
    size_t n;
    char key[65];
    int loads, saves;
} test_store;

static alloc_map *store_load(void *ctx, const char *key)
{
    test_store *t = ctx;
    t->loads++;
    return t->bytes && !strcmp(key, t->key) ? alloc_map_deserialize(t->bytes, t->n, NULL) : NULL;
}

static void store_save(void *ctx, const char *key, const alloc_map *map)
{
    test_store *t = ctx;
    t->saves++;
    free(t->bytes);
    t->n = alloc_map_serialize(map, NULL, 0);
    t->bytes = malloc(t->n);
    alloc_map_serialize(map, t->bytes, t->n);
    snprintf(t->key, sizeof t->key, "%s", key);
}

/* With a store behind it: a built map is given to the store once; a new cache (a restart)
 * finds it there (a hit of the store's kind, nothing built), and a spec without a map need
 * never asks the store. */
static void a_store_behind_the_cache(const api_spec *a)
{
    test_store t = {0};
    const api_cache_store st = {store_load, store_save, &t};
    api_cache *c = api_cache_create_stored(4, &st);
    api_models m;
    bool hit = true;
    api_error err;
    long hits, misses, from_store;
    size_t n;
    CHECK(api_cache_get(c, a, false, &m, &hit, &err) == 0 && !hit && t.loads == 0);
    api_cache_release(c, &m);
    CHECK(api_cache_get(c, a, true, &m, &hit, &err) == 0 && !hit && t.loads == 1 && t.saves == 1);
    api_cache_release(c, &m);
    api_cache_free(c);
    c = api_cache_create_stored(4, &st); /* the next start */
    CHECK(api_cache_get(c, a, true, &m, &hit, &err) == 0 && hit && t.saves == 1 && m.map);
    api_cache_release(c, &m);
    api_cache_counts(c, &hits, &misses, &n, &from_store, NULL);
    CHECK(hits == 1 && misses == 0 && from_store == 1 && n == 1);
    api_cache_free(c);
    free(t.bytes);
}

/* A drivetrain model's answers at a few points across its envelope, for telling two apart. */
static bool same_answers(const dt_model *a, const dt_model *b)
{
    if (!a || !b)
        return a == b;
    for (int k = 0; k < 12; k++) {
        const double v = dt_speed_max_m_s(a) * (0.05 + 0.08 * k);
        const double t = dt_wheel_torque_max_nm(a, v) * (k % 2 ? 0.7 : -0.4);
        dt_point pa, pb;
        const ev_status sa = dt_eval(a, v, t, DT_ACTIVE, &pa, NULL);
        const ev_status sb = dt_eval(b, v, t, DT_ACTIVE, &pb, NULL);
        if (sa != sb || (sa == EV_OK && pa.power_elec_w != pb.power_elec_w) ||
            dt_wheel_torque_max_nm(a, v) != dt_wheel_torque_max_nm(b, v))
            return false;
    }
    return true;
}

/* A spec with one number changed, beside the one it came from; check's answer counts the
 * checks it made. */
typedef struct change {
    const api_spec *base, *changed;
    const char *path; /* the JSON Pointer of the number changed */
    const void *base_map;
    size_t base_map_n;
} change;

typedef int (*change_check)(const change *ch);

/* Every number of a normalised spec changed in turn by 5 % (the canonical form itself, not a
 * list kept by hand; numbers under skip left alone), decoded again, and handed to check. */
static int every_number_changed(const cJSON *n, cJSON *root, change *ch, const char *skip,
                                change_check check, const char *path)
{
    int checked = 0;
    for (cJSON *c = n->child; c; c = c->next) {
        char p[256];
        snprintf(p, sizeof p, "%s/%s", path, c->string ? c->string : "#");
        if (cJSON_IsObject(c) || cJSON_IsArray(c)) {
            checked += every_number_changed(c, root, ch, skip, check, p);
            continue;
        }
        if (!cJSON_IsNumber(c) || strstr(p, "/cycle") || (skip && strstr(p, skip)))
            continue;
        const double was = c->valuedouble;
        cJSON_SetNumberValue(c, was != 0.0 ? was * 1.05 : 0.01);
        api_spec changed;
        api_error err;
        if (api_spec_decode(root, &changed, &err) == 0) {
            ch->changed = &changed;
            ch->path = p;
            checked += check(ch);
            api_spec_free(&changed);
        }
        cJSON_SetNumberValue(c, was);
    }
    return checked;
}

/* Where an axle's drivetrain key stays the same, the model built from the changed spec must
 * answer exactly as the one built before, so a cache never serves another car's model; the
 * drivetrain's own numbers always change its key, and the mass never does. */
static int drivetrain_keys_follow(const change *ch)
{
    int checked = 0;
    for (int ax = 0; ax < 2; ax++) {
        char k0[65], k1[65];
        api_dt_key(ch->base, ax, k0);
        api_dt_key(ch->changed, ax, k1);
        const api_axle *a0 = ax ? &ch->base->rear : &ch->base->front;
        const api_axle *a1 = ax ? &ch->changed->rear : &ch->changed->front;
        if (!api_axle_drivetrains(a0) || !api_axle_drivetrains(a1))
            continue;
        const bool own = strstr(ch->path, ax ? "/rear/drivetrain/" : "/front/drivetrain/");
        if (own && !strcmp(k0, k1))
            printf("  %s: the %s drivetrain's key did not change\n", ch->path,
                   ax ? "rear" : "front");
        CHECK(!own || strcmp(k0, k1));
        if (strstr(ch->path, "/vehicle/mass_kg"))
            CHECK(!strcmp(k0, k1));
        if (!strcmp(k0, k1)) {
            dt_model *m0 = api_dt_create(ch->base, a0, "", NULL),
                     *m1 = api_dt_create(ch->changed, a1, "", NULL);
            if (!same_answers(m0, m1))
                printf("  %s: the key stayed but the model changed\n", ch->path);
            CHECK(same_answers(m0, m1));
            dt_model_free(m0);
            dt_model_free(m1);
        }
        checked++;
    }
    return checked;
}

/* The map a spec's models build, as bytes (NULL when it has none). */
static void *map_bytes(const api_spec *s, size_t *n)
{
    api_alloc a;
    api_error err;
    *n = 0;
    if (api_alloc_init(s, &a, &err))
        return NULL;
    alloc_map *m = alloc_map_create(&a.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, NULL);
    void *buf = NULL;
    if (m) {
        *n = alloc_map_serialize(m, NULL, 0);
        buf = malloc(*n);
        if (buf)
            alloc_map_serialize(m, buf, *n);
    }
    alloc_map_free(m);
    api_alloc_cleanup(&a);
    return buf;
}

/* The same for the map key, options included: where it stays the same, the map is the same. */
static int map_key_follows(const change *ch)
{
    char k0[65], k1[65];
    api_map_key(ch->base, k0);
    api_map_key(ch->changed, k1);
    if (!strcmp(k0, k1)) {
        size_t n1;
        void *b1 = map_bytes(ch->changed, &n1);
        const bool same = b1 && n1 == ch->base_map_n && !memcmp(b1, ch->base_map, n1);
        if (!same)
            printf("  %s: the map key stayed but the map changed\n", ch->path);
        CHECK(same);
        free(b1);
    }
    return 1;
}

/* The map key of the preset with wheel radius r. */
static void key_at_radius(double r, char key[65])
{
    char text[160];
    snprintf(text, sizeof text,
             "{\"preset\": \"model3-awd\", \"vehicle\": {\"wheel_radius_m\": %.17g}}", r);
    api_spec s;
    CHECK(parse(text, &s) == 0);
    api_map_key(&s, key);
    api_spec_free(&s);
}

/* Keys are remembered by document (api_map.c): a document asked for again gets its key back, one
 * a single bit away in one number gets its own, and a key worked out afresh after the memory
 * has moved on is the same as the remembered one. */
static void remembered_keys_are_exact(void)
{
    const double r = 0.334, r_ulp = nextafter(0.334, 1.0);
    char a1[65], b[65], a2[65], fresh[65], other[65];
    key_at_radius(r, a1);
    key_at_radius(r_ulp, b);
    key_at_radius(r, a2);
    CHECK(strcmp(a1, a2) == 0);
    CHECK(strcmp(a1, b) != 0);
    for (int i = 0; i < 40; i++) /* more documents than are remembered */
        key_at_radius(0.3 + 0.001 * i, other);
    key_at_radius(r, fresh);
    CHECK(strcmp(a1, fresh) == 0);
}

/* Whether s simulates through the models m exactly as through models of its own (ED's battery
 * energy, bit for bit). */
static bool same_as_own_models(const api_spec *s, const api_models *m)
{
    api_error err;
    cJSON *with = api_simulate_with(s, m, &err), *own = api_simulate_run(s, &err);
    const cJSON *e1 = cJSON_GetObjectItem(
        cJSON_GetObjectItem(cJSON_GetObjectItem(with, "results"), "ED"), "battery_energy_wh");
    const cJSON *e2 = cJSON_GetObjectItem(
        cJSON_GetObjectItem(cJSON_GetObjectItem(own, "results"), "ED"), "battery_energy_wh");
    const bool same = e1 && e2 && e1->valuedouble == e2->valuedouble;
    cJSON_Delete(with);
    cJSON_Delete(own);
    return same;
}

/* A one-motor car with a PMSM of peak_kw: a drivetrain model of its own. */
static void one_motor(double peak_kw, api_spec *s)
{
    char text[400];
    snprintf(text, sizeof text,
             "{\"preset\": \"quad-suv\", \"cycle\": \"sc03\", \"strategies\": [\"ED\"], "
             "\"rear\": {\"layout\": \"none\"}, \"front\": {\"layout\": \"axle\", "
             "\"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": %.0f}}}}",
             1000.0 * peak_kw);
    CHECK(parse(text, s) == 0);
}

/* A bound on the bytes of the models kept: what no one holds goes, oldest first, once they are
 * over it; what is held stays whatever it costs. A PMSM's model holds its 121 x 121 table of
 * the loss, the inverter's three quantities and the iron loss (five doubles a node): at least
 * 121 * 121 * 5 * 8 bytes, less than the seven a node it held before. */
static void a_byte_bound_keeps_the_newest_models(void)
{
    api_spec s[3];
    for (int k = 0; k < 3; k++)
        one_motor(100.0 + 10.0 * k, &s[k]);
    api_cache *c = api_cache_create(16);
    api_models m[3];
    api_error err;
    bool hit;
    long hits, misses;
    size_t n, bytes;
    CHECK(api_cache_get(c, &s[0], false, &m[0], &hit, &err) == 0 && !hit);
    const size_t one = dt_model_bytes(m[0].alloc.dt[0]);
    api_cache_counts(c, &hits, &misses, &n, NULL, &bytes);
    CHECK(bytes == one && one >= 121 * 121 * 5 * 8 && one < 121 * 121 * 7 * 8);
    api_cache_set_max_bytes(c, one + one / 2);
    api_cache_release(c, &m[0]);
    CHECK(api_cache_get(c, &s[1], false, &m[1], &hit, &err) == 0 && !hit);
    api_cache_release(c, &m[1]);
    api_cache_counts(c, &hits, &misses, &n, NULL, &bytes);
    CHECK(n == 1 && bytes == dt_model_bytes(m[1].alloc.dt[0])); /* the first one went */
    CHECK(api_cache_get(c, &s[1], false, &m[1], &hit, &err) == 0 && hit);
    CHECK(api_cache_get(c, &s[0], false, &m[0], &hit, &err) == 0 && !hit); /* built again */
    CHECK(api_cache_get(c, &s[2], false, &m[2], &hit, &err) == 0 && !hit);
    api_cache_counts(c, &hits, &misses, &n, NULL, &bytes);
    CHECK(n == 3 && bytes > 2 * one); /* all three held: over the bound, all kept */
    for (int k = 0; k < 3; k++)       /* and each still simulates as its own models would */
        CHECK(same_as_own_models(&s[k], &m[k]));
    for (int k = 0; k < 3; k++)
        api_cache_release(c, &m[k]);
    api_cache_counts(c, &hits, &misses, &n, NULL, &bytes);
    CHECK(n == 1 && bytes <= one + one / 2); /* released: back within the bound */
    CHECK(api_cache_get(c, &s[2], false, &m[2], &hit, &err) == 0 && hit); /* the newest kept */
    api_cache_release(c, &m[2]);
    api_cache_set_max_bytes(c, 0); /* no bound: nothing more goes */
    CHECK(api_cache_get(c, &s[0], false, &m[0], &hit, &err) == 0 && !hit);
    api_cache_release(c, &m[0]);
    api_cache_counts(c, &hits, &misses, &n, NULL, &bytes);
    CHECK(n == 2 && bytes > one);
    api_cache_free(c);
    for (int k = 0; k < 3; k++)
        api_spec_free(&s[k]);
}

int main(void)
{
    a_byte_bound_keeps_the_newest_models();
    remembered_keys_are_exact();
    {
        api_spec base;
        CHECK(parse("{\"preset\": \"model3-awd\"}", &base) == 0);
        cJSON *doc = cJSON_Duplicate(base.normalized, 1);
        change ch = {.base = &base};
        const int n = every_number_changed(doc, doc, &ch, "/options", drivetrain_keys_follow, "");
        printf("  drivetrain keys: %d changed inputs checked\n", n);
        CHECK(n > 100);
        cJSON_Delete(doc);
        /* a car that changes one drivetrain keeps the other's model */
        api_spec other_front;
        CHECK(parse("{\"preset\": \"model3-awd\", \"front\": {\"drivetrain\": {\"motor\": "
                    "{\"peak_power_w\": 150000}}}}",
                    &other_front) == 0);
        api_cache *sh = api_cache_create(4);
        api_models m1, m2;
        api_error err;
        CHECK(api_cache_get(sh, &base, false, &m1, NULL, &err) == 0);
        CHECK(api_cache_get(sh, &other_front, false, &m2, NULL, &err) == 0);
        CHECK(m1.alloc.dt[1] == m2.alloc.dt[1] && m1.alloc.dt[0] != m2.alloc.dt[0]);
        CHECK(strcmp(m1.key, m2.key) != 0);
        api_cache_release(sh, &m1);
        api_cache_release(sh, &m2);
        api_cache_free(sh);
        api_spec_free(&other_front);
        api_spec_free(&base);
    }
    {
        api_spec base;
        CHECK(
            parse("{\"preset\": \"quad-suv\", \"front\": {\"drivetrain\": {\"motor\": "
                  "{\"losses\": {\"model\": \"polynomial\", \"terms\": [[0, 0, 200], [0, 2, 0.02], "
                  "[1, 0, 0.3]], \"idle_terms\": [[0, 40], [1, 0.1]]}}}}}",
                  &base) == 0);
        size_t n0;
        void *m0 = map_bytes(&base, &n0);
        CHECK(m0 != NULL);
        cJSON *doc = cJSON_Duplicate(base.normalized, 1);
        change ch = {.base = &base, .base_map = m0, .base_map_n = n0};
        const int n = every_number_changed(doc, doc, &ch, NULL, map_key_follows, "");
        printf("  map key: %d changed inputs checked\n", n);
        CHECK(n > 60);
        cJSON_Delete(doc);
        free(m0);
        api_spec_free(&base);
    }
    api_cache *c = api_cache_create(4);
    api_spec a, heavier, other;
    CHECK(parse("{\"preset\": \"quad-suv\", \"cycle\": \"sc03\", \"strategies\": [\"ED\"]}", &a) ==
          0);
    CHECK(parse("{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ED\"], "
                "\"vehicle\": {\"mass_kg\": 2600}}",
                &heavier) == 0);
    CHECK(parse("{\"preset\": \"quad-suv\", \"cycle\": \"sc03\", \"strategies\": [\"ED\"], "
                "\"front\": {\"drivetrain\": {\"preset\": \"im-80kw\"}}}",
                &other) == 0);
    api_models m;
    bool hit = true;
    api_error err;
    long hits, misses;
    size_t n;
    CHECK(api_cache_get(c, &a, false, &m, &hit, &err) == 0 && !hit && m.map == NULL);
    api_cache_release(c, &m);
    CHECK(api_cache_get(c, &heavier, false, &m, &hit, &err) == 0 && hit); /* mass: not read */
    /* the shared models simulate the heavier car exactly as its own models would */
    CHECK(same_as_own_models(&heavier, &m));
    api_cache_release(c, &m);
    CHECK(api_cache_get(c, &a, true, &m, &hit, &err) == 0 && !hit && m.map != NULL); /* the map */
    api_cache_release(c, &m);
    CHECK(api_cache_get(c, &a, true, &m, &hit, &err) == 0 && hit);
    api_cache_release(c, &m);
    CHECK(api_cache_get(c, &other, false, &m, &hit, &err) == 0 && !hit); /* another drivetrain */
    api_cache_release(c, &m);
    api_cache_counts(c, &hits, &misses, &n, NULL, NULL);
    CHECK(hits == 2 && misses == 3 && n == 2);
    /* eight threads, one cold entry: one build */
    api_cache *cold = api_cache_create(4);
    pthread_t th[8];
    worker_arg args[8];
    for (int k = 0; k < 8; k++) {
        args[k] = (worker_arg){cold, &other, -1};
        CHECK(pthread_create(&th[k], NULL, worker, &args[k]) == 0);
    }
    for (int k = 0; k < 8; k++) {
        pthread_join(th[k], NULL);
        CHECK(args[k].rc == 0);
    }
    api_cache_counts(cold, &hits, &misses, &n, NULL, NULL);
    CHECK(misses == 1 && hits == 7 && n == 1);
    api_cache_free(cold);
    api_cache_free(c);
    /* the core results through a cache (a sweep's cycles): built once, the same numbers */
    api_cache *sw = api_cache_create(2);
    sim_result alone[ALLOC_STRATEGY_COUNT], cached[ALLOC_STRATEGY_COUNT];
    double usable_alone = 0.0, usable_cached = 0.0;
    CHECK(api_simulate_core(&heavier, NULL, alone, &usable_alone, &err) == 0);
    CHECK(api_simulate_core(&a, sw, cached, &usable_cached, &err) == 0);       /* sc03: builds */
    CHECK(api_simulate_core(&heavier, sw, cached, &usable_cached, &err) == 0); /* udds: a hit */
    CHECK(cached[ALLOC_ED].terminal_j == alone[ALLOC_ED].terminal_j &&
          usable_cached == usable_alone);
    api_cache_counts(sw, &hits, &misses, &n, NULL, NULL);
    CHECK(hits == 1 && misses == 1 && n == 1);
    api_cache_free(sw);
    a_store_behind_the_cache(&a);
    api_spec_free(&a);
    api_spec_free(&heavier);
    api_spec_free(&other);
    return CHECK_DONE();
}
