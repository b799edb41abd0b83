/*
 * The configuration's value types beyond real numbers (src/core/config.c): vectors, gravity
 * as a vector or a magnitude, strings with paths relative to the file, enums, face lists,
 * real-or-auto; error messages with origin, key, value and what is allowed; the printed
 * configuration reads back to the same values.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include "core/config_table.h"
#include "hopperflow.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static hf_status set(hf_config *cfg, const char *a, hf_diag *d)
{
    return hf_config_set(cfg, a, "--set", d);
}

static void test_defaults(void **st)
{
    (void)st;
    hf_config cfg;
    hf_config_init(&cfg);
    assert_int_equal(cfg.case_.type, HF_CASE_HOPPER);
    assert_true(cfg.run.gravity[0] == 0.0 && cfg.run.gravity[1] == 0.0 &&
                cfg.run.gravity[2] == -9.8);
    assert_true(hf_config_gravity_magnitude(&cfg) == 9.8);
    assert_true(cfg.box.walls == 63u);
    assert_true(cfg.box.hi[0] == 1.0 && cfg.box.lo[2] == 0.0);
    assert_true(cfg.particles.stiffness == 0.0 && cfg.run.dt == 0.0); /* auto */
    assert_true(isnan(cfg.particles.tangential_stiffness));
    assert_true(cfg.particles.restitution == 0.5 && cfg.particles.max_overlap == 0.001);
    assert_true(cfg.run.dt_fraction == 0.0); /* auto: hf_contact_dt_fraction_auto */
    hf_diag d;
    hf_diag_init(&d);
    assert_int_equal(hf_config_validate(&cfg, &d), HF_OK);
    assert_true(cfg.walls.friction == cfg.particles.friction);
    assert_true(cfg.walls.restitution == cfg.particles.restitution);
    hf_diag_free(&d);
}

static void test_values(void **st)
{
    (void)st;
    hf_config cfg;
    hf_config_init(&cfg);
    hf_diag d;
    hf_diag_init(&d);
    assert_int_equal(set(&cfg, "run.gravity=3.7", &d), HF_OK);
    assert_true(cfg.run.gravity[2] == -3.7 && cfg.run.gravity[0] == 0.0);
    assert_int_equal(set(&cfg, "run.gravity=1 -2 3", &d), HF_OK);
    assert_true(cfg.run.gravity[0] == 1.0 && cfg.run.gravity[1] == -2.0 &&
                cfg.run.gravity[2] == 3.0);
    assert_true(fabs(hf_config_gravity_magnitude(&cfg) - sqrt(14.0)) < 1e-15);
    assert_int_equal(set(&cfg, "box.lo=-1, 2.5, 3e-2", &d), HF_OK);
    assert_true(cfg.box.lo[0] == -1.0 && cfg.box.lo[1] == 2.5 && cfg.box.lo[2] == 0.03);
    assert_int_equal(set(&cfg, "box.walls=zlo xhi", &d), HF_OK);
    assert_true(cfg.box.walls == (HF_FACE_BIT(2, 0) | HF_FACE_BIT(0, 1)));
    assert_int_equal(set(&cfg, "box.walls=none", &d), HF_OK);
    assert_true(cfg.box.walls == 0u);
    assert_int_equal(set(&cfg, "case.type=box", &d), HF_OK);
    assert_int_equal(cfg.case_.type, HF_CASE_BOX);
    assert_int_equal(set(&cfg, "particles.stiffness=2.5e6", &d), HF_OK);
    assert_true(cfg.particles.stiffness == 2.5e6);
    assert_int_equal(set(&cfg, "particles.stiffness=auto", &d), HF_OK);
    assert_true(cfg.particles.stiffness == 0.0);
    assert_int_equal(set(&cfg, "particles.file=data/p.csv", &d), HF_OK);
    assert_string_equal(cfg.particles.file, "data/p.csv"); /* --set: relative to the cwd */
    assert_int_equal(d.n_errors, 0);
    hf_diag_free(&d);
}

static void test_errors(void **st)
{
    (void)st;
    hf_config cfg;
    hf_config_init(&cfg);
    hf_diag d;
    hf_diag_init(&d);
    assert_int_equal(set(&cfg, "run.gravity=1 2", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "run.gravity=-9.8", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "box.hi=1 x 2", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "box.walls=xlo top", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "case.type=silo", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "particles.stiffness=-1", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "particles.stiffness=autox", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "particles.restitution=0", &d), HF_EINVAL);
    assert_int_equal(set(&cfg, "walls.frction=0.2", &d), HF_EINVAL);
    assert_int_equal(d.n_errors, 9);
    assert_non_null(strstr(d.text, "run.gravity = '1 2' is not valid (expected three real"));
    assert_non_null(strstr(d.text, "a magnitude must be >= 0"));
    assert_non_null(strstr(d.text, "'x' is not valid"));
    assert_non_null(strstr(d.text, "'top' is not valid (expected a list of faces from: xlo xhi"));
    assert_non_null(strstr(d.text, "expected one of: hopper box"));
    assert_non_null(strstr(d.text, "particles.stiffness = -1 is out of range: allowed (0, inf) N/m"));
    assert_non_null(strstr(d.text, "expected auto or a real number in (0, inf) N/m"));
    assert_non_null(strstr(d.text, "allowed (0, 1]"));
    assert_non_null(strstr(d.text, "did you mean walls.friction?"));
    /* the values did not change */
    assert_true(cfg.run.gravity[2] == -9.8 && cfg.box.walls == 63u);
    /* box: hi must exceed lo */
    hf_diag_free(&d);
    hf_diag_init(&d);
    assert_int_equal(set(&cfg, "case.type=box", &d), HF_OK);
    assert_int_equal(set(&cfg, "box.hi=1 0 1", &d), HF_OK);
    assert_int_equal(hf_config_validate(&cfg, &d), HF_EINVAL);
    assert_non_null(strstr(d.text, "box.hi = 1 0 1 (--set box.hi=1 0 1) must exceed box.lo"));
    hf_diag_free(&d);
}

static void test_file_paths_and_round_trip(void **st)
{
    (void)st;
    char dir[] = "/tmp/hf_cfg_types_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[128], out[128];
    snprintf(path, sizeof path, "%s/case.ini", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("[case]\ntype = box\n[box]\nhi = 0.2 0.3 0.4 # m\nwalls = zlo zhi\n"
          "[particles]\nfile = parts.csv\nstiffness = 1e5\n[run]\ngravity = 0 0 -1.6\n"
          "dt = 1e-6\n",
          f);
    fclose(f);
    hf_config cfg;
    hf_config_init(&cfg);
    hf_diag d;
    hf_diag_init(&d);
    assert_int_equal(hf_config_load_file(&cfg, path, &d), HF_OK);
    assert_int_equal(hf_config_validate(&cfg, &d), HF_OK);
    char want[160];
    snprintf(want, sizeof want, "%s/parts.csv", dir);
    assert_string_equal(cfg.particles.file, want);
    assert_true(cfg.box.hi[1] == 0.3 && cfg.run.dt == 1e-6 && cfg.run.gravity[2] == -1.6);
    assert_true(hf_config_is_set(&cfg, "box", "walls"));
    /* print, read back, same values */
    snprintf(out, sizeof out, "%s/effective.ini", dir);
    f = fopen(out, "w");
    hf_config_print(&cfg, f);
    fclose(f);
    /* every line within the INI reader's line limit (inih: 200), origins included */
    f = fopen(out, "r");
    char line[1024];
    while (fgets(line, sizeof line, f))
        assert_true(strlen(line) < 200);
    fclose(f);
    hf_config again;
    hf_config_init(&again);
    assert_int_equal(hf_config_load_file(&again, out, &d), HF_OK);
    assert_int_equal(hf_config_validate(&again, &d), HF_OK);
    assert_int_equal(d.n_errors, 0);
    assert_string_equal(again.particles.file, cfg.particles.file); /* absolute now */
    assert_memory_equal(again.box.hi, cfg.box.hi, sizeof cfg.box.hi);
    assert_memory_equal(again.run.gravity, cfg.run.gravity, sizeof cfg.run.gravity);
    assert_true(again.box.walls == cfg.box.walls && again.case_.type == HF_CASE_BOX);
    assert_true(again.particles.stiffness == 1e5 && again.run.dt == 1e-6);
    assert_true(isnan(again.particles.tangential_stiffness));
    hf_diag_free(&d);
    remove(out);
    remove(path);
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_values),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_file_paths_and_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
