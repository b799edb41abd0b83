/* Option handling shared by the commands (declared in app/commands.h). */
#include "commands.h"
#include "par/par.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int hf_cli_make_dirs(const char *dir)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", dir);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(buf, 0777) && errno != EEXIST)
            return -1;
        *p = '/';
    }
    if (mkdir(buf, 0777) && errno != EEXIST)
        return -1;
    return 0;
}


int hf_cli_common_option(hf_cli_config *cc, int argc, char **argv, int *i)
{
    const char *a = argv[*i];
    if (!strcmp(a, "--set") || !strcmp(a, "-s")) {
        if (*i + 1 >= argc) {
            fprintf(stderr, "error: %s needs an argument section.key=value\n", a);
            return -1;
        }
        if (cc->n_sets >= 256) {
            fprintf(stderr, "error: more than 256 --set options\n");
            return -1;
        }
        cc->sets[cc->n_sets++] = argv[++*i];
        return 1;
    }
    if (!strncmp(a, "--set=", 6)) {
        if (cc->n_sets >= 256) {
            fprintf(stderr, "error: more than 256 --set options\n");
            return -1;
        }
        cc->sets[cc->n_sets++] = a + 6;
        return 1;
    }
    if (!strcmp(a, "--scale")) {
        if (*i + 1 >= argc) {
            fprintf(stderr, "error: --scale needs a number\n");
            return -1;
        }
        cc->scale = argv[++*i];
        return 1;
    }
    if (!strncmp(a, "--scale=", 8)) {
        cc->scale = a + 8;
        return 1;
    }
    if (a[0] != '-' && !cc->file) {
        cc->file = a;
        return 1;
    }
    return 0;
}

int hf_cli_load(const hf_cli_config *cc, hf_config *cfg)
{
    return hf_cli_load_case(cc, cfg, NULL);
}

extern const char hf_default_case_ini[];

int hf_cli_load_case(const hf_cli_config *cc, hf_config *cfg, const char *no_file)
{
    hf_diag diag;
    hf_diag_init(&diag);
    hf_config_init(cfg);
    if (cc->file)
        hf_config_load_file(cfg, cc->file, &diag);
    else if (no_file && !strcmp(no_file, "default"))
        hf_config_load_text(cfg, "examples/default.ini (built in)", hf_default_case_ini, &diag);
    for (int i = 0; i < cc->n_sets; i++)
        hf_config_set(cfg, cc->sets[i], "--set", &diag);
    if (cc->scale) {
        char buf[300];
        snprintf(buf, sizeof buf, "run.scale=%s", cc->scale);
        hf_config_set(cfg, buf, "--scale", &diag);
    }
    if (!diag.n_errors)
        hf_config_validate(cfg, &diag);
    /* on several MPI ranks every rank reads the same input: rank 0 speaks for all */
    if (diag.text && hf_par_rank() == 0)
        fputs(diag.text, stderr);
    int bad = diag.n_errors > 0;
    hf_diag_free(&diag);
    return bad ? 2 : 0;
}


double hf_cli_json_number(const char *text, const char *key)
{
    char pat[128];
    snprintf(pat, sizeof pat, "\"%s\": ", key);
    const char *p = strstr(text, pat);
    if (!p)
        return NAN;
    p += strlen(pat);
    if (!strncmp(p, "null", 4))
        return NAN;
    return strtod(p, NULL);
}

char *hf_cli_read_text(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)(n > 0 ? n : 0) + 1);
    if (t) {
        size_t got = fread(t, 1, (size_t)(n > 0 ? n : 0), f);
        t[got] = '\0';
    }
    fclose(f);
    return t;
}
