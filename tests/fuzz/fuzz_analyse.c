/*
 * Fuzz target: `hopperflow analyse DIR` (app/cmd_analyse.c), which reads DIR/timeseries.csv
 * and three numbers of DIR/summary.json.
 * Input: the timeseries.csv text, then optionally a NUL byte and the summary.json text (else
 * a hopper run's: d = 0.1 m, rho = 2700 kg/m^3, min_bed_height = 0.1 m). Each input is
 * analysed through the plane (--json) and through the outlet.
 * Checks beyond the sanitizers: the exit status is 0 or 2 (1 is for out of memory only, which
 * the fuzzer's allocation limit reports by itself).
 */
#include "fuzz_common.h"

#include "commands.h"

static char dir[4096];
static char csv_path[4200], json_path[4200];

static const char default_summary[] =
    "{\n  \"particle_diameter\": 0.1,\n  \"particle_density\": 2700,\n"
    "  \"min_bed_height\": 0.1\n}\n";

static void cleanup(void)
{
    unlink(csv_path);
    unlink(json_path);
    rmdir(dir);
}

static void put_file(const char *p, const void *data, size_t n)
{
    FILE *f = fopen(p, "wb");
    if (!f || (n && fwrite(data, 1, n, f) != n) || fclose(f) != 0) {
        perror(p);
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!dir[0]) {
        const char *tmp = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
        snprintf(dir, sizeof dir, "%s/hf_fuzz_analyse_XXXXXX", tmp);
        if (!mkdtemp(dir))
            abort();
        snprintf(csv_path, sizeof csv_path, "%s/timeseries.csv", dir);
        snprintf(json_path, sizeof json_path, "%s/summary.json", dir);
        atexit(cleanup);
    }
    const uint8_t *nul = memchr(data, 0, size);
    const size_t csv_len = nul ? (size_t)(nul - data) : size;
    put_file(csv_path, data, csv_len);
    if (nul)
        put_file(json_path, nul + 1, size - csv_len - 1);
    else
        put_file(json_path, default_summary, sizeof default_summary - 1);
    char *args[2][5] = {{"analyse", dir, "--json", NULL, NULL},
                        {"analyse", dir, "--series", "outlet", NULL}};
    for (int k = 0; k < 2; k++) {
        const int rc = hf_cmd_analyse(k ? 4 : 3, args[k]);
        if (rc != 0 && rc != 2) {
            fprintf(stderr, "fuzz_analyse: exit status %d, expected 0 or 2\n", rc);
            abort();
        }
    }
    fflush(stdout);
    return 0;
}
