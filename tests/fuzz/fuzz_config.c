/*
 * Fuzz target: the configuration as `hopperflow run FILE [--set s.k=v]... [--scale S]` reads
 * it (app/cli.c: hf_cli_common_option, hf_cli_load; src/core/config.c: the INI reader, the
 * value parsers, --set, the cross-key validation).
 *
 * Input: INI text, then optionally a NUL byte and command-line words separated by NUL bytes
 * (for instance "--set\0hopper.diameter=2\0--scale=0.5"), given after FILE.
 * Checks beyond the sanitizers: the exit status is 0 or 2, and an accepted configuration
 * printed (hf_config_print, as `hopperflow config` and the run's config.ini) reads back
 * without error to the same values.
 */
#include "fuzz_common.h"

#include "commands.h"
#include "core/config_table.h"
#include "hopperflow.h"

static int ini_fd = -1;
static char ini_path[64];
static hf_config cfg, back;

static void check_round_trip(void)
{
    char *text = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&text, &len);
    if (!m)
        abort();
    hf_config_print(&cfg, m);
    fclose(m);
    hf_diag d;
    hf_diag_init(&d);
    hf_config_init(&back);
    hf_status st = hf_config_load_text(&back, "printed", text, &d);
    if (st != HF_OK || d.n_errors) {
        fprintf(stderr, "fuzz_config: the printed configuration does not read back:\n%s\n%s",
                d.text ? d.text : "", text);
        abort();
    }
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        char a[HF_CONFIG_STR + 64], b[HF_CONFIG_STR + 64];
        hf_cfg_format_value(&cfg, &hf_cfg_keys[i], a, sizeof a);
        hf_cfg_format_value(&back, &hf_cfg_keys[i], b, sizeof b);
        if (strcmp(a, b)) {
            fprintf(stderr, "fuzz_config: %s.%s = '%s' printed, '%s' read back\n",
                    hf_cfg_keys[i].section, hf_cfg_keys[i].key, a, b);
            abort();
        }
    }
    hf_diag_free(&d);
    free(text);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (ini_fd < 0)
        ini_fd = hf_fuzz_memfd("fuzz.ini", ini_path, sizeof ini_path);
    const uint8_t *nul = memchr(data, 0, size);
    const size_t ini_len = nul ? (size_t)(nul - data) : size;
    hf_fuzz_put(ini_fd, data, ini_len);

    /* the words after the INI text, NUL-terminated in a copy */
    const size_t rest = nul ? size - ini_len - 1 : 0;
    char *words = malloc(rest + 1);
    if (!words)
        abort();
    if (rest)
        memcpy(words, nul + 1, rest);
    words[rest] = '\0';
    enum { MAX_ARGS = 300 };
    char *argv[MAX_ARGS + 3];
    int argc = 0;
    argv[argc++] = "run";
    argv[argc++] = ini_path;
    for (char *p = words; argc < MAX_ARGS + 2 && p <= words + rest; p += strlen(p) + 1)
        argv[argc++] = p;
    argv[argc] = NULL;

    hf_cli_config cc;
    memset(&cc, 0, sizeof cc);
    int rc = 0;
    for (int i = 1; i < argc && !rc; i++)
        if (hf_cli_common_option(&cc, argc, argv, &i) < 0)
            rc = 2;
    if (!rc)
        rc = hf_cli_load(&cc, &cfg);
    if (rc != 0 && rc != 2) {
        fprintf(stderr, "fuzz_config: exit status %d, expected 0 or 2\n", rc);
        abort();
    }
    /* a string value (particles.file, up to 255 characters from --set) too long for a line
     * of the INI reader (199 characters) cannot be printed so that it reads back */
    if (rc == 0 && strlen(cfg.particles.file) < 190)
        check_round_trip();
    free(words);
    return 0;
}
