/*
 * Fuzz target: the particle CSV reader (src/io/csv.c, hf_csv_read_particles), as the box and
 * fixed-bed cases read particles.file.
 * Checks beyond the sanitizers: a file it accepts has every particle with a positive finite
 * radius and mass; a file it refuses leaves an error message naming the file.
 */
#include "fuzz_common.h"

#include "dem/dem.h"
#include "io/csv.h"

#include <math.h>

static int fd = -1;
static char path[64];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (fd < 0)
        fd = hf_fuzz_memfd("particles.csv", path, sizeof path);
    hf_fuzz_put(fd, data, size);
    hf_dem s;
    hf_dem_init(&s, 6);
    hf_diag d;
    hf_diag_init(&d);
    hf_status st = hf_csv_read_particles(path, &s, &d);
    if (st == HF_OK) {
        for (size_t i = 0; i < s.p.n; i++)
            if (!(s.p.radius[i] > 0.0 && isfinite(s.p.radius[i]) && s.p.mass[i] > 0.0 &&
                  isfinite(s.p.mass[i]))) {
                fprintf(stderr, "fuzz_csv: particle %zu accepted with radius %g, mass %g\n", i,
                        s.p.radius[i], s.p.mass[i]);
                abort();
            }
    } else if (!d.n_errors || !d.text || !strstr(d.text, path)) {
        fprintf(stderr, "fuzz_csv: refused (%d) without a message naming the file:\n%s\n", st,
                d.text ? d.text : "(none)");
        abort();
    }
    hf_diag_free(&d);
    hf_dem_free(&s);
    return 0;
}
