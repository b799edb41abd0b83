/* VTK output read back by VTK itself (tools/vtk_check.py, python3-vtk9): particles with
 * arrays bit for bit, a wall mesh, and the .pvd collection that ties them together. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "io/vtk.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void test_write_and_read_back(void **state)
{
    (void)state;
    char dir[64] = "/tmp/hf_test_vtk_XXXXXX";
    assert_non_null(mkdtemp(dir));
    const size_t n = 2500;
    double *x = malloc(3 * n * sizeof *x), *v = malloc(3 * n * sizeof *v);
    int64_t *id = malloc(n * sizeof *id);
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 3; k++)
            x[3 * i + k] = 0.125 * (double)i * (k + 1);
        v[3 * i] = (double)i;
        v[3 * i + 1] = -(double)i;
        v[3 * i + 2] = 0.5 * (double)i;
        id[i] = 1000 + (int64_t)i;
    }
    hf_vtk_array arrays[] = {{"velocity", 3, v, NULL}, {"id", 1, NULL, id}};
    hf_diag d;
    hf_diag_init(&d);
    char path[128], cmd[512];
    snprintf(path, sizeof path, "%s/particles_000000.vtp", dir);
    assert_int_equal(hf_vtk_write_points(path, n, x, arrays, 2, &d), HF_OK);

    hf_mesh m;
    hf_mesh_init(&m);
    assert_int_equal(hf_mesh_cylinder(&m, 0, 0, 1.5, 0, 6, 64), HF_OK);
    assert_int_equal(hf_mesh_annulus(&m, 0, 0, 0, 0.5, 1.5, 64), HF_OK);
    assert_int_equal(hf_mesh_annulus(&m, 0, 0, 6, 0.0, 1.5, 64), HF_OK);
    assert_int_equal(m.n_tri, 64 * 2 + 64 * 2 + 64);
    snprintf(path, sizeof path, "%s/walls.vtp", dir);
    assert_int_equal(hf_vtk_write_mesh(path, &m, &d), HF_OK);
    hf_mesh_free(&m);

    hf_pvd_entry e[2] = {{0.0, 0, "particles_000000.vtp"}, {0.0, 1, "walls.vtp"}};
    snprintf(path, sizeof path, "%s/run.pvd", dir);
    assert_int_equal(hf_vtk_write_pvd(path, e, 2, &d), HF_OK);

    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 %s/tools/vtk_check.py %s --points %zu --arrays velocity,id "
             "--pattern",
             HF_SOURCE_DIR, path, n);
    assert_int_equal(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
    free(x);
    free(v);
    free(id);
    hf_diag_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_write_and_read_back)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
