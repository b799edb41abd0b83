/*
 * Fuzz target: the settled-bed reader (src/dem/dem_io.c, hf_dem_read_bed; `hopperflow run
 * --bed FILE`), on top of the checkpoint container (src/io/checkpoint.c). Each input is read
 * as it is, then once more with its last 8 bytes replaced by the right checksum, so that
 * mutations reach the records. An accepted bed is rescaled (hf_dem_rescale_bed) as a run at
 * another scale does.
 */
#include "fuzz_common.h"

#include "dem/dem.h"

static int fd = -1;
static char path[64];

static void read_once(const uint8_t *data, size_t size)
{
    hf_fuzz_put(fd, data, size);
    hf_dem s;
    hf_dem_init(&s, 3);
    hf_diag d;
    hf_diag_init(&d);
    hf_bed_meta m;
    hf_status st = hf_dem_read_bed(&s, path, &m, &d);
    if (st == HF_OK)
        hf_dem_rescale_bed(&s, &m, 0.5);
    else if (!d.n_errors || !d.text || !strstr(d.text, path)) {
        fprintf(stderr, "fuzz_bed: refused (%d) without a message naming the file:\n%s\n", st,
                d.text ? d.text : "(none)");
        abort();
    }
    hf_diag_free(&d);
    hf_dem_free(&s);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (fd < 0)
        fd = hf_fuzz_memfd("bed.chk", path, sizeof path);
    read_once(data, size);
    unsigned char *fixed = hf_fuzz_fix_checksum(data, size);
    if (fixed) {
        read_once(fixed, size);
        free(fixed);
    }
    return 0;
}
