/* The memory a case may plan on: the machine's physical memory (the ranks of a node share it).
 * The measured costs the cases' refusals use (docs/architecture.md, "Memory"). */
#ifndef HF_CORE_SYSMEM_H
#define HF_CORE_SYSMEM_H

#include <stdlib.h>
#include <unistd.h>

#define HF_MEM_PER_PARTICLE 850.0 /* bytes: the hopper's fill, the densest neighbour list */
#define HF_MEM_PER_GAS_CELL 1000.0 /* bytes: the gas solver's 590 measured, the coupling's
                                      and the gas checkpoint's arrays (about 300) rounded up */
#define HF_MEM_PROGRAM 20e6       /* bytes: the program itself, its buffers and libraries */

/* Physical memory in bytes; 0 when the system does not say. A test hook: HF_TEST_MEMORY=B
 * claims B bytes instead (the refusals tested without a file or grid as large as the
 * machine). */
static inline double hf_physical_memory(void)
{
    const char *e = getenv("HF_TEST_MEMORY");
    if (e && atof(e) > 0.0) return atof(e);
    const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
    return pages > 0 && size > 0 ? (double)pages * (double)size : 0.0;
}

/* 1 when need bytes exceed the physical memory, which *have then holds (a memory the system
 * does not report never refuses). */
static inline int hf_memory_exceeds(double need, double *have)
{
    *have = hf_physical_memory();
    return *have > 0.0 && need > *have;
}

#endif
