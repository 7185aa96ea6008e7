/*
 * api_map.c - allocation maps as JSON (DESIGN.md: `evtorque map`), in edge units (km/h, N·m of
 * side torque = the sum of the wheel torques on one side, W per side).
 * Thread-safety: reentrant.
 */
#include "api_map.h"

#include "api_model.h"
#include "version.h"

#include <math.h>
#include <nettle/sha2.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int api_alloc_init(const api_spec *s, api_alloc *out, api_error *err)
{
    return api_alloc_init_from(s, &(api_dt_source){0}, out, err);
}

int api_alloc_init_from(const api_spec *s, const api_dt_source *src, api_alloc *out, api_error *err)
{
    memset(out, 0, sizeof *out);
    out->src = *src;
    const api_axle *axles[2] = {&s->front, &s->rear};
    static const char *const paths[2] = {"/front", "/rear"};
    const cJSON *n_front = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(s->normalized, "front"), "drivetrain");
    const cJSON *n_rear = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(s->normalized, "rear"), "drivetrain");
    out->same = n_front && n_rear && cJSON_Compare(n_front, n_rear, 1);
    for (int k = 0; k < 2; k++) {
        if (api_axle_drivetrains(axles[k]) == 0)
            continue;
        if (k == 1 && out->same) { /* identical drivetrains share one model */
            out->dt[1] = out->dt[0];
            continue;
        }
        out->dt[k] =
            src->get ? src->get(src->ctx, s, k, err) : api_dt_create(s, axles[k], paths[k], err);
        if (!out->dt[k]) {
            api_alloc_cleanup(out);
            return -1;
        }
    }
    if (!out->dt[0] && !out->dt[1])
        return api_fail(err, API_E_NO_DRIVETRAIN, "/front/layout",
                        "the vehicle has no drivetrain: front and rear layouts are both \"none\"");
    out->vehicle = (alloc_vehicle){.front = {out->dt[0], s->front.layout == API_LAYOUT_AXLE},
                                   .rear = {out->dt[1], s->rear.layout == API_LAYOUT_AXLE}};
    api_alloc_options(s, &out->vehicle);
    out->vehicle.primary = s->options.primary_axle == 1   ? ALLOC_FRONT
                           : s->options.primary_axle == 2 ? ALLOC_REAR
                                                          : alloc_primary_auto(&out->vehicle);
    return 0;
}

void api_alloc_options(const api_spec *s, alloc_vehicle *av)
{
    const api_vehicle *v = &s->vehicle;
    av->front_ratio_min = s->options.front_ratio_min;
    av->front_ratio_max = s->options.front_ratio_max;
    av->braking = s->options.braking;
    av->regen_full_m_s = ev_kmh_to_m_s(s->options.regen_full_kmh);
    av->regen_min_m_s = ev_kmh_to_m_s(s->options.regen_min_kmh);
    av->stability_b_over_l = (v->wheelbase_m - v->cg_to_front_m) / v->wheelbase_m;
    av->stability_h_over_l = v->cg_height_m / v->wheelbase_m;
}

const char *api_axle_name(alloc_axle_id a)
{
    return a == ALLOC_REAR ? "rear" : "front";
}

void api_alloc_cleanup(api_alloc *a)
{
    for (int k = 0; k < 2; k++) {
        if (!a->dt[k] || (k == 1 && a->same))
            continue;
        if (a->src.put)
            a->src.put(a->src.ctx, a->dt[k]);
        else
            dt_model_free(a->dt[k]);
    }
    a->dt[0] = a->dt[1] = NULL;
}

/* ---------- keys ---------- */

/* FNV-1a over a document in print order: types, keys, strings and the numbers' bits. */
static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *c = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ c[i]) * UINT64_C(0x100000001b3);
    return h;
}

static uint64_t doc_hash(const cJSON *d, uint64_t h)
{
    for (; d; d = d->next) {
        const int type = d->type & 0xFF;
        h = fnv(h, &type, sizeof type);
        if (d->string)
            h = fnv(h, d->string, strlen(d->string));
        if (type == cJSON_Number)
            h = fnv(h, &d->valuedouble, sizeof d->valuedouble);
        else if (d->valuestring)
            h = fnv(h, d->valuestring, strlen(d->valuestring));
        h = doc_hash(d->child, h);
    }
    return h;
}

static bool same_text(const char *a, const char *b)
{
    return a == b || (a && b && strcmp(a, b) == 0);
}

/* True when a and b (and the siblings after them) print the same text: the same types, keys
 * and strings and bit for bit the same numbers, in the same order (cJSON_Compare is neither:
 * it takes an object's members in any order and numbers within an epsilon). */
static bool same_doc(const cJSON *a, const cJSON *b)
{
    for (; a && b; a = a->next, b = b->next)
        if ((a->type & 0xFF) != (b->type & 0xFF) || !same_text(a->string, b->string) ||
            ((a->type & 0xFF) == cJSON_Number
                 ? memcmp(&a->valuedouble, &b->valuedouble, sizeof a->valuedouble) != 0
                 : !same_text(a->valuestring, b->valuestring)) ||
            !same_doc(a->child, b->child))
            return false;
    return !a && !b;
}

/* The keys of the last documents hashed in this process, each with a copy of its document: a
 * batch or a daemon asks for the same few keys again and again, and printing a document and
 * hashing its text was a sixth of a batch line's work outside the simulation. A hit is a
 * document that prints the same text (same_doc), so it has the same key. */
#define KEY_MEMO_N 16
static struct {
    pthread_mutex_t lock;
    unsigned next;
    struct {
        uint64_t hash;
        cJSON *doc;
        char key[65];
    } e[KEY_MEMO_N];
} key_memo = {.lock = PTHREAD_MUTEX_INITIALIZER};

static bool memo_find(const cJSON *doc, uint64_t h, char key_out[65])
{
    bool hit = false;
    pthread_mutex_lock(&key_memo.lock);
    for (int i = 0; i < KEY_MEMO_N && !hit; i++)
        if (key_memo.e[i].doc && key_memo.e[i].hash == h && same_doc(doc, key_memo.e[i].doc)) {
            memcpy(key_out, key_memo.e[i].key, 65);
            hit = true;
        }
    pthread_mutex_unlock(&key_memo.lock);
    return hit;
}

static void memo_keep(const cJSON *doc, uint64_t h, const char key[65])
{
    cJSON *copy = cJSON_Duplicate(doc, true); /* a reference's target copied too */
    if (!copy)
        return; /* no memory: the key is still right, only not kept */
    pthread_mutex_lock(&key_memo.lock);
    const unsigned i = key_memo.next++ % KEY_MEMO_N;
    cJSON *old = key_memo.e[i].doc;
    key_memo.e[i].hash = h;
    key_memo.e[i].doc = copy;
    memcpy(key_memo.e[i].key, key, 65);
    pthread_mutex_unlock(&key_memo.lock);
    cJSON_Delete(old);
}

/* The SHA-256 of a key document's printed text, as 64 hex digits (api_json_print). */
static void key_of(const cJSON *doc, char key_out[65])
{
    const uint64_t h = doc_hash(doc, UINT64_C(0xcbf29ce484222325));
    if (memo_find(doc, h, key_out))
        return;
    char *text = api_json_print(doc);
    const bool whole = text != NULL; /* only a key of the whole text is kept */
    struct sha256_ctx ctx;
    uint8_t digest[SHA256_DIGEST_SIZE];
    sha256_init(&ctx);
    if (text)
        sha256_update(&ctx, strlen(text), (const uint8_t *)text);
    sha256_digest(&ctx, sizeof digest, digest);
    cJSON_free(text);
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < sizeof digest; i++) {
        key_out[2 * i] = hex[digest[i] >> 4];
        key_out[2 * i + 1] = hex[digest[i] & 15];
    }
    key_out[2 * sizeof digest] = '\0';
    if (whole)
        memo_keep(doc, h, key_out);
}

void api_dt_key(const api_spec *s, int axle, char key_out[65])
{
    const cJSON *ax = cJSON_GetObjectItemCaseSensitive(s->normalized, axle ? "rear" : "front");
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(ax, "drivetrain");
    cJSON *k = cJSON_CreateObject();
    /* the normalised drivetrain by reference (printed in place, not copied); what else
     * api_dt_create reads of the spec */
    api_put_cs(k, "drivetrain", d ? cJSON_CreateObjectReference(d->child) : cJSON_CreateNull());
    api_add_number(k, "wheel_radius_m", s->vehicle.wheel_radius_m);
    api_add_number(k, "battery_voltage_v", api_battery_nominal_voltage_v(&s->battery));
    api_add_string(k, "model_version", EVTORQUE_MODEL_VERSION);
    key_of(k, key_out);
    cJSON_Delete(k);
}

void api_map_key(const api_spec *s, char key_out[65])
{
    const cJSON *n = s->normalized;
    cJSON *k = cJSON_CreateObject();
    /* the normalised axles by reference (printed in place, not copied) */
    const cJSON *front = cJSON_GetObjectItemCaseSensitive(n, "front"),
                *rear = cJSON_GetObjectItemCaseSensitive(n, "rear");
    api_put_cs(k, "front", front ? cJSON_CreateObjectReference(front->child) : cJSON_CreateNull());
    api_put_cs(k, "rear", rear ? cJSON_CreateObjectReference(rear->child) : cJSON_CreateNull());
    api_add_number(k, "wheel_radius_m", s->vehicle.wheel_radius_m);
    api_add_number(k, "wheelbase_m", s->vehicle.wheelbase_m);
    api_add_number(k, "cg_to_front_m", s->vehicle.cg_to_front_m);
    api_add_number(k, "cg_height_m", s->vehicle.cg_height_m);
    api_add_number(k, "battery_voltage_v", api_battery_nominal_voltage_v(&s->battery));
    /* Every scalar the map builder reads from its alloc_vehicle, taken from one built the way
     * api_alloc_init builds it (not from spec fields picked by hand); the drivetrain models
     * are covered by the normalised front and rear and the voltage above. */
    alloc_vehicle av = {.primary = ALLOC_FRONT};
    api_alloc_options(s, &av);
    _Static_assert(sizeof(alloc_vehicle) ==
                       2 * sizeof(alloc_axle) + 8 + 2 * sizeof(double) + 8 + 5 * sizeof(double),
                   "alloc_vehicle changed: put the new field into the map key (api_map_key)");
    api_add_number(k, "primary_axle", s->options.primary_axle); /* auto: from the dts */
    api_add_number(k, "front_ratio_min", av.front_ratio_min);
    api_add_number(k, "front_ratio_max", av.front_ratio_max);
    api_add_number(k, "braking", av.braking);
    api_add_number(k, "regen_full_m_s", av.regen_full_m_s);
    api_add_number(k, "regen_min_m_s", av.regen_min_m_s);
    /* the maps are built with each drivetrain's own DC link (0); the simulation sets it per step */
    api_add_number(k, "dc_voltage_v", av.dc_voltage_v);
    api_add_number(k, "stability_b_over_l", av.stability_b_over_l);
    api_add_number(k, "stability_h_over_l", av.stability_h_over_l);
    api_add_number(k, "n_speed", API_MAP_N_SPEED);
    api_add_number(k, "n_torque", API_MAP_N_TORQUE);
    api_add_string(k, "model_version", EVTORQUE_MODEL_VERSION);
    key_of(k, key_out);
    cJSON_Delete(k);
}

static const char *regime_name(int r)
{
    static const char *const names[] = {"switch", "sa_always", "ed_always", "no_drive"};
    return r >= 0 && r < 4 ? names[r] : "unknown";
}

static cJSON *numbers(const double *v, size_t n, double scale)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; i < n; i++)
        api_push(a, isnan(v[i]) ? cJSON_CreateNull() : cJSON_CreateNumber(v[i] * scale));
    return a;
}

/* Side loss of a strategy at a node (ED and SA with r clamped into its feasible interval). */
static cJSON *loss_or_null(const alloc_vehicle *v, double speed, double tau, alloc_strategy s,
                           double r_node)
{
    double l;
    alloc_result res;
    if (isnan(r_node))
        return cJSON_CreateNull();
    if (s == ALLOC_ICA)
        return alloc_side_loss(v, speed, tau, r_node, &l, NULL) == EV_OK ? cJSON_CreateNumber(l)
                                                                         : cJSON_CreateNull();
    return alloc_split(v, NULL, s, speed, tau, 0.0, &res, NULL) == EV_OK
               ? cJSON_CreateNumber(res.loss_w)
               : cJSON_CreateNull();
}

/* One half of the map (traction or braking) with r and the side losses. */
static cJSON *map_half(const alloc_vehicle *v, const alloc_map *m, bool braking)
{
    cJSON *o = cJSON_CreateObject();
    const double *ax = braking ? m->braking_nm : m->traction_nm;
    const double *r = braking ? m->r_braking : m->r_traction;
    api_put_cs(o, "speed_kmh", numbers(m->speed_m_s, m->n_speed, 3.6));
    api_put_cs(o, "side_torque_nm", numbers(ax, m->n_torque, 1.0));
    cJSON *rr = api_add_array(o, "r"), *loss = api_add_object(o, "side_loss_w");
    cJSON *ed = api_add_array(loss, "ED"), *sa = api_add_array(loss, "SA"),
          *ica = api_add_array(loss, "ICA");
    for (size_t i = 0; i < m->n_speed; i++) {
        cJSON *row_r = cJSON_CreateArray(), *row_ed = cJSON_CreateArray(),
              *row_sa = cJSON_CreateArray(), *row_ica = cJSON_CreateArray();
        const double s = m->speed_m_s[i];
        for (size_t j = 0; j < m->n_torque; j++) {
            const double rij = r[i * m->n_torque + j], t = ax[j];
            api_push(row_r, isnan(rij) ? cJSON_CreateNull() : cJSON_CreateNumber(rij));
            api_push(row_ed, loss_or_null(v, s, t, ALLOC_ED, rij));
            api_push(row_sa, loss_or_null(v, s, t, ALLOC_SA, rij));
            api_push(row_ica, loss_or_null(v, s, t, ALLOC_ICA, rij));
        }
        api_push(rr, row_r);
        api_push(ed, row_ed);
        api_push(sa, row_sa);
        api_push(ica, row_ica);
    }
    return o;
}

static cJSON *tau_sw_json(const alloc_map *m, bool braking)
{
    cJSON *o = cJSON_CreateObject();
    api_put_cs(o, "speed_kmh", numbers(m->speed_m_s, m->n_speed, 3.6));
    api_put_cs(o, "side_torque_nm",
               numbers(braking ? m->tau_sw_braking_nm : m->tau_sw_traction_nm, m->n_speed, 1.0));
    cJSON *reg = api_add_array(o, "regime");
    const int *rg = braking ? m->regime_braking : m->regime_traction;
    for (size_t i = 0; i < m->n_speed; i++)
        api_push(reg, cJSON_CreateString(regime_name(rg[i])));
    return o;
}

cJSON *api_map_run(const api_spec *s, api_error *err)
{
    api_alloc a;
    if (api_alloc_init(s, &a, err))
        return NULL;
    ev_err e;
    alloc_map *m = alloc_map_create(&a.vehicle, API_MAP_N_SPEED, API_MAP_N_TORQUE, &e);
    if (!m) {
        api_alloc_cleanup(&a);
        api_fail_core(err, "", &e);
        return NULL;
    }
    cJSON *out = api_map_json(s, &a, m);
    alloc_map_free(m);
    api_alloc_cleanup(&a);
    return out;
}

cJSON *api_map_json(const api_spec *s, const api_alloc *models, const alloc_map *m)
{
    const api_alloc a = *models;
    cJSON *out = cJSON_CreateObject();
    char key[65];
    api_map_key(s, key);
    api_add_string(out, "key", key);
    const bool single = !a.dt[0] || !a.dt[1];
    api_add_bool(out, "single_axle", single);
    api_add_string(out, "primary_axle", api_axle_name(a.vehicle.primary));
    if (single)
        api_add_string(out, "note", "one driven axle: r is fixed, every strategy is the same");
    api_put_cs(out, "tau_sw", tau_sw_json(m, false));
    cJSON *tr = map_half(&a.vehicle, m, false), *br = map_half(&a.vehicle, m, true);
    api_put_cs(br, "tau_sw", tau_sw_json(m, true));
    api_put_cs(tr, "single_axle_line_nm", numbers(m->single_traction_nm, m->n_speed, 1.0));
    api_put_cs(br, "single_axle_line_nm", numbers(m->single_braking_nm, m->n_speed, 1.0));
    api_put_cs(out, "traction", tr);
    api_put_cs(out, "braking", br);
    api_put_cs(out, "spec", api_spec_resolved(s, a.vehicle.primary));
    return out;
}

cJSON *api_spec_resolved(const api_spec *s, alloc_axle_id primary)
{
    /* its text as a raw node: the spec printed with the resolved axle in place, where a copy of
     * the tree built, printed and freed with every answer was 3 % of a batch line's work */
    const cJSON *pa = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(s->normalized, "options"), "primary_axle");
    if (pa && cJSON_IsString(pa)) {
        const cJSON with = {.type = cJSON_String, .valuestring = (char *)api_axle_name(primary)};
        char *text = api_json_print_with(s->normalized, pa, &with);
        const bool printed = text != NULL;
        cJSON *raw = printed ? cJSON_CreateRaw(text) : NULL; /* through the counted allocator */
        free(text);
        if (printed) /* else (no memory) the copy below, whose failure is counted */
            return raw;
    }
    cJSON *n = cJSON_Duplicate(s->normalized, 1);
    api_replace(cJSON_GetObjectItemCaseSensitive(n, "options"), "primary_axle",
                cJSON_CreateString(api_axle_name(primary)));
    return n;
}
