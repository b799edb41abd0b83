/* Internal: the wall clock for the timers and the progress (monotonic, seconds). */
#ifndef HF_CORE_CLOCK_H
#define HF_CORE_CLOCK_H

#include <time.h>

static inline double hf_clock_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#endif
