/*
 * cli_batch.c - `evtorque batch DIR_OR_JSONL [--jobs N] [--out FILE.jsonl|.csv] [--shard I/N]`:
 * many specs simulated in N threads, one result line per spec in input order; a bad spec gives
 * an error line and the batch goes on; the exit code says whether any failed (2: a spec was
 * invalid, 1: an internal failure). Progress with rate and ETA on stderr when it is a
 * terminal, a one-line summary otherwise.
 * Thread-safety: the worker threads share only the job table, guarded by its mutex.
 */
#include "api_cache.h"
#include "api_sim.h"
#include "api_spec.h"
#include "api_work.h"
#include "cli.h"

#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define CLI_BATCH_CACHE 32 /* drivetrain pairs whose built models a batch keeps */
/* and at most this many bytes of their models (a PMSM's is 0.6 MB): a batch of new motors keeps
 * a dozen, not 32 (each new page costs, docs/performance.md) */
#define CLI_BATCH_CACHE_BYTES (8u << 20)
/* bytes of --out written at once: a new page costs about 10 us on the first touch here
 * (docs/performance.md), so the buffer is a few pages that are used again, not a megabyte */
#define OUT_BUFFER      (1 << 16)
#define WRITE_EVERY     32 /* items done between the writer's wake-ups */
#define GROUP_BUILT_MAX 4  /* models built for a group's part (run_group) */

typedef struct batch_item {
    char *source; /* file name or "line N" */
    size_t index; /* place in the whole input (kept under --shard, so shards merge by it) */
    char *text;   /* the spec: a line of batch.input, or a file's own copy (owns_text) */
    size_t len;
    bool owns_text;
    char *output; /* the result line (JSONL) or rows (CSV), once done */
    int status;   /* 0 ok, 2 bad spec, 1 internal */
    bool done;
} batch_item;

typedef struct batch {
    pthread_mutex_t lock; /* guards every field below */
    pthread_cond_t progress;
    batch_item *items;
    char *input; /* a JSONL input as read: its lines are the items' texts */
    size_t n, n_done, n_written, n_failed;
    bool csv;
    FILE *out;
    double t_start;
    api_cache *cache; /* built models shared by specs with the same drivetrains */
    size_t group;     /* items a worker takes at once (run_group) */
} batch;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static char *dup_string(const char *s, size_t n)
{
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

static char *csv_escape(const char *s)
{
    size_t n = 2;
    for (const char *p = s; *p; p++)
        n += *p == '"' ? 2 : 1;
    char *o = malloc(n + 1), *q = o;
    if (!o)
        return NULL;
    *q++ = '"';
    for (const char *p = s; *p; p++) {
        if (*p == '"')
            *q++ = '"';
        *q++ = *p;
    }
    *q++ = '"';
    *q = '\0';
    return o;
}

/* CSV rows of one spec: index,source,name, then the simulate summary row per strategy. */
static char *csv_rows(size_t index, const char *source, const char *name, const cJSON *result,
                      const api_error *e)
{
    char *src0 = csv_escape(source), *nm = csv_escape(name);
    const size_t sl = (src0 ? strlen(src0) : 0) + (nm ? strlen(nm) : 0) + 2;
    char *src = malloc(sl);
    if (src)
        snprintf(src, sl, "%s,%s", src0 ? src0 : "", nm ? nm : "");
    free(src0);
    free(nm);
    char *out = NULL;
    if (e) {
        char *msg = csv_escape(e->message), *path = csv_escape(e->path);
        size_t n = strlen(src ? src : "") + strlen(msg ? msg : "") + strlen(path ? path : "") + 64;
        out = malloc(n);
        if (out)
            snprintf(out, n, "%zu,%s,error,%s,%s\n", index, src ? src : "", path ? path : "",
                     msg ? msg : "");
        free(msg);
        free(path);
        free(src);
        return out;
    }
    char *rows = api_simulate_csv(result);
    size_t n = rows ? strlen(rows) * 2 + 64 : 64, len = 0;
    out = malloc(n);
    const char *line = rows ? strchr(rows, '\n') : NULL; /* skip the header */
    while (out && line && *++line) {
        const char *end = strchr(line, '\n');
        const size_t l = end ? (size_t)(end - line) : strlen(line);
        len += (size_t)snprintf(out + len, n - len, "%zu,%s,%.*s\n", index, src, (int)l, line);
        line = end;
    }
    if (out && len == 0)
        out[0] = '\0';
    free(rows);
    free(src);
    return out;
}

/* An item's spec and models while its group runs (run_group). */
typedef struct item_run {
    api_spec spec;
    api_models m;
    bool parsed, modelled;
    api_error err;
    cJSON *result;
    char name[128];
} item_run;

/* *built: its models had to be built (not found in the cache). */
static void item_prepare(batch *b, const batch_item *it, item_run *r, bool *built)
{
    bool hit = true;
    r->err = (api_error){0};
    r->result = NULL;
    r->name[0] = '\0';
    r->modelled = false;
    r->parsed = api_spec_parse(it->text, it->len, &r->spec, &r->err) == 0;
    if (!r->parsed)
        return;
    const char *nm =
        cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(r->spec.normalized, "name"));
    snprintf(r->name, sizeof r->name, "%s", nm ? nm : "");
    r->modelled =
        api_cache_get(b->cache, &r->spec, api_spec_needs_map(&r->spec), &r->m, &hit, &r->err) == 0;
    *built = r->modelled && !hit;
}

/* The item's answer (r->result, or the error r->err) written out, its spec and models let go,
 * the item marked done. */
static void item_finish(batch *b, batch_item *it, item_run *r)
{
    if (r->modelled)
        api_cache_release(b->cache, &r->m);
    if (r->parsed)
        api_spec_free(&r->spec);
    cJSON *result = r->result;
    const int status = result ? 0 : api_error_exit_code(&r->err);
    if (b->csv) {
        it->output = csv_rows(it->index, it->source, r->name, result, result ? NULL : &r->err);
    } else {
        cJSON *line = result ? result : api_error_to_json(&r->err);
        cJSON_AddNumberToObject(line, "index", (double)it->index);
        cJSON_AddStringToObject(line, "source", it->source);
        it->output = api_json_print(line);
        if (!result)
            cJSON_Delete(line);
    }
    cJSON_Delete(result);
    pthread_mutex_lock(&b->lock);
    it->status = it->output ? status : 1;
    it->done = true;
    b->n_done++;
    b->n_failed += it->status != 0;
    /* the writer woken every WRITE_EVERY items and at the last: waking it for each item cost
     * the worker a system call per line */
    if (b->n_done % WRITE_EVERY == 0 || b->n_done == b->n)
        pthread_cond_broadcast(&b->progress);
    pthread_mutex_unlock(&b->lock);
}

/* A group's items while it runs (run_group), for the answers' taker. */
typedef struct group_items {
    batch *b;
    size_t i0; /* the group's first item */
    item_run *r;
    const api_error *err;
} group_items;

/* api_simulate_each's taker: item i0 + i's answer written out as soon as it is built. */
static void take_answer(void *ctx, size_t i, cJSON *answer)
{
    const group_items *g = ctx;
    g->r[i].result = answer;
    g->r[i].err = g->err[i];
    item_finish(g->b, &g->b->items[g->i0 + i], &g->r[i]);
}

/* Items i0 .. i0 + n - 1 (n <= API_SIM_GROUP_MAX) simulated together where they can be
 * (api_simulate_each: the same answers, their steps overlapped), else one by one; each answer
 * finished as soon as it is built, so that one answer's tree is alive at a time. Their specs
 * and models were prepared in r. */
static void run_items(batch *b, size_t i0, size_t n, item_run *r)
{
    const api_spec *s[API_SIM_GROUP_MAX] = {0};
    const api_models *m[API_SIM_GROUP_MAX] = {0};
    api_error err[API_SIM_GROUP_MAX];
    for (size_t i = 0; i < n; i++) {
        s[i] = r[i].modelled ? &r[i].spec : NULL;
        m[i] = &r[i].m;
        err[i] = r[i].err;
    }
    for (size_t i = 0; i < n; i++) /* what could not be read or modelled: its error */
        if (!s[i])
            item_finish(b, &b->items[i0 + i], &r[i]);
    group_items gi = {b, i0, r, err};
    api_simulate_each(s, m, n, err, take_answer, &gi);
}

/* Group g: b->group (up to API_SIM_GROUP_MAX) consecutive items, run together (run_items) in
 * parts that hold at most GROUP_BUILT_MAX models built for them: specs that each bring a new
 * motor keep a few tables alive at a time, not sixteen (each new page costs, docs/performance.md);
 * specs whose models the cache has run sixteen together. */
static void run_group(batch *b, size_t g)
{
    const size_t i0 = g * b->group;
    const size_t n = b->n - i0 < b->group ? b->n - i0 : b->group;
    item_run r[API_SIM_GROUP_MAX];
    for (size_t start = 0; start < n;) {
        size_t end = start, built = 0;
        while (end < n && built < GROUP_BUILT_MAX) {
            bool new_models = false;
            item_prepare(b, &b->items[i0 + end], &r[end], &new_models);
            built += new_models;
            end++;
        }
        run_items(b, i0 + start, end - start, r + start);
        start = end;
    }
}

static void run_group_cb(void *ctx, size_t g)
{
    run_group(ctx, g);
}

/* Write the finished items that are next in input order; report progress (called with b->lock
 * held, which it lets go while it writes). */
static void write_ready(batch *b, bool tty)
{
    while (b->n_written < b->n && b->items[b->n_written].done) {
        batch_item *it = &b->items[b->n_written++];
        pthread_mutex_unlock(&b->lock);
        fputs(it->output ? it->output : "{\"error\":{\"code\":\"out_of_memory\"}}", b->out);
        if (!b->csv)
            fputc('\n', b->out);
        free(it->output);
        it->output = NULL;
        pthread_mutex_lock(&b->lock);
    }
    if (tty) {
        const double el = now_s() - b->t_start, rate = el > 0 ? (double)b->n_done / el : 0.0;
        const int w = 30, filled = (int)((double)w * (double)b->n_done / (double)b->n);
        fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %.1f specs/s  ETA %.0f s ", filled,
                "##############################", w - filled, "", b->n_done, b->n, rate,
                rate > 0 ? (double)(b->n - b->n_done) / rate : 0.0);
    }
}

/* Write finished items in input order as the workers finish them; report progress. Called by
 * the main thread. */
static void writer(batch *b, bool tty)
{
    pthread_mutex_lock(&b->lock);
    while (b->n_written < b->n) {
        write_ready(b, tty);
        if (b->n_written < b->n)
            pthread_cond_wait(&b->progress, &b->lock);
    }
    pthread_mutex_unlock(&b->lock);
}

/* One thread: every group on this one, each group's lines written as it ends (no worker to
 * start, and a line leaves while it is still in the caches). */
static void run_here(batch *b, size_t groups, bool tty)
{
    for (size_t g = 0; g < groups; g++) {
        run_group(b, g);
        pthread_mutex_lock(&b->lock);
        write_ready(b, tty);
        pthread_mutex_unlock(&b->lock);
    }
}

static int add_item(batch *b, size_t *cap, const char *source, char *text, size_t len, bool owned)
{
    if (b->n == *cap) {
        *cap = *cap ? 2 * *cap : 64;
        batch_item *n = realloc(b->items, *cap * sizeof *n);
        if (!n)
            return -1;
        b->items = n;
    }
    b->items[b->n] = (batch_item){.source = dup_string(source, strlen(source)),
                                  .index = b->n,
                                  .text = text,
                                  .len = len,
                                  .owns_text = owned};
    if (!b->items[b->n].source || !b->items[b->n].text)
        return -1;
    b->n++;
    return 0;
}

/* The whole file at path (*len bytes, not terminated), in one allocation of its size where
 * fstat knows it (every first touch of a page costs, docs/performance.md), else grown. */
static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    struct stat st;
    const bool sized = !fstat(fileno(f), &st) && S_ISREG(st.st_mode) && st.st_size >= 0 &&
                       (unsigned long long)st.st_size < (256ull << 20);
    /* one byte more than its size: a read that fills the buffer is not the end */
    size_t cap = sized ? (size_t)st.st_size + 1 : 1 << 16, n = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            char *nb = cap < (256u << 20) ? realloc(buf, cap *= 2) : NULL;
            if (!nb) {
                free(buf);
                buf = NULL;
            } else {
                buf = nb;
            }
        }
    }
    fclose(f);
    if (buf)
        *len = n;
    return buf;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Every *.json in a directory (sorted by name), or every non-blank line of a JSONL file. */
static int load_items(batch *b, const char *path)
{
    size_t cap = 0;
    DIR *d = opendir(path);
    if (d) {
        char **names = NULL;
        size_t n = 0, ncap = 0;
        for (struct dirent *e; (e = readdir(d));) {
            const size_t l = strlen(e->d_name);
            if (l > 5 && !strcmp(e->d_name + l - 5, ".json")) {
                if (n == ncap &&
                    !(names = realloc(names, (ncap = ncap ? 2 * ncap : 64) * sizeof *names)))
                    break;
                names[n++] = dup_string(e->d_name, l);
            }
        }
        closedir(d);
        qsort(names, n, sizeof *names, compare_names);
        int rc = 0;
        for (size_t i = 0; i < n; i++) {
            char full[4096];
            size_t len = 0;
            snprintf(full, sizeof full, "%s/%s", path, names[i]);
            char *text = rc ? NULL : slurp(full, &len);
            rc = rc || !text || add_item(b, &cap, names[i], text, len, true);
            if (rc)
                free(text);
            free(names[i]);
        }
        free(names);
        return rc;
    }
    /* read whole, not mapped: a file rewritten while the batch runs must not take its lines away
     * (a mapping's pages past a truncation fault) */
    size_t len = 0;
    char *text = slurp(path, &len);
    if (!text)
        return -1;
    b->input = text; /* the lines are borrowed from it until free_items */
    size_t line_no = 1;
    for (char *p = text; p < text + len; line_no++) {
        char *end = memchr(p, '\n', (size_t)(text + len - p));
        const size_t l = end ? (size_t)(end - p) : (size_t)(text + len - p);
        size_t blank = 0; /* within the line: the text has no terminating NUL */
        while (blank < l && (p[blank] == ' ' || p[blank] == '\t' || p[blank] == '\r'))
            blank++;
        if (blank < l) {
            char src[32];
            snprintf(src, sizeof src, "line %zu", line_no);
            if (add_item(b, &cap, src, p, l, false))
                return -1;
        }
        p += l + 1;
    }
    return 0;
}

/* One decimal number of 1 to 9 digits (no sign, space or exponent), or -1. */
static long shard_number(const char *s, const char **end)
{
    size_t n = strspn(s, "0123456789");
    if (n < 1 || n > 9)
        return -1;
    *end = s + n;
    return strtol(s, NULL, 10);
}

/* "I/N" with 0 <= I < N <= 999999999, digits only. */
static int parse_shard(const char *s, size_t *i, size_t *n)
{
    const char *end = s;
    const long a = shard_number(s, &end);
    if (a < 0 || *end != '/')
        return -1;
    const long b2 = shard_number(end + 1, &end);
    if (b2 < 1 || *end || a >= b2)
        return -1;
    *i = (size_t)a;
    *n = (size_t)b2;
    return 0;
}

/* Whether out names the input file, or a file of the input directory: writing it would
 * destroy the specs. */
static bool out_is_input(const char *out, const char *in, const batch *b)
{
    struct stat so, si;
    if (stat(out, &so))
        return false; /* a new file */
    if (stat(in, &si))
        return false;
    if (!S_ISDIR(si.st_mode))
        return so.st_dev == si.st_dev && so.st_ino == si.st_ino;
    for (size_t k = 0; k < b->n; k++) {
        char full[4096];
        struct stat sf;
        snprintf(full, sizeof full, "%s/%s", in, b->items[k].source);
        if (!stat(full, &sf) && sf.st_dev == so.st_dev && sf.st_ino == so.st_ino)
            return true;
    }
    return false;
}

static void free_items(batch *b)
{
    for (size_t i = 0; i < b->n; i++) {
        free(b->items[i].source);
        if (b->items[i].owns_text)
            free(b->items[i].text);
        free(b->items[i].output);
    }
    free(b->items);
    free(b->input);
}

/* Keep items index % n == i only (0-based shard i of n). */
static void shard(batch *b, size_t i, size_t n)
{
    size_t k = 0;
    for (size_t j = 0; j < b->n; j++) {
        if (j % n == i) {
            b->items[k++] = b->items[j];
        } else {
            free(b->items[j].source);
            if (b->items[j].owns_text)
                free(b->items[j].text);
        }
    }
    b->n = k;
}

int cli_batch(int argc, char **argv)
{
    const char *in = NULL, *out_path = NULL;
    long jobs = sysconf(_SC_NPROCESSORS_ONLN);
    size_t sh_i = 0, sh_n = 1;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            printf(
                "usage: evtorque batch DIR_OR_JSONL [--jobs N] [--out FILE.jsonl|.csv] [--shard "
                "I/N]\n\n"
                "Simulate every spec (each *.json of a directory, sorted by name, or each line\n"
                "of a JSONL file) in N threads; one result line per spec, in input order, to\n"
                "stdout or FILE (CSV: one row per spec and strategy). A bad spec gives an error\n"
                "line and the batch goes on; the exit code is 2 if a spec was invalid, 1 on an\n"
                "internal failure. --shard I/N runs the specs whose index %% N == I (I from 0).\n");
            return 0;
        }
        if (!strcmp(argv[i], "--jobs") && i + 1 < argc) {
            char *end = NULL;
            jobs = strtol(argv[++i], &end, 10);
            if (*end || jobs < 1 || jobs > 256)
                return cli_usage_error("--jobs wants 1 to 256, got %.40s", argv[i]);
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out_path = argv[++i];
        } else if (!strcmp(argv[i], "--shard") && i + 1 < argc) {
            if (parse_shard(argv[++i], &sh_i, &sh_n))
                return cli_usage_error("--shard wants I/N, digits only, with 0 <= I < N <= "
                                       "999999999; got %.40s",
                                       argv[i]);
        } else if (argv[i][0] == '-' && argv[i][1]) {
            return cli_usage_error("unknown option %.60s", argv[i]);
        } else if (in) {
            return cli_usage_error("one DIR_OR_JSONL expected, got %.60s too", argv[i]);
        } else {
            in = argv[i];
        }
    }
    if (!in)
        return cli_usage_error("missing DIR_OR_JSONL%s", "");
    batch b = {.lock = PTHREAD_MUTEX_INITIALIZER, .progress = PTHREAD_COND_INITIALIZER};
    if (load_items(&b, in)) {
        free_items(&b);
        return cli_usage_error("cannot read %.200s", in);
    }
    if (out_path && out_is_input(out_path, in, &b)) {
        free_items(&b);
        return cli_usage_error("--out %.200s is an input file: the specs would be overwritten",
                               out_path);
    }
    shard(&b, sh_i, sh_n);
    const size_t plen = out_path ? strlen(out_path) : 0;
    b.csv = plen > 4 && !strcmp(out_path + plen - 4, ".csv");
    b.out = out_path ? fopen(out_path, "w") : stdout;
    if (!b.out) {
        free_items(&b);
        return cli_usage_error("cannot write %.200s", out_path);
    }
    /* a result line is a few KB, more than stdio's own buffer: a file is written in large
     * blocks (the buffer lives until fclose below) */
    char *out_buffer = out_path ? malloc(OUT_BUFFER) : NULL;
    if (out_buffer)
        setvbuf(b.out, out_buffer, _IOFBF, OUT_BUFFER);
    if (b.csv)
        fputs("index,source,name,strategy,battery_energy_wh,consumption_wh_per_km,regen_energy_wh,"
              "distance_km,motor_wh,inverter_wh,gearbox_wh,battery_wh,friction_brake_wh,"
              "rolling_wh,aero_wh,wall_energy_wh,range_km,trace_miss_s,energy_balance_residual\n",
              b.out);
    b.cache = api_cache_create(CLI_BATCH_CACHE);
    if (b.cache)
        api_cache_set_max_bytes(b.cache, CLI_BATCH_CACHE_BYTES);
    if (!b.cache) {
        if (out_path)
            fclose(b.out);
        free(out_buffer);
        free_items(&b);
        return cli_usage_error("out of memory%s", "");
    }
    b.t_start = now_s();
    api_work w;
    /* groups of up to API_SIM_GROUP_MAX specs, as many groups as threads at least */
    const size_t per = b.n / (jobs > 0 ? (size_t)jobs : 1);
    b.group = per < 1 ? 1 : per > API_SIM_GROUP_MAX ? API_SIM_GROUP_MAX : per;
    const size_t groups = (b.n + b.group - 1) / b.group;
    const bool tty = isatty(STDERR_FILENO);
    int started = 0;
    if (jobs > 1)
        started = api_work_start(&w, groups, (int)jobs, run_group_cb, &b);
    if (started > 0) {
        writer(&b, tty);
        api_work_join(&w);
    } else {
        if (jobs > 1)
            api_work_discard(&w); /* no thread could be started */
        run_here(&b, groups, tty);
    }
    int rc = 0;
    for (size_t i = 0; i < b.n; i++)
        rc = b.items[i].status == 1 ? 1 : (rc ? rc : b.items[i].status);
    const double el = now_s() - b.t_start;
    long hits, misses;
    size_t held;
    api_cache_counts(b.cache, &hits, &misses, &held, NULL, NULL);
    fprintf(stderr,
            "%sbatch: %zu specs, %zu ok, %zu failed in %.2f s (%.1f specs/s, %zu threads; "
            "models built %ld times, reused %ld)\n",
            tty ? "\n" : "", b.n, b.n - b.n_failed, b.n_failed, el, el > 0 ? (double)b.n / el : 0.0,
            started ? (size_t)started : 1, misses, hits);
    api_cache_free(b.cache);
    /* every result must reach its file: a full disk or a closed pipe is a failure, said */
    const bool written = fflush(b.out) == 0 && !ferror(b.out);
    if ((out_path && fclose(b.out) != 0) || !written) {
        fprintf(stderr,
                "{\"error\": {\"code\": \"io\", \"message\": \"cannot write the results to %s: "
                "%s\", \"path\": \"\"}}\n",
                out_path ? "the output file" : "standard output", strerror(errno ? errno : EIO));
        rc = 1;
    }
    free(out_buffer);
    free_items(&b);
    pthread_mutex_destroy(&b.lock);
    pthread_cond_destroy(&b.progress);
    return rc;
}
