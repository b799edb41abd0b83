/* The CLI's commands and the option handling they share (app/ only; not library API). */
#ifndef HF_COMMANDS_H
#define HF_COMMANDS_H

#include "hopperflow.h"

/* Options common to every command: [FILE] [--set section.key=value]... [--scale S]. */
typedef struct hf_cli_config {
    const char *file;       /* configuration file, NULL for the defaults */
    const char *sets[256];  /* --set assignments in order */
    int n_sets;
    const char *scale;      /* --scale value, NULL if not given */
} hf_cli_config;

/* Consume argv[*i] (and its argument) if it is a common option or the FILE:
 * 1 consumed, 0 not ours, -1 malformed (message printed). */
int hf_cli_common_option(hf_cli_config *cc, int argc, char **argv, int *i);
/* A whole file as a NUL-terminated string (free it), NULL when it cannot be read. */
char *hf_cli_read_text(const char *path);
/* A number from our own flat summary.json ("key": value), NaN when absent or null. */
double hf_cli_json_number(const char *text, const char *key);
/* mkdir -p: 0 on success. */
int hf_cli_make_dirs(const char *dir);
/* Defaults, FILE, --set, --scale, validation; diagnostics to stderr. 0 or exit status 2. */
int hf_cli_load(const hf_cli_config *cc, hf_config *cfg);
/* The same; without FILE, no_file = "default" starts from the built-in default case
 * (examples/default.ini) instead of the library's defaults. */
int hf_cli_load_case(const hf_cli_config *cc, hf_config *cfg, const char *no_file);

/* Progress display for hf_run_control.progress (app/progress.c); user points to this. */
typedef struct hf_cli_progress_state {
    double last_print; /* wall seconds of the last line printed */
    int done;          /* the line at 100 % has been printed (a case that runs on past its
                          estimate, as a fluidised bed's last stage held to its error, then
                          prints every 10 s again, not at every call) */
} hf_cli_progress_state;
void hf_cli_progress(void *user, const hf_progress_info *info);
/* A duration as the progress lines write it: "47s", "8m41s", "1h02m"; "?" when s is negative
 * or not finite. */
void hf_cli_format_duration(double s, char *buf, size_t n);
/* The inverse of hf_cli_format_duration on the text at str (to the nearest second or minute),
 * s; -1 when str does not start with such a duration. */
double hf_cli_parse_duration(const char *str);
/* Route SIGINT and SIGTERM to a flag for hf_run_control.stop. */
volatile int *hf_cli_install_signals(void);

/* Commands implemented in other files of app/ (argv[0] is the command name). */
/* `hopperflow analyse DIR [--series plane|outlet] [--json]` (app/cmd_analyse.c). */
int hf_cmd_analyse(int argc, char **argv);
/* `hopperflow run CASE.ini [--set section.key=value]... --out DIR` (app/cmd_run.c). */
int hf_cmd_run(int argc, char **argv);
/* `hopperflow bench dem [--n N] [--steps S] [--settle S] [--threads T] [--large]
 *  [--friction MU]` (app/cmd_bench.c). */
int hf_cmd_bench(int argc, char **argv);
/* `hopperflow bench gas [FILE] [--set ...] [--scale S] [--bed FILE] [--steps N] [--threads T]`
 * (app/cmd_bench_gas.c): the hopper with gas, the time split. argv[0] is "gas". */
int hf_cmd_bench_gas(int argc, char **argv);
/* `hopperflow sweep [FILE] [--preset ...] [--scales ...] [--gas ...] [--jobs N] --out DIR`
 * (app/cmd_sweep.c). */
int hf_cmd_sweep(int argc, char **argv);

#endif
