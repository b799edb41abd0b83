/*
 * Checkpoint files: a versioned container of named binary records with a checksum, written
 * atomically (temporary file in the same folder, fsync, rename, fsync of the folder), so a
 * crash at any moment leaves either the old checkpoint or the new one, never a torn file.
 *
 * Layout (little-endian as the machine writes it; a checkpoint is for restarting on the
 * machine kind that wrote it, and the header records sizeof(double) and a byte-order mark):
 *   magic "HFCKPT\0\0" (8 bytes) | u32 format version | u32 byte-order mark 0x01020304 |
 *   u64 record count | records... | u64 FNV-1a 64 checksum of everything before it
 *   record: char name[32] (NUL-padded) | u64 payload bytes | payload
 * The checksum detects truncation and corruption; it is not a defence against tampering.
 */
#include "io/checkpoint.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char MAGIC[8] = {'H', 'F', 'C', 'K', 'P', 'T', 0, 0};
#define BOM 0x01020304u

struct hf_ckpt {
    unsigned char *buf; /* the whole file image */
    size_t len, cap;
    char path[4096];
};

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

static int grow(hf_ckpt *c, size_t extra)
{
    if (c->len + extra <= c->cap)
        return 1;
    size_t cap = c->cap ? c->cap : 4096;
    while (cap < c->len + extra)
        cap *= 2;
    unsigned char *b = realloc(c->buf, cap);
    if (!b)
        return 0;
    c->buf = b;
    c->cap = cap;
    return 1;
}

static void put_raw(hf_ckpt *c, const void *p, size_t n)
{
    memcpy(c->buf + c->len, p, n);
    c->len += n;
}

#define HEADER_BYTES (8 + 4 + 4 + 8)

hf_ckpt *hf_ckpt_create(void)
{
    hf_ckpt *c = calloc(1, sizeof *c);
    if (!c || !grow(c, HEADER_BYTES)) {
        free(c);
        return NULL;
    }
    const uint32_t version = HF_CKPT_VERSION, bom = BOM;
    const uint64_t count = 0;
    put_raw(c, MAGIC, 8);
    put_raw(c, &version, 4);
    put_raw(c, &bom, 4);
    put_raw(c, &count, 8);
    return c;
}

hf_status hf_ckpt_put(hf_ckpt *c, const char *name, const void *data, size_t bytes)
{
    if (strlen(name) >= HF_CKPT_NAME_MAX)
        return HF_EINVAL;
    if (!grow(c, HF_CKPT_NAME_MAX + 8 + bytes))
        return HF_ENOMEM;
    char field[HF_CKPT_NAME_MAX] = {0};
    memcpy(field, name, strlen(name));
    const uint64_t n = bytes;
    put_raw(c, field, sizeof field);
    put_raw(c, &n, 8);
    if (bytes)
        put_raw(c, data, bytes);
    uint64_t count;
    memcpy(&count, c->buf + 16, 8);
    count++;
    memcpy(c->buf + 16, &count, 8);
    return HF_OK;
}

/* A test hook: HF_TEST_SLOW_WRITE=US sleeps US microseconds after every 64 KB written, so
 * that a test can kill a run while a checkpoint is being written (test_kill_anywhere.sh). */
static long slow_write_us(void)
{
    const char *e = getenv("HF_TEST_SLOW_WRITE");
    return e ? strtol(e, NULL, 10) : 0;
}

static int write_all(int fd, const unsigned char *p, size_t n)
{
    const long slow = slow_write_us();
    while (n) {
        const size_t chunk = slow > 0 && n > 65536 ? 65536 : n;
        ssize_t w = write(fd, p, chunk);
        if (slow > 0)
            usleep((useconds_t)slow);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return 0;
        }
        p += w;
        n -= (size_t)w;
    }
    return 1;
}

void *hf_ckpt_serialize(const hf_ckpt *c, size_t *bytes)
{
    unsigned char *b = malloc(c->len + 8);
    if (!b)
        return NULL;
    memcpy(b, c->buf, c->len);
    const uint64_t sum = fnv1a(c->buf, c->len);
    memcpy(b + c->len, &sum, 8);
    *bytes = c->len + 8;
    return b;
}

hf_status hf_ckpt_write(const hf_ckpt *c, const char *path, hf_diag *diag)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    const uint64_t sum = fnv1a(c->buf, c->len);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        hf_diag_error(diag, "%s: cannot create the checkpoint: %s", tmp, strerror(errno));
        return HF_EIO;
    }
    int ok = write_all(fd, c->buf, c->len) && write_all(fd, (const unsigned char *)&sum, 8);
    ok = ok && fsync(fd) == 0;
    ok = (close(fd) == 0) && ok;
    if (!ok || rename(tmp, path) != 0) {
        hf_diag_error(diag, "%s: cannot write the checkpoint: %s", path, strerror(errno));
        unlink(tmp);
        return HF_EIO;
    }
    /* make the rename itself durable */
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash)
        *(slash == dir ? slash + 1 : slash) = '\0';
    else
        snprintf(dir, sizeof dir, ".");
    int dfd = open(dir, O_RDONLY);
    if (dfd >= 0) {
        fsync(dfd);
        close(dfd);
    }
    return HF_OK;
}

static hf_status validate(hf_ckpt *c, hf_ckpt **out, hf_diag *diag);

hf_status hf_ckpt_read(const char *path, hf_ckpt **out, hf_diag *diag)
{
    *out = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) {
        hf_diag_error(diag, "%s: cannot open the checkpoint: %s", path, strerror(errno));
        return HF_EIO;
    }
    hf_ckpt *c = calloc(1, sizeof *c);
    if (!c) {
        fclose(f);
        return HF_ENOMEM;
    }
    snprintf(c->path, sizeof c->path, "%s", path);
    unsigned char chunk[65536];
    size_t n;
    while ((n = fread(chunk, 1, sizeof chunk, f)) > 0) {
        if (!grow(c, n)) {
            fclose(f);
            hf_ckpt_free(c);
            return HF_ENOMEM;
        }
        put_raw(c, chunk, n);
    }
    int read_error = ferror(f);
    fclose(f);
    if (read_error) {
        hf_diag_error(diag, "%s: cannot read the checkpoint", path);
        hf_ckpt_free(c);
        return HF_EIO;
    }
    return validate(c, out, diag);
}

hf_status hf_ckpt_from_memory(const void *data, size_t bytes, const char *name, hf_ckpt **out,
                              hf_diag *diag)
{
    *out = NULL;
    hf_ckpt *c = calloc(1, sizeof *c);
    if (!c || !grow(c, bytes ? bytes : 1)) {
        free(c);
        return HF_ENOMEM;
    }
    snprintf(c->path, sizeof c->path, "%s", name);
    put_raw(c, data, bytes);
    return validate(c, out, diag);
}

/* Check the image read into c (magic, version, byte order, checksum, record table); on
 * success *out = c, else c is freed. */
static hf_status validate(hf_ckpt *c, hf_ckpt **out, hf_diag *diag)
{
    const char *path = c->path;
    const char *why = NULL;
    uint32_t version = 0, bom = 0;
    if (c->len < HEADER_BYTES + 8 || memcmp(c->buf, MAGIC, 8))
        why = "not a hopperflow checkpoint (bad magic or too short)";
    else {
        memcpy(&version, c->buf + 8, 4);
        memcpy(&bom, c->buf + 12, 4);
        uint64_t stored;
        memcpy(&stored, c->buf + c->len - 8, 8);
        if (bom != BOM)
            why = "written on a machine of another byte order";
        else if (version != HF_CKPT_VERSION)
            why = "written by another checkpoint format version";
        else if (stored != fnv1a(c->buf, c->len - 8))
            why = "checksum mismatch: the file is truncated or corrupt";
    }
    if (why) {
        if (version && version != HF_CKPT_VERSION)
            hf_diag_error(diag, "%s: %s (file version %u, this program reads %u)", path, why,
                          version, HF_CKPT_VERSION);
        else
            hf_diag_error(diag, "%s: %s", path, why);
        hf_ckpt_free(c);
        return HF_ECORRUPT;
    }
    c->len -= 8; /* drop the checksum; records end here */
    /* walk the records once so that hf_ckpt_get can trust the lengths */
    uint64_t count;
    memcpy(&count, c->buf + 16, 8);
    size_t pos = HEADER_BYTES;
    for (uint64_t i = 0; i < count; i++) {
        uint64_t bytes;
        if (c->len - pos < HF_CKPT_NAME_MAX + 8) { /* fewer records than the count says */
            pos = c->len + 1;
            break;
        }
        memcpy(&bytes, c->buf + pos + HF_CKPT_NAME_MAX, 8);
        if (bytes > c->len - pos - HF_CKPT_NAME_MAX - 8) {
            pos = c->len + 1;
            break;
        }
        pos += HF_CKPT_NAME_MAX + 8 + bytes;
    }
    if (pos != c->len) {
        hf_diag_error(diag, "%s: the record table is inconsistent", path);
        hf_ckpt_free(c);
        return HF_ECORRUPT;
    }
    *out = c;
    return HF_OK;
}

hf_status hf_ckpt_get(const hf_ckpt *c, const char *name, const void **data, size_t *bytes)
{
    uint64_t count;
    memcpy(&count, c->buf + 16, 8);
    size_t pos = HEADER_BYTES;
    for (uint64_t i = 0; i < count && c->len - pos >= HF_CKPT_NAME_MAX + 8; i++) {
        uint64_t n;
        memcpy(&n, c->buf + pos + HF_CKPT_NAME_MAX, 8);
        if (n > c->len - pos - HF_CKPT_NAME_MAX - 8) /* hf_ckpt_read refuses such files */
            break;
        if (!strncmp((const char *)c->buf + pos, name, HF_CKPT_NAME_MAX)) {
            *data = c->buf + pos + HF_CKPT_NAME_MAX + 8;
            *bytes = n;
            return HF_OK;
        }
        pos += HF_CKPT_NAME_MAX + 8 + n;
    }
    *data = NULL;
    *bytes = 0;
    return HF_ECORRUPT;
}

hf_status hf_ckpt_get_exact(const hf_ckpt *c, const char *name, void *dst, size_t bytes,
                            hf_diag *diag)
{
    const void *p;
    size_t n;
    if (hf_ckpt_get(c, name, &p, &n) != HF_OK) {
        hf_diag_error(diag, "%s: record '%s' is missing", c->path, name);
        return HF_ECORRUPT;
    }
    if (n != bytes) {
        hf_diag_error(diag, "%s: record '%s' has %zu bytes, expected %zu (mismatched checkpoint)",
                      c->path, name, n, bytes);
        return HF_ECORRUPT;
    }
    memcpy(dst, p, bytes);
    return HF_OK;
}

void hf_ckpt_free(hf_ckpt *c)
{
    if (!c)
        return;
    free(c->buf);
    free(c);
}
