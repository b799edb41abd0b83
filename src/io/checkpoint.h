/* Internal: checkpoint container (see checkpoint.c for the file layout).
 *
 *   hf_ckpt *c = hf_ckpt_create();            build an image in memory
 *   hf_ckpt_put(c, "x", x, n * sizeof *x);    add named records
 *   hf_ckpt_write(c, path, diag);             atomic: temp file, fsync, rename
 *   hf_ckpt_free(c);
 *
 *   hf_ckpt_read(path, &c, diag);             checks magic, version, byte order, checksum
 *   hf_ckpt_get_exact(c, "x", x, bytes, diag) a record of exactly the expected size
 */
#ifndef HF_CHECKPOINT_H
#define HF_CHECKPOINT_H

#include "hopperflow.h"

#include <stddef.h>

#define HF_CKPT_VERSION 1u
#define HF_CKPT_NAME_MAX 32

typedef struct hf_ckpt hf_ckpt;

hf_ckpt *hf_ckpt_create(void);
hf_status hf_ckpt_put(hf_ckpt *c, const char *name, const void *data, size_t bytes);
hf_status hf_ckpt_write(const hf_ckpt *c, const char *path, hf_diag *diag);
hf_status hf_ckpt_read(const char *path, hf_ckpt **out, hf_diag *diag);
/* The image as the file would hold it (malloc'd, *bytes long; NULL: no memory), and an image
 * from such bytes (checked as hf_ckpt_read checks a file; name: for the messages). Images
 * nest: a record may hold another image (the ranks of a run on several, src/cases). */
void *hf_ckpt_serialize(const hf_ckpt *c, size_t *bytes);
hf_status hf_ckpt_from_memory(const void *data, size_t bytes, const char *name, hf_ckpt **out,
                              hf_diag *diag);
/* Borrowed pointer into the image; HF_ECORRUPT when absent. */
hf_status hf_ckpt_get(const hf_ckpt *c, const char *name, const void **data, size_t *bytes);
hf_status hf_ckpt_get_exact(const hf_ckpt *c, const char *name, void *dst, size_t bytes,
                            hf_diag *diag);
void hf_ckpt_free(hf_ckpt *c);

#endif
