/*
 * api_json.c - the one JSON printer of every output (CLI, daemon, stored jobs): cJSON's
 * unformatted form, but each number in its shortest round-trip form (0.288 stays 0.288, where
 * cJSON goes from 15 straight to 17 digits and prints 0.28800000000000001 for some values).
 * Thread-safety: reentrant.
 */
#include "api_dtoa.h"
#include "api_error.h"

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct out_buf {
    char *s;
    size_t len, cap;
    bool failed;
    const cJSON *target, *with; /* printed: with's value in target's place (api_json_print_with) */
} out_buf;

static void put(out_buf *b, const char *s, size_t n)
{
    if (b->failed)
        return;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 16384; /* a simulation's answer: a few reallocations */
        while (cap < b->len + n + 1)
            cap *= 2;
        char *t = realloc(b->s, cap);
        if (!t) {
            b->failed = true;
            return;
        }
        b->s = t;
        b->cap = cap;
    }
    memcpy(b->s + b->len, s, n);
    b->len += n;
    b->s[b->len] = '\0';
}

/* digits[0..n) (no point) with decimal exponent x (the value is d.ddd x 10^x), written the way
 * printf's %.{precision}g writes them: fixed when -4 <= x < precision, else d.ddde+XX; trailing
 * zeros dropped. */
static size_t format_g(bool neg, const char *digits, int n, int x, int precision, char out[32])
{
    while (n > 1 && digits[n - 1] == '0')
        n--;
    char *o = out;
    if (neg)
        *o++ = '-';
    if (x < -4 || x >= precision) {
        *o++ = digits[0];
        if (n > 1) {
            *o++ = '.';
            memcpy(o, digits + 1, (size_t)n - 1);
            o += n - 1;
        }
        const int ax = x < 0 ? -x : x; /* at most 324 */
        *o++ = 'e';
        *o++ = x < 0 ? '-' : '+';
        if (ax >= 100)
            *o++ = (char)('0' + ax / 100);
        *o++ = (char)('0' + ax / 10 % 10);
        *o++ = (char)('0' + ax % 10);
    } else if (x < 0) {
        *o++ = '0';
        *o++ = '.';
        for (int k = 0; k < -x - 1; k++)
            *o++ = '0';
        memcpy(o, digits, (size_t)n);
        o += n;
    } else {
        for (int k = 0; k <= x; k++)
            *o++ = k < n ? digits[k] : '0';
        if (n > x + 1) {
            *o++ = '.';
            memcpy(o, digits + x + 1, (size_t)(n - x - 1));
            o += n - x - 1;
        }
    }
    *o = '\0';
    return (size_t)(o - out);
}

/* The fewest significant digits (up to 17) that read back as the same double, written as the
 * first of %.15g, %.16g and %.17g that reads back writes them. The digits come from
 * double-conversion's shortest mode (api_dtoa.cc), the nearest of the shortest: the same digits
 * as that first printf for normal doubles whose neighbours are evenly spaced. printf decides
 * where they may not be: subnormals (their 15 digits may read back while fewer are the
 * shortest) and 16 digits found for a power of two (its lower neighbour is nearer, so the
 * nearest 16 digits may not read back). */
/* An integer below 1e15 in magnitude: written as its digits (%lld). */
static bool is_small_integer(double d)
{
    return fabs(d) < 1e15 && d == (double)(long long)d;
}

static size_t format_number(double d, char out[32])
{
    if (!isfinite(d) || d == 0.0) { /* the commonest number of an answer (empty bins) is 0 */
        const char *w = !isfinite(d) ? "null" : signbit(d) ? "-0" : "0";
        const size_t n = strlen(w);
        memcpy(out, w, n + 1);
        return n;
    }
    if (is_small_integer(d)) { /* its digits, as %lld */
        unsigned long long v = (unsigned long long)(d < 0.0 ? -d : d);
        char rev[20];
        size_t k = 0, n = 0;
        do {
            rev[k++] = (char)('0' + v % 10);
            v /= 10;
        } while (v);
        if (d < 0.0)
            out[n++] = '-';
        while (k)
            out[n++] = rev[--k];
        out[n] = '\0';
        return n;
    }
    char dig[18];
    int point = 0;
    const int n = api_dtoa_shortest(d, dig, &point);
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    const bool subnormal = fabs(d) < DBL_MIN;
    if (!subnormal && (n != 16 || (bits & ((UINT64_C(1) << 52) - 1)) != 0))
        return format_g(signbit(d), dig, n, point - 1, n < 15 ? 15 : n, out);
    for (int p = 15; p < 17; p++) {
        const int len = snprintf(out, 32, "%.*g", p, d);
        if (strtod(out, NULL) == d)
            return (size_t)len;
    }
    return (size_t)snprintf(out, 32, "%.17g", d);
}

/* The fractional numbers this thread printed last, by their bits (direct-mapped; 0: empty, as
 * 0.0, integers and non-finite numbers, quick to write, never come here): an answer repeats
 * its spec's numbers, a preset's the same in every line of a batch and every answer of a
 * daemon, and copying their text is a fraction of finding their shortest digits again. */
#define NUMBER_MEMO_N 512
static _Thread_local struct {
    uint64_t bits;
    uint8_t len;
    char text[32]; /* a number's text is at most 24 characters and its NUL */
} number_memo[NUMBER_MEMO_N];

size_t api_json_number(double d, char out[32])
{
    if (!isfinite(d) || d == 0.0 || is_small_integer(d))
        return format_number(d, out);
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    const size_t slot = (size_t)((bits * UINT64_C(0x9E3779B97F4A7C15)) >> 55); /* 9 bits */
    if (number_memo[slot].bits == bits) {
        memcpy(out, number_memo[slot].text, 32);
        return number_memo[slot].len;
    }
    const size_t n = format_number(d, out);
    number_memo[slot].bits = bits;
    number_memo[slot].len = (uint8_t)n;
    memcpy(number_memo[slot].text, out, n + 1);
    return n;
}

static void put_string(out_buf *b, const char *s)
{
    put(b, "\"", 1);
    const char *run = s;
    for (; *s; s++) {
        const unsigned char c = (unsigned char)*s;
        if (c >= 0x20 && c != '"' && c != '\\')
            continue;
        put(b, run, (size_t)(s - run));
        char esc[8];
        switch (c) {
        case '"':
            put(b, "\\\"", 2);
            break;
        case '\\':
            put(b, "\\\\", 2);
            break;
        case '\b':
            put(b, "\\b", 2);
            break;
        case '\f':
            put(b, "\\f", 2);
            break;
        case '\n':
            put(b, "\\n", 2);
            break;
        case '\r':
            put(b, "\\r", 2);
            break;
        case '\t':
            put(b, "\\t", 2);
            break;
        default:
            put(b, esc, (size_t)snprintf(esc, sizeof esc, "\\u%04x", c));
            break;
        }
        run = s + 1;
    }
    put(b, run, (size_t)(s - run));
    put(b, "\"", 1);
}

static void put_value(out_buf *b, const cJSON *v, int depth)
{
    if (depth > 1000) { /* deeper than any answer; cJSON's own parse limit is 1000 */
        b->failed = true;
        return;
    }
    char num[32];
    switch (v->type & 0xFF) {
    case cJSON_False:
        put(b, "false", 5);
        break;
    case cJSON_True:
        put(b, "true", 4);
        break;
    case cJSON_NULL:
        put(b, "null", 4);
        break;
    case cJSON_Number:
        put(b, num, api_json_number(v->valuedouble, num));
        break;
    case cJSON_String:
        put_string(b, v->valuestring ? v->valuestring : "");
        break;
    case cJSON_Raw:
        if (v->valuestring)
            put(b, v->valuestring, strlen(v->valuestring));
        else
            b->failed = true;
        break;
    case cJSON_Array:
    case cJSON_Object: {
        const bool obj = (v->type & 0xFF) == cJSON_Object;
        put(b, obj ? "{" : "[", 1);
        for (const cJSON *c = v->child; c; c = c->next) {
            if (c != v->child)
                put(b, ",", 1);
            if (obj) {
                put_string(b, c->string ? c->string : "");
                put(b, ":", 1);
            }
            put_value(b, c == b->target ? b->with : c, depth + 1);
        }
        put(b, obj ? "}" : "]", 1);
        break;
    }
    default:
        b->failed = true;
        break;
    }
}

cJSON *api_json_numbers(const double *v, size_t n, size_t cols)
{
    const size_t rows = cols > 0 ? n / cols : 0;
    char *text = cJSON_malloc(32 * n + 2 * rows + 3); /* a number, its comma: <= 32 */
    cJSON *raw = text ? cJSON_CreateRaw("") : NULL;
    if (!raw) {
        cJSON_free(text);
        return NULL;
    }
    char *o = text;
    *o++ = '[';
    for (size_t k = 0; k < n; k++) {
        const bool row_start = cols > 0 && k % cols == 0;
        if (k > 0 && (cols == 0 || !row_start))
            *o++ = ',';
        if (row_start)
            o += k > 0 ? (memcpy(o, "],[", 3), 3) : (*o = '[', 1);
        o += api_json_number(v[k], o);
    }
    if (rows > 0)
        *o++ = ']';
    *o++ = ']';
    *o = '\0';
    cJSON_free(raw->valuestring);
    raw->valuestring = text;
    return raw;
}

char *api_json_print(const cJSON *item)
{
    return api_json_print_with(item, NULL, NULL);
}

char *api_json_print_with(const cJSON *item, const cJSON *target, const cJSON *with)
{
    if (!item)
        return NULL;
    out_buf b = {.target = target, .with = with};
    put_value(&b, item, 0);
    if (b.failed) {
        free(b.s);
        return NULL;
    }
    return b.s;
}
