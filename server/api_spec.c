/*
 * api_spec.c - the spec's entry points: parse JSON (with line and column on errors), refuse
 * duplicate keys, resolve presets, decode through the field tables, free (DESIGN.md "The
 * spec"). The tables are api_spec_fields.c's, the presets api_presets.c's, the conversion to
 * core structs api_model.c's.
 * Thread-safety: reentrant.
 */
#include "api_spec.h"

#include "api_decode.h"
#include "api_powertrain.h"
#include "api_presets.h"
#include "api_spec_impl.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

bool api_spec_needs_map(const api_spec *s)
{
    for (size_t i = 0; i < s->strategies.n; i++)
        if (alloc_strategy_needs_map(s->strategies.v[i]))
            return true;
    return false;
}

/* ---------- entry points ---------- */

/* A byte JSON forbids raw anywhere: a control character other than tab, CR and LF. */
static bool raw_control(char c)
{
    return (unsigned char)c < 0x20 && c != '\t' && c != '\r' && c != '\n';
}

/* Length of a valid UTF-8 sequence at s (no overlongs, surrogates or code points beyond
 * U+10FFFF), or 0. */
static size_t utf8_seq(const unsigned char *s)
{
    if (s[0] < 0x80)
        return 1;
    size_t n = s[0] >= 0xF0 && s[0] <= 0xF4  ? 4
               : s[0] >= 0xE0                ? 3
               : s[0] >= 0xC2 && s[0] < 0xE0 ? 2
                                             : 0;
    if (n == 0 || (n == 3 && s[0] > 0xEF))
        return 0;
    for (size_t k = 1; k < n; k++)
        if ((s[k] & 0xC0) != 0x80)
            return 0;
    if ((n == 3 && s[0] == 0xE0 && s[1] < 0xA0) || (n == 3 && s[0] == 0xED && s[1] >= 0xA0) ||
        (n == 4 && s[0] == 0xF0 && s[1] < 0x90) || (n == 4 && s[0] == 0xF4 && s[1] >= 0x90))
        return 0;
    return n;
}

/* What is wrong with a key or string: "" if nothing; the marker U+FFFF stands for an escaped
 * NUL (api_json_parse replaces \u0000 by it before parsing). */
static const char *bad_text(const char *t)
{
    for (const unsigned char *s = (const unsigned char *)t; *s;) {
        const size_t n = utf8_seq(s);
        if (n == 0)
            return "is not valid UTF-8";
        if (n == 3 && s[0] == 0xEF && s[1] == 0xBF && s[2] == 0xBF)
            return "holds an escaped NUL (\\u0000) or U+FFFF";
        s += n;
    }
    return "";
}

/* The first key or string of the tree that bad_text() refuses: 0, or -1 with err at its path. */
static int check_texts(const cJSON *node, const char *path, api_error *err)
{
    size_t index = 0;
    for (const cJSON *c = node->child; c; c = c->next, index++) {
        char p[256];
        if (cJSON_IsObject(node))
            api_path_join(p, sizeof p, path, c->string);
        else
            api_path_index(p, sizeof p, path, index);
        const char *key_why = cJSON_IsObject(node) ? bad_text(c->string) : "";
        if (key_why[0]) /* the key itself cannot be echoed: name its object */
            return api_fail(err, API_E_BAD_JSON, path, "%s: a key %s; refused",
                            path[0] ? path : "the document", key_why);
        const char *why = cJSON_IsString(c) ? bad_text(c->valuestring) : "";
        if (why[0])
            return api_fail(err, API_E_BAD_JSON, p, "%s: the string %s; refused", p, why);
        if ((cJSON_IsObject(c) || cJSON_IsArray(c)) && check_texts(c, p, err))
            return -1;
    }
    return 0;
}

/* Escaped NULs (\u0000 inside a string) replaced in a copy by \uffff, so that the parsed tree
 * shows where they were; NULL when there is none (or no memory: then the text is parsed as it
 * is, and a NUL would cut its string short, which the decoder then refuses). */
static char *mark_escaped_nul(const char *text, size_t len)
{
    char *copy = NULL;
    bool in_string = false;
    for (size_t i = 0; i < len; i++) {
        if (!in_string) {
            in_string = text[i] == '"';
            continue;
        }
        if (text[i] == '"') {
            in_string = false;
            continue;
        }
        if (text[i] != '\\' || i + 1 >= len)
            continue;
        if (text[i + 1] == 'u' && i + 5 < len && !strncmp(text + i + 2, "0000", 4)) {
            if (!copy) { /* the first one: copy the whole text, then mark as we go */
                copy = malloc(len + 1);
                if (!copy)
                    return NULL;
                memcpy(copy, text, len);
                copy[len] = '\0';
            }
            memcpy(copy + i + 2, "ffff", 4);
        }
        i++; /* the escaped character */
    }
    return copy;
}

cJSON *api_json_parse(const char *text, size_t len, api_error *err)
{
    const char *end = NULL;
    if (len == 0)
        return api_fail(err, API_E_BAD_JSON, "", "empty body: expected a JSON object"), NULL;
    /* JSON allows no raw control character (strings must escape them); cJSON would keep a NUL
     * and cut the string there, so a body holding one is refused before it is parsed. */
    for (size_t i = 0; i < len; i++)
        if (raw_control(text[i])) {
            end = text + i;
            break;
        }
    char *marked = end ? NULL : mark_escaped_nul(text, len);
    const char *src = marked ? marked : text;
    cJSON *doc = end ? NULL : cJSON_ParseWithLengthOpts(src, len, &end, 0);
    if (end && marked)
        end = text + (end - marked); /* the same offset in the caller's text */
    free(marked);
    if (doc) {
        /* Only white space may follow the document. */
        while (end && (size_t)(end - text) < len && strchr(" \t\r\n", *end) && *end)
            end++;
        if (end && (size_t)(end - text) < len) {
            cJSON_Delete(doc);
            doc = NULL;
        }
    }
    if (doc && check_texts(doc, "", err)) {
        cJSON_Delete(doc);
        return NULL;
    }
    if (doc)
        return doc;
    size_t off = end ? (size_t)(end - text) : 0, line = 1, col = 1;
    for (size_t i = 0; i < off && i < len; i++) {
        if (text[i] == '\n') {
            line++;
            col = 1;
        } else {
            col++;
        }
    }
    if (off < len && raw_control(text[off]))
        api_fail(err, API_E_BAD_JSON, "",
                 "control character 0x%02x at line %zu, column %zu: JSON needs it escaped",
                 (unsigned char)text[off], line, col);
    else
        api_fail(err, API_E_BAD_JSON, "", "malformed JSON at line %zu, column %zu", line, col);
    return NULL;
}

void api_losses_free(api_losses *l)
{
    free(l->values);
    free(l->speed_rpm.v);
    free(l->torque_nm.v);
    free(l->idle_loss_w);
    l->values = l->speed_rpm.v = l->torque_nm.v = l->idle_loss_w = NULL;
}

void api_spec_free(api_spec *s)
{
    if (!s)
        return;
    api_losses_free(&s->front.drivetrain.motor.losses);
    api_losses_free(&s->rear.drivetrain.motor.losses);
    free(s->cycle.time_s);
    free(s->cycle.speed_m_s);
    free(s->cycle.grade_rad);
    free(s->cycle.yaw_nm);
    s->cycle.time_s = s->cycle.speed_m_s = s->cycle.grade_rad = s->cycle.yaw_nm = NULL;
    cJSON_Delete(s->normalized);
    s->normalized = NULL;
}

/* A key twice in any object of the document (before presets merge them away). */
static int reject_duplicates(const cJSON *node, const char *path, api_error *err)
{
    char p[256];
    size_t index = 0;
    for (const cJSON *c = node->child; c; c = c->next, index++) {
        const bool keyed = cJSON_IsObject(node);
        if (keyed)
            for (const cJSON *d = c->next; d; d = d->next)
                if (strcmp(c->string, d->string) == 0)
                    return api_fail(
                        err, API_E_DUPLICATE_KEY, api_path_join(p, sizeof p, path, c->string),
                        "key \"%s\" appears twice in %s", c->string, path[0] ? path : "the spec");
        if ((cJSON_IsObject(c) || cJSON_IsArray(c)) && c->child) {
            if (keyed)
                api_path_join(p, sizeof p, path, c->string);
            else
                api_path_index(p, sizeof p, path, index);
            if (reject_duplicates(c, p, err))
                return -1;
        }
    }
    return 0;
}

/* The member of doc at JSON Pointer path, or NULL. */
static const cJSON *pointer_get(const cJSON *doc, const char *path)
{
    const cJSON *at = doc;
    while (at && *path == '/') {
        char key[256];
        size_t n = 0;
        for (path++; *path && *path != '/' && n + 1 < sizeof key; path++) {
            char c = *path;
            if (c == '~' && (path[1] == '0' || path[1] == '1'))
                c = *++path == '1' ? '/' : '~';
            key[n++] = c;
        }
        key[n] = '\0';
        if (cJSON_IsArray(at)) {
            char *end = NULL;
            const long i = strtol(key, &end, 10);
            at = end != key && !*end && i >= 0 ? cJSON_GetArrayItem(at, (int)i) : NULL;
        } else {
            at = cJSON_GetObjectItemCaseSensitive(at, key);
        }
    }
    return *path ? NULL : at;
}

/* A contradiction between a field the spec gives and one it does not (a preset's value or a
 * default) is laid on the field the user wrote: peak_power_w 80 (kW meant) blames peak_power_w,
 * not the preset's continuous_power_w. */
static void blame_written_field(const cJSON *doc, api_error *err)
{
    if (!err || !err->partner[0] || pointer_get(doc, err->path))
        return;
    char other[256];
    snprintf(other, sizeof other, "%s", err->path);
    char *slash = strrchr(other, '/');
    if (!slash)
        return;
    const char *given_name = slash + 1;
    char taken[64];
    snprintf(taken, sizeof taken, "%s", given_name);
    snprintf(slash + 1, sizeof other - (size_t)(slash + 1 - other), "%s", err->partner);
    const cJSON *given = pointer_get(doc, other);
    if (!given)
        return;
    char v[64], msg[sizeof err->message + 512];
    snprintf(msg, sizeof msg,
             "%s: %s contradicts %s, which the spec does not give (it is the preset's or the "
             "default): %s",
             other, api_value_repr(given, v, sizeof v), taken, err->message);
    memcpy(err->message, msg, sizeof err->message - 1);
    err->message[sizeof err->message - 1] = '\0';
    snprintf(err->path, sizeof err->path, "%s", other);
}

/* The spec as written gives /front or /rear (a conflict with /powertrain). */
static bool gives_axles(const cJSON *doc)
{
    return cJSON_GetObjectItemCaseSensitive(doc, "front") ||
           cJSON_GetObjectItemCaseSensitive(doc, "rear");
}

/* Presets and the powertrain shorthand expanded in work (changed in place: the document as
 * written, or a copy of it), then decoded into out; 0, or -1 with err set (not yet blamed on
 * the written field) and out freed. */
static int decode_in_place(cJSON *work, api_spec *out, api_error *err)
{
    const bool user_axles = gives_axles(work);
    cJSON *norm = NULL;
    int rc = api_preset_expand(work, "spec", "", err);
    if (rc == 0)
        rc = api_powertrain_expand(work, user_axles, err);
    if (rc == 0)
        rc = api_decode_object(work, &api_spec_desc, out, "", &norm, err);
    if (rc) {
        api_spec_free(out);
        memset(out, 0, sizeof *out);
        return -1;
    }
    out->normalized = norm;
    return 0;
}

/* What a document must be before it is expanded. */
static int check_document(const cJSON *doc, api_error *err)
{
    if (!cJSON_IsObject(doc))
        return api_fail(err, API_E_WRONG_TYPE, "", "the spec must be a JSON object");
    return reject_duplicates(doc, "", err);
}

int api_spec_decode(const cJSON *doc, api_spec *out, api_error *err)
{
    memset(out, 0, sizeof *out);
    if (check_document(doc, err))
        return -1;
    cJSON *work = cJSON_Duplicate(doc, 1);
    if (!work)
        return api_fail(err, API_E_OUT_OF_MEMORY, "", "out of memory");
    const int rc = decode_in_place(work, out, err);
    cJSON_Delete(work);
    if (rc)
        blame_written_field(doc, err);
    return rc;
}

int api_spec_parse(const char *text, size_t len, api_spec *out, api_error *err)
{
    memset(out, 0, sizeof *out);
    cJSON *doc = api_json_parse(text, len, err);
    if (!doc)
        return -1;
    /* the parsed document is the parser's own: expanded in place, without a copy; an error is
     * blamed on the field as written in the text parsed again */
    int rc = check_document(doc, err);
    if (rc == 0)
        rc = decode_in_place(doc, out, err);
    cJSON_Delete(doc);
    if (rc && err && err->partner[0]) {
        api_error parse_err;
        cJSON *written = api_json_parse(text, len, &parse_err);
        if (written)
            blame_written_field(written, err);
        cJSON_Delete(written);
    }
    return rc;
}

int api_axle_drivetrains(const api_axle *a)
{
    return a->layout == API_LAYOUT_INDEPENDENT ? 2 : a->layout == API_LAYOUT_AXLE ? 1 : 0;
}
