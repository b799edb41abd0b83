/* Internal: VTK XML writers (src/io/vtk.c) for ParaView. */
#ifndef HF_VTK_H
#define HF_VTK_H

#include "hopperflow.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>

/* A named point array: ncomp values per point, interleaved, either doubles or int64. */
typedef struct hf_vtk_array {
    const char *name;   /* array name shown in ParaView */
    int ncomp;          /* components per point (1 or 3) */
    const double *d;    /* Float64 data, or NULL */
    const int64_t *i64; /* Int64 data when d is NULL */
} hf_vtk_array;

/* Points x (3n, interleaved) as PolyData vertices with point arrays. */
hf_status hf_vtk_write_points(const char *path, size_t n, const double *x,
                              const hf_vtk_array *arrays, int n_arrays, hf_diag *diag);

/* A triangle mesh (walls), built by the hf_mesh_* helpers. */
typedef struct hf_mesh {
    double *pts;   /* 3 per point, m */
    int64_t *tri;  /* 3 point indices per triangle */
    size_t n_pts, cap_pts, n_tri, cap_tri;
} hf_mesh;

void hf_mesh_init(hf_mesh *m);
void hf_mesh_free(hf_mesh *m);
/* Horizontal ring r_in <= r <= r_out at height z (r_in = 0: a disc). */
hf_status hf_mesh_annulus(hf_mesh *m, double cx, double cy, double z, double r_in, double r_out,
                          int segments);
/* Vertical cylinder surface of radius r from zlo to zhi. */
hf_status hf_mesh_cylinder(hf_mesh *m, double cx, double cy, double r, double zlo, double zhi,
                           int segments);
/* Surface of revolution from radius r_lo at zlo to r_hi at zhi (a cone's frustum). */
hf_status hf_mesh_frustum(hf_mesh *m, double cx, double cy, double r_lo, double zlo,
                          double r_hi, double zhi, int segments);
hf_status hf_vtk_write_mesh(const char *path, const hf_mesh *m, hf_diag *diag);

/* A uniform grid (.vti ImageData) of n cells of side h from lo: point arrays on the
 * (n+1)^3 vertices and cell arrays on the cells, both x fastest (the gas grid's layout). */
hf_status hf_vtk_write_image(const char *path, const int n[3], const double lo[3], double h,
                             const hf_vtk_array *point_arrays, int n_point,
                             const hf_vtk_array *cell_arrays, int n_cell, hf_diag *diag);

/* A .pvd collection: one entry per file and time. */
typedef struct hf_pvd_entry {
    double time;    /* simulated time, s */
    int part;       /* 0 particles, 1 walls, 2 gas, ... */
    char file[256]; /* path relative to the .pvd */
} hf_pvd_entry;

hf_status hf_vtk_write_pvd(const char *path, const hf_pvd_entry *e, size_t n, hf_diag *diag);

#endif
