/* Internal: the configuration key table (src/core/config.c) and helpers the CLI and the
 * tests use. Not part of the public API. */
#ifndef HF_CONFIG_TABLE_H
#define HF_CONFIG_TABLE_H

#include "hopperflow.h"

#include <stddef.h>

typedef enum hf_cfg_type {
    HF_CFG_REAL,      /* double */
    HF_CFG_VEC3,      /* double[3]: three numbers "x y z", each in the range */
    HF_CFG_GRAVITY,   /* double[3]: three numbers, or one >= 0 (magnitude along -z) */
    HF_CFG_STRING,    /* char[HF_CONFIG_STR] */
    HF_CFG_ENUM,      /* int: index of the value in choices (blank-separated names) */
    HF_CFG_FACES,     /* unsigned: mask of the faces named (choices), or "none" */
    HF_CFG_REAL_AUTO, /* double: "auto" (stored as 0) or a number in the range */
    HF_CFG_LIST       /* hf_real_list: up to HF_CONFIG_LIST_MAX numbers, each in the range;
                         empty text: none */
} hf_cfg_type;

enum {
    HF_CFG_LENGTH = 1u << 0,   /* multiplied by run.scale */
    HF_CFG_OPTIONAL = 1u << 1, /* no default value; derived when not given */
    HF_CFG_PATH = 1u << 2,     /* string: a file name, relative to the file that sets it */
};

typedef struct hf_cfg_key {
    const char *section;  /* INI section */
    const char *key;      /* key within the section */
    hf_cfg_type type;     /* value type */
    size_t offset;        /* offset of the field in hf_config */
    const char *def;      /* default as text (NULL: optional, derived) */
    const char *unit;     /* SI unit ("" for none) */
    double lo, hi;        /* allowed range */
    int lo_incl, hi_incl; /* whether the bounds are allowed */
    unsigned flags;       /* HF_CFG_* */
    const char *doc;      /* one-line description */
    const char *choices;  /* ENUM, FACES: the allowed names, blank-separated; else NULL */
} hf_cfg_key;

extern const hf_cfg_key hf_cfg_keys[];
extern const size_t hf_cfg_n_keys;

const hf_cfg_key *hf_cfg_find(const char *section, const char *key);
void hf_cfg_range_text(const hf_cfg_key *k, char *buf, size_t n);
int hf_cfg_parse_real(const char *s, double *out);
void hf_cfg_format_real(double v, char *buf, size_t n);
/* The value of key k in cfg as INI text (valid input again). */
void hf_cfg_format_value(const hf_config *cfg, const hf_cfg_key *k, char *buf, size_t n);

#endif
