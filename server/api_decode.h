/*
 * api_decode.h - internal: a table-driven JSON object decoder. Each object kind is an
 * api_odesc listing its fields (type, bounds, default, unit, description); decoding checks
 * unknown and duplicate keys, types, finiteness and bounds, writes the C struct, and builds
 * the normalised object with every default filled in. The same tables produce the JSON
 * Schema, so the schema cannot drift from the decoder.
 * Thread-safety: tables are immutable; decoding is reentrant.
 */
#ifndef API_DECODE_H
#define API_DECODE_H

#include "api_error.h"

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stddef.h>

typedef enum api_ftype {
    API_F_NUM,    /* double; NaN stored for null when nullable */
    API_F_INT,    /* int */
    API_F_BOOL,   /* bool */
    API_F_ENUM,   /* int index into enums */
    API_F_STR,    /* char[64] */
    API_F_OBJ,    /* nested object (sub); bool at flag_off tells presence when nullable */
    API_F_SPECIAL /* custom decoder */
} api_ftype;

struct api_odesc;

/* Custom field decoder: item is NULL when the key is absent. Writes *norm_out (a new item,
 * or NULL to leave the key out of the normalised object). Returns 0 or -1 with err set. */
typedef int (*api_special_fn)(const cJSON *item, void *member, const char *path, cJSON **norm_out,
                              api_error *err);

typedef struct api_fdesc {
    const char *name;
    api_ftype type;
    size_t off;                  /* offset of the member in the destination struct */
    bool required;               /* no default */
    bool nullable;               /* null accepted (NaN / absent object) */
    double def;                  /* default for NUM, INT, BOOL (0/1), ENUM (index) */
    double lo, hi;               /* bounds for NUM and INT */
    bool lo_open, hi_open;       /* exclusive bounds */
    const char *const *enums;    /* NULL-terminated names for ENUM (for SPECIAL: an array of
                                    them, default all, in the schema) */
    const struct api_odesc *sub; /* OBJ */
    size_t flag_off;             /* OBJ nullable: offset of a bool "present" */
    api_special_fn special;      /* SPECIAL */
    const char *schema;          /* SPECIAL: JSON Schema text of the field */
    const char *desc;            /* description with unit, for the schema */
} api_fdesc;

typedef struct api_variant {
    const char *tag; /* value of the tag key */
    const api_fdesc *fields;
    size_t n_fields;
} api_variant;

/* Cross-field checks and derived defaults after the fields are decoded; may edit norm. */
typedef int (*api_check_fn)(void *dst, const char *path, cJSON *norm, api_error *err);

/* The most fields an object (or a variant) may have: its keys are matched to them in one pass
 * (api_decode_object). */
#define API_FIELDS_MAX 64

typedef struct api_odesc {
    const char *name;        /* for messages and schema titles */
    const api_fdesc *fields; /* plain object; or NULL with variants; at most API_FIELDS_MAX */
    size_t n_fields;
    const char *tag; /* variant objects: the tag key ("model") */
    size_t tag_off;  /* int member receiving the variant index */
    const api_variant *variants;
    size_t n_variants;
    int default_variant; /* used when the tag key is absent; -1: required */
    api_check_fn check;
    const char *desc;
} api_odesc;

/* Decode obj (NULL: treated as {} if every field has a default) into dst. */
int api_decode_object(const cJSON *obj, const api_odesc *d, void *dst, const char *path,
                      cJSON **norm_out, api_error *err);

/* JSON Pointer of path + "/" + key with ~ and / escaped, into buf of cap bytes. */
const char *api_path_join(char *buf, size_t cap, const char *path, const char *key);
/* Index variant: path + "/" + index. */
const char *api_path_index(char *buf, size_t cap, const char *path, size_t index);

/* Short text of a JSON value for messages (at most 48 chars, "..." when cut). */
const char *api_value_repr(const cJSON *item, char *buf, size_t cap);

/* A finite number, or -1 with a message naming path and value. */
int api_get_number(const cJSON *item, const char *path, double lo, double hi, double *out,
                   api_error *err);

/* JSON Schema of an object kind. Ownership: new cJSON. */
cJSON *api_odesc_schema(const api_odesc *d);

#endif
