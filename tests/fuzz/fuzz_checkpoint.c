/*
 * Fuzz target: resuming a hopper run from its checkpoint (`hopperflow run --restart FILE`:
 * src/cases/hopper.c hf_hopper_restart, src/dem/dem_io.c hf_dem_load, and under them the
 * checkpoint container src/io/checkpoint.c); with gas (an input that has "hgas." records)
 * also src/cases/hopper_gas.c, src/cfd/gas_io.c and src/coupling/exchange.c.
 * The hopper is set up for each input from tests/fuzz/hopper.ini (gas: with gas.enabled =
 * yes), the configuration the seed checkpoints were written with (make_seeds.sh). Each
 * input is read as it is, then once more with its last 8 bytes replaced by the right
 * checksum, so that mutations reach the records.
 */
#include "fuzz_common.h"

#include "cases/hopper.h"

#ifndef HF_FUZZ_HOPPER_INI
#error "HF_FUZZ_HOPPER_INI: path of tests/fuzz/hopper.ini"
#endif

static int fd = -1;
static char path[64];
static hf_config cfg[2];
static hf_hopper h;

static void load_config(hf_config *c, const char *set)
{
    hf_diag d;
    hf_diag_init(&d);
    hf_config_init(c);
    if (hf_config_load_file(c, HF_FUZZ_HOPPER_INI, &d) != HF_OK ||
        (set && hf_config_set(c, set, "fuzz", &d) != HF_OK) || hf_config_validate(c, &d) != HF_OK) {
        fprintf(stderr, "fuzz_checkpoint: %s\n", d.text ? d.text : "bad configuration");
        abort();
    }
    hf_diag_free(&d);
}

static void read_once(const uint8_t *data, size_t size, int gas)
{
    hf_fuzz_put(fd, data, size);
    hf_diag d;
    hf_diag_init(&d);
    if (hf_hopper_setup(&cfg[gas], &h, &d) != HF_OK) {
        fprintf(stderr, "fuzz_checkpoint: setup: %s\n", d.text ? d.text : "");
        abort();
    }
    h.dem.threads = 1;
    hf_status st = hf_hopper_restart(&h, path, &d);
    if (st != HF_OK && (!d.n_errors || !d.text || !strstr(d.text, path))) {
        fprintf(stderr, "fuzz_checkpoint: refused (%d) without a message naming the file:\n%s\n",
                st, d.text ? d.text : "(none)");
        abort();
    }
    hf_hopper_free(&h);
    hf_diag_free(&d);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (fd < 0) {
        fd = hf_fuzz_memfd("checkpoint.chk", path, sizeof path);
        load_config(&cfg[0], NULL);
        load_config(&cfg[1], "gas.enabled=yes");
    }
    const int gas = memmem(data, size, "hgas.", 5) != NULL;
    read_once(data, size, gas);
    unsigned char *fixed = hf_fuzz_fix_checksum(data, size);
    if (fixed) {
        read_once(fixed, size, gas);
        free(fixed);
    }
    return 0;
}
