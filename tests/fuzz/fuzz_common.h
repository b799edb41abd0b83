/*
 * Shared by the libFuzzer targets of tests/fuzz: the readers take paths, so each input is
 * written to an anonymous in-memory file (memfd) and read back through /proc/self/fd/N.
 */
#ifndef HF_FUZZ_COMMON_H
#define HF_FUZZ_COMMON_H

#define _GNU_SOURCE
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A memfd named `name` (for /proc listings), its path in *path; aborts on failure. */
static inline int hf_fuzz_memfd(const char *name, char *path, size_t n)
{
    int fd = memfd_create(name, 0);
    if (fd < 0) {
        perror("memfd_create");
        abort();
    }
    snprintf(path, n, "/proc/self/fd/%d", fd);
    return fd;
}

/* Replace the memfd's contents with the n bytes at p. */
static inline void hf_fuzz_put(int fd, const void *p, size_t n)
{
    if (ftruncate(fd, 0) != 0 || (n && pwrite(fd, p, n, 0) != (ssize_t)n)) {
        perror("hf_fuzz_put");
        abort();
    }
}

/* FNV-1a 64, the checksum that ends a checkpoint (src/io/checkpoint.c). */
static inline uint64_t hf_fuzz_fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* The input with its last 8 bytes replaced by the right checksum, so that the fuzzer gets
 * past the checksum to the records (a mutation almost never keeps it valid). Returns a
 * malloc'ed copy of `size` bytes, or NULL when the input is too short to end in one. */
static inline unsigned char *hf_fuzz_fix_checksum(const uint8_t *data, size_t size)
{
    if (size < 8 + 24)
        return NULL;
    unsigned char *b = malloc(size);
    if (!b)
        abort();
    memcpy(b, data, size - 8);
    const uint64_t sum = hf_fuzz_fnv1a(b, size - 8);
    memcpy(b + size - 8, &sum, 8);
    return b;
}

#endif
