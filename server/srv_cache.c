/*
 * srv_cache.c - the daemon's model cache: the process's api_cache (LRU, single flight) with
 * SQLite behind it as its store (maps as BLOBs with their SHA-256, verified on read), and the
 * database's health: integrity at start, write failures, the connection the jobs share.
 * Thread-safety: api_cache guards its entries; one mutex guards the database connection.
 */
#include "srv_cache.h"

#include "api_cache.h"

#include <nettle/sha2.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct srv_cache {
    api_cache *mem;          /* the models and maps in memory, SQLite behind as its store */
    pthread_mutex_t db_lock; /* guards db and the write-failure fields below */
    sqlite3 *db;
    long write_errors;    /* map stores the database refused (full disk, read-only, I/O) */
    char last_error[160]; /* the latest of them, "" if none */
    char integrity[4800]; /* what the start-up or post-error quick_check found, "" if clean */
    bool rebuilt;         /* the database failed its check at start and was moved aside */
};

static void sha256_hex(const void *data, size_t n, char out[65])
{
    struct sha256_ctx ctx;
    uint8_t d[SHA256_DIGEST_SIZE];
    sha256_init(&ctx);
    sha256_update(&ctx, n, data);
    sha256_digest(&ctx, sizeof d, d);
    for (size_t i = 0; i < sizeof d; i++)
        snprintf(out + 2 * i, 3, "%02x", d[i]);
}

static const char *const schema_sql[] = {
    /* version 1 */
    "CREATE TABLE IF NOT EXISTS maps (key TEXT PRIMARY KEY, sha256 TEXT NOT NULL, "
    "data BLOB NOT NULL, created INTEGER NOT NULL DEFAULT (strftime('%s','now')));"
    "CREATE TABLE IF NOT EXISTS jobs (id INTEGER PRIMARY KEY AUTOINCREMENT, status TEXT NOT NULL,"
    " request TEXT NOT NULL, results TEXT, done INTEGER NOT NULL DEFAULT 0, total INTEGER NOT NULL,"
    " created INTEGER NOT NULL DEFAULT (strftime('%s','now')));",
    /* version 2: jobs answer to 128 random bits, not their sequential row id */
    "ALTER TABLE jobs ADD COLUMN public_id TEXT;"
    "UPDATE jobs SET public_id = lower(hex(randomblob(16))) WHERE public_id IS NULL;"
    "CREATE UNIQUE INDEX IF NOT EXISTS jobs_public_id ON jobs (public_id);",
};

/* WAL, busy timeout, and the schema migrated to the current version (user_version). */
static sqlite3 *open_db(const char *path, char *why, size_t why_cap)
{
    sqlite3 *db = NULL;
    if (sqlite3_open_v2(path, &db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        NULL) != SQLITE_OK)
        goto fail;
    sqlite3_busy_timeout(db, 5000);
    if (sqlite3_exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;", NULL, NULL, NULL) !=
        SQLITE_OK)
        goto fail;
    sqlite3_stmt *st = NULL;
    int version = 0;
    if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        version = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    const int latest = (int)(sizeof schema_sql / sizeof schema_sql[0]);
    for (int v = version; v < latest; v++) {
        char pragma[64];
        snprintf(pragma, sizeof pragma, "PRAGMA user_version=%d", v + 1);
        if (sqlite3_exec(db, schema_sql[v], NULL, NULL, NULL) != SQLITE_OK ||
            sqlite3_exec(db, pragma, NULL, NULL, NULL) != SQLITE_OK)
            goto fail;
    }
    return db;
fail:
    snprintf(why, why_cap, "%s: %s", path, db ? sqlite3_errmsg(db) : "cannot open");
    sqlite3_close(db);
    return NULL;
}

/* PRAGMA quick_check: true when it answers "ok"; otherwise its first finding in what. */
static bool quick_check(sqlite3 *db, char *what, size_t what_cap)
{
    sqlite3_stmt *st = NULL;
    bool ok = false;
    int rc = sqlite3_prepare_v2(db, "PRAGMA quick_check(1)", -1, &st, NULL);
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *r = (const char *)sqlite3_column_text(st, 0);
        ok = r && !strcmp(r, "ok");
        snprintf(what, what_cap, "%s", r ? r : "no answer");
    } else {
        snprintf(what, what_cap, "%s", sqlite3_errstr(rc));
    }
    sqlite3_finalize(st);
    return ok;
}

/* Whether the file at path is a database SQLite can open and whose quick_check passes. */
static bool file_intact(const char *path, char *what, size_t what_cap)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return true; /* nothing there yet: a new database */
    fclose(f);
    sqlite3 *db = NULL;
    bool ok = sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK &&
              quick_check(db, what, what_cap);
    if (!ok && !what[0])
        snprintf(what, what_cap, "%s", db ? sqlite3_errmsg(db) : "cannot open");
    sqlite3_close(db);
    return ok;
}

/* The database failed its check: move it (and its WAL) aside, start a new one, and copy the
 * jobs over from the old file as far as they can be read. The maps are a cache: they are
 * rebuilt as requests need them. Returns the new database, or NULL. */
static sqlite3 *rebuild_db(srv_cache *c, const char *path, const char *finding, char *why,
                           size_t why_cap)
{
    char aside[4096], from[4200], to[4200];
    snprintf(aside, sizeof aside, "%s.corrupt-%ld", path, (long)time(NULL));
    if (rename(path, aside)) {
        snprintf(why, why_cap, "%s failed quick_check (%s) and cannot be moved aside", path,
                 finding);
        return NULL;
    }
    snprintf(from, sizeof from, "%s-wal", path);
    snprintf(to, sizeof to, "%s-wal", aside);
    rename(from, to);
    snprintf(from, sizeof from, "%s-shm", path);
    remove(from);
    sqlite3 *db = open_db(path, why, why_cap);
    if (!db)
        return NULL;
    int kept = -1;
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "ATTACH DATABASE ?1 AS old", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, aside, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_DONE) {
        if (sqlite3_exec(db,
                         "INSERT OR IGNORE INTO main.jobs (id, status, request, results, done, "
                         "total, created) SELECT id, status, request, results, done, total, "
                         "created FROM old.jobs",
                         NULL, NULL, NULL) == SQLITE_OK)
            kept = sqlite3_changes(db);
        /* their ids, where the old file has them (schema 2); new ones otherwise */
        sqlite3_exec(db,
                     "UPDATE main.jobs SET public_id = (SELECT o.public_id FROM old.jobs o "
                     "WHERE o.id = main.jobs.id)",
                     NULL, NULL, NULL);
        sqlite3_exec(db,
                     "UPDATE main.jobs SET public_id = lower(hex(randomblob(16))) "
                     "WHERE public_id IS NULL",
                     NULL, NULL, NULL);
        sqlite3_exec(db, "DETACH DATABASE old", NULL, NULL, NULL);
    }
    sqlite3_finalize(st);
    char jobs[64];
    if (kept >= 0)
        snprintf(jobs, sizeof jobs, "jobs kept: %d", kept);
    else
        snprintf(jobs, sizeof jobs, "its jobs could not be read");
    snprintf(c->integrity, sizeof c->integrity,
             "the database failed quick_check at start (%s): moved aside to %s, maps are "
             "rebuilt as requests need them, %s",
             finding, aside, jobs);
    c->rebuilt = true;
    return db;
}

/* After a refused read or write: an I/O or corruption error is checked with quick_check; a
 * failed check stops using the database for maps until the next start (which moves it
 * aside). Called with db_lock held. */
static void check_after_error(srv_cache *c, int rc)
{
    const int primary = rc & 0xff;
    if (c->integrity[0] && !c->rebuilt)
        return; /* already found corrupt */
    if (primary != SQLITE_IOERR && primary != SQLITE_CORRUPT && primary != SQLITE_NOTADB)
        return;
    char what[160] = "";
    if (quick_check(c->db, what, sizeof what))
        return;
    snprintf(c->integrity, sizeof c->integrity,
             "the database failed quick_check after an I/O error (%s): maps are kept in memory "
             "only; it is moved aside and rebuilt at the next start",
             what);
    c->rebuilt = false;
    snprintf(c->last_error, sizeof c->last_error, "the database failed quick_check (%s)", what);
}

static alloc_map *store_load(void *ctx, const char *key);
static void store_save(void *ctx, const char *key, const alloc_map *map);

srv_cache *srv_cache_open(const char *db_path, int capacity, char *why, size_t why_cap)
{
    srv_cache *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    pthread_mutex_init(&c->db_lock, NULL);
    const api_cache_store store = {store_load, store_save, c};
    c->mem = api_cache_create_stored(capacity > 0 ? (size_t)capacity : 16, &store);
    if (!c->mem) {
        pthread_mutex_destroy(&c->db_lock);
        free(c);
        return NULL;
    }
    why[0] = '\0';
    if (db_path && db_path[0]) {
        char finding[160] = "";
        if (file_intact(db_path, finding, sizeof finding))
            c->db = open_db(db_path, why, why_cap);
        else
            c->db = rebuild_db(c, db_path, finding, why, why_cap);
    }
    return c;
}

void srv_cache_close(srv_cache *c)
{
    if (!c)
        return;
    api_cache_free(c->mem);
    sqlite3_close(c->db);
    pthread_mutex_destroy(&c->db_lock);
    free(c);
}

const char *srv_cache_integrity(srv_cache *c, char *note, size_t note_cap)
{
    pthread_mutex_lock(&c->db_lock);
    const char *state = !c->integrity[0] ? "ok" : c->rebuilt ? "rebuilt" : "corrupt";
    snprintf(note, note_cap, "%s", c->integrity);
    pthread_mutex_unlock(&c->db_lock);
    return state;
}

bool srv_cache_persistent(const srv_cache *c)
{
    return c->db != NULL;
}

bool srv_cache_writable(srv_cache *c, long *write_errors, char *why, size_t why_cap)
{
    pthread_mutex_lock(&c->db_lock);
    const bool ok = c->db && !c->last_error[0];
    *write_errors = c->write_errors;
    snprintf(why, why_cap, "%s", c->last_error);
    pthread_mutex_unlock(&c->db_lock);
    return ok;
}

sqlite3 *srv_cache_db(srv_cache *c)
{
    return c->db;
}

void srv_cache_db_lock(srv_cache *c)
{
    pthread_mutex_lock(&c->db_lock);
}

void srv_cache_db_unlock(srv_cache *c)
{
    pthread_mutex_unlock(&c->db_lock);
}

/* A stored map whose bytes still hash to the stored SHA-256, or NULL. */
static alloc_map *db_load(srv_cache *c, const char *key)
{
    if (!c->db)
        return NULL;
    alloc_map *m = NULL;
    pthread_mutex_lock(&c->db_lock);
    sqlite3_stmt *st = NULL;
    int rc = SQLITE_OK;
    if (c->integrity[0] && !c->rebuilt) { /* found corrupt since start: memory only */
        pthread_mutex_unlock(&c->db_lock);
        return NULL;
    }
    if ((rc = sqlite3_prepare_v2(c->db, "SELECT sha256, data FROM maps WHERE key = ?1", -1, &st,
                                 NULL)) == SQLITE_OK &&
        (rc = sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC)) == SQLITE_OK &&
        (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *sha = (const char *)sqlite3_column_text(st, 0);
        const void *data = sqlite3_column_blob(st, 1);
        const int n = sqlite3_column_bytes(st, 1);
        char got[65];
        sha256_hex(data, (size_t)n, got);
        if (sha && data && !strcmp(sha, got))
            m = alloc_map_deserialize(data, (size_t)n, NULL);
    } else if (rc != SQLITE_DONE) {
        check_after_error(c, rc);
    }
    sqlite3_finalize(st);
    pthread_mutex_unlock(&c->db_lock);
    return m;
}

static void db_store(srv_cache *c, const char *key, const alloc_map *m)
{
    if (!c->db)
        return;
    const size_t n = alloc_map_serialize(m, NULL, 0);
    void *buf = malloc(n);
    if (!buf)
        return;
    alloc_map_serialize(m, buf, n);
    char sha[65];
    sha256_hex(buf, n, sha);
    pthread_mutex_lock(&c->db_lock);
    if (c->integrity[0] && !c->rebuilt) { /* found corrupt since start: memory only */
        pthread_mutex_unlock(&c->db_lock);
        free(buf);
        return;
    }
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(c->db,
                           "INSERT OR REPLACE INTO maps (key, sha256, data) VALUES (?1, ?2, ?3)",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_bind_text(st, 2, sha, -1, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_bind_blob(st, 3, buf, (int)n, SQLITE_STATIC) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_DONE) {
        c->last_error[0] = '\0'; /* the database takes writes again */
    } else {                     /* the map stays in memory; the failure is counted and reported */
        c->write_errors++;
        snprintf(c->last_error, sizeof c->last_error, "storing a map failed: %s",
                 sqlite3_errmsg(c->db));
        check_after_error(c, sqlite3_errcode(c->db));
    }
    sqlite3_finalize(st);
    pthread_mutex_unlock(&c->db_lock);
    free(buf);
}

/* The store api_cache calls (outside its lock). */
static alloc_map *store_load(void *ctx, const char *key)
{
    return db_load(ctx, key);
}

static void store_save(void *ctx, const char *key, const alloc_map *map)
{
    db_store(ctx, key, map);
}

int srv_cache_get(srv_cache *c, const api_spec *s, bool need_map, api_models *out, bool *hit,
                  api_error *err)
{
    return api_cache_get(c->mem, s, need_map, out, hit, err);
}

void srv_cache_release(srv_cache *c, const api_models *m)
{
    api_cache_release(c->mem, m);
}

void srv_cache_counts(srv_cache *c, long *hits, long *misses, long *entries, long *db_hits,
                      size_t *model_bytes)
{
    size_t n = 0;
    api_cache_counts(c->mem, hits, misses, &n, db_hits, model_bytes);
    *entries = (long)n;
}
