/* The CLI's progress display and signal handling.
 *
 * On a terminal, one line rewritten in place (carriage return); otherwise (a log file, CI)
 * plain lines at most every 10 s, so logs stay readable. SIGINT, SIGTERM and SIGUSR1 set a
 * flag that the run polls: it writes a checkpoint and returns, and the command says how to
 * resume. (SIGUSR1: Open MPI's mpirun forwards it to every rank and keeps running until they
 * exit, so `kill -USR1` of mpirun stops a run on many ranks with status 0; after SIGINT or
 * SIGTERM the ranks exit 0 as well, but mpirun reports 1 for having been signalled.) */
#include "commands.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static volatile int stop_requested; /* the one global: a signal handler can reach nothing else */

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

volatile int *hf_cli_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGUSR1, &sa, NULL);
    return &stop_requested;
}

void hf_cli_format_duration(double s, char *buf, size_t n)
{
    if (!isfinite(s) || s < 0)
        snprintf(buf, n, "?");
    else if (s < 60)
        snprintf(buf, n, "%.0fs", s);
    else if (s < 3600)
        snprintf(buf, n, "%dm%02ds", (int)(s / 60), (int)fmod(s, 60));
    else
        snprintf(buf, n, "%dh%02dm", (int)(s / 3600), (int)fmod(s / 60, 60));
}

double hf_cli_parse_duration(const char *str)
{
    int a = 0, b = 0;
    char u1 = 0, u2 = 0;
    const int k = sscanf(str, "%d%c%d%c", &a, &u1, &b, &u2);
    if (k >= 2 && u1 == 's')
        return a;
    if (k == 4 && u1 == 'm' && u2 == 's')
        return 60.0 * a + b;
    if (k == 4 && u1 == 'h' && u2 == 'm')
        return 3600.0 * a + 60.0 * b;
    return -1.0;
}

void hf_cli_progress(void *user, const hf_progress_info *p)
{
    hf_cli_progress_state *st = user;
    const int tty = isatty(STDERR_FILENO);
    const int first_done = p->fraction_done >= 1.0 && !st->done;
    if ((tty ? p->fraction_done >= 1.0 : p->wall_seconds - st->last_print < 10.0) && !first_done)
        return;
    st->last_print = p->wall_seconds;
    st->done |= first_done;
    char eta[32] = "?", elapsed[32];
    if (p->fraction_done > 0.01 && p->fraction_done < 1.0)
        hf_cli_format_duration(p->wall_seconds * (1.0 - p->fraction_done) / p->fraction_done,
                               eta, sizeof eta);
    else if (p->fraction_done >= 1.0)
        snprintf(eta, sizeof eta, "0s");
    hf_cli_format_duration(p->wall_seconds, elapsed, sizeof elapsed);
    char rate[64] = "";
    if (isfinite(p->flow_rate))
        snprintf(rate, sizeof rate, "  Q %.4g kg/s%s", p->flow_rate,
                 isfinite(p->flow_rate_rel_err) ? "" : " (no error yet)");
    if (isfinite(p->flow_rate) && isfinite(p->flow_rate_rel_err))
        snprintf(rate + strlen(rate), sizeof rate - strlen(rate), " +- %.1f%%",
                 100.0 * p->flow_rate_rel_err);
    fprintf(stderr, "%s%-9s t = %.4g s  %zu particles%s  %3.0f%%  elapsed %s  ETA %s%s",
            tty ? "\r" : "", p->phase, p->sim_time, p->particles, rate,
            100.0 * p->fraction_done, elapsed, eta, tty ? "\033[K" : "\n");
    if (tty && first_done)
        fputc('\n', stderr);
    fflush(stderr);
}
