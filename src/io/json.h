/* Internal: a small streaming JSON writer (summary files, --json output). Numbers are written
 * with 17 significant digits so that they read back exactly; non-finite numbers as null. */
#ifndef HF_JSON_H
#define HF_JSON_H

#include <stdio.h>

#define HF_JSON_MAX_DEPTH 16

typedef struct hf_json {
    FILE *f;                          /* destination */
    int depth;                        /* current nesting depth */
    int count[HF_JSON_MAX_DEPTH];     /* members written at each depth */
} hf_json;

void hf_json_init(hf_json *j, FILE *f);
/* key is NULL for array elements and for the top level. */
void hf_json_begin_object(hf_json *j, const char *key);
void hf_json_end_object(hf_json *j);
void hf_json_begin_array(hf_json *j, const char *key);
void hf_json_end_array(hf_json *j);
void hf_json_number(hf_json *j, const char *key, double v);
void hf_json_int(hf_json *j, const char *key, long long v);
void hf_json_string(hf_json *j, const char *key, const char *s);
void hf_json_bool(hf_json *j, const char *key, int v);
/* End the top-level object, end the line and close the file: 0, or -1 when anything written
 * to it failed. */
int hf_json_finish(hf_json *j);

#endif
