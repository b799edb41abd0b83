/* A small streaming JSON writer; see json.h. */
#include "io/json.h"

#include <math.h>

void hf_json_init(hf_json *j, FILE *f)
{
    j->f = f;
    j->depth = 0;
    j->count[0] = 0;
}

static void write_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c == '\n')
            fputs("\\n", f);
        else if (c == '\t')
            fputs("\\t", f);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

/* Separator, newline and indentation before a member, then its key. */
static void member(hf_json *j, const char *key)
{
    if (j->depth > 0) {
        fputs(j->count[j->depth]++ ? ",\n" : "\n", j->f);
        for (int i = 0; i < j->depth; i++)
            fputs("  ", j->f);
    }
    if (key) {
        write_string(j->f, key);
        fputs(": ", j->f);
    }
}

static void open_(hf_json *j, const char *key, char c)
{
    member(j, key);
    fputc(c, j->f);
    if (j->depth + 1 < HF_JSON_MAX_DEPTH)
        j->depth++;
    j->count[j->depth] = 0;
}

static void close_(hf_json *j, char c)
{
    int had = j->count[j->depth];
    if (j->depth > 0)
        j->depth--;
    if (had) {
        fputc('\n', j->f);
        for (int i = 0; i < j->depth; i++)
            fputs("  ", j->f);
    }
    fputc(c, j->f);
    if (j->depth == 0)
        fputc('\n', j->f);
}

void hf_json_begin_object(hf_json *j, const char *key) { open_(j, key, '{'); }
void hf_json_end_object(hf_json *j) { close_(j, '}'); }
void hf_json_begin_array(hf_json *j, const char *key) { open_(j, key, '['); }
void hf_json_end_array(hf_json *j) { close_(j, ']'); }

void hf_json_number(hf_json *j, const char *key, double v)
{
    member(j, key);
    if (isfinite(v))
        fprintf(j->f, "%.17g", v);
    else
        fputs("null", j->f);
}

void hf_json_int(hf_json *j, const char *key, long long v)
{
    member(j, key);
    fprintf(j->f, "%lld", v);
}

void hf_json_string(hf_json *j, const char *key, const char *s)
{
    member(j, key);
    write_string(j->f, s);
}

void hf_json_bool(hf_json *j, const char *key, int v)
{
    member(j, key);
    fputs(v ? "true" : "false", j->f);
}

int hf_json_finish(hf_json *j)
{
    hf_json_end_object(j);
    fputc('\n', j->f);
    const int bad = ferror(j->f);
    return (fclose(j->f) != 0 || bad) ? -1 : 0;
}
