/*
 * VTK XML output for ParaView: particles as PolyData points (.vtp) with named point arrays,
 * triangulated wall surfaces (.vtp), uniform grids (.vti, the gas) and a time collection
 * (.pvd).
 *
 * Binary data go in one <AppendedData encoding="raw"> block (header_type UInt64: each array is
 * preceded by its byte count), which ParaView and VTK's readers take directly; this is about
 * a third of the size of ASCII and exact. Files are written to a temporary name and renamed,
 * so a reader never sees half a frame.
 */
#include "io/vtk.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int little_endian(void)
{
    const uint16_t one = 1;
    return *(const unsigned char *)&one == 1;
}

static FILE *open_tmp(const char *path, char *tmp, size_t n, hf_diag *diag)
{
    snprintf(tmp, n, "%s.tmp", path);
    FILE *f = fopen(tmp, "wb");
    if (!f)
        hf_diag_error(diag, "%s: cannot write: %s", tmp, strerror(errno));
    return f;
}

static hf_status close_rename(FILE *f, const char *tmp, const char *path, hf_diag *diag)
{
    int bad = ferror(f);
    bad |= fclose(f) != 0;
    if (bad || rename(tmp, path) != 0) {
        hf_diag_error(diag, "%s: cannot write: %s", path, strerror(errno));
        remove(tmp);
        return HF_EIO;
    }
    return HF_OK;
}

/* One appended block: u64 byte count, then the bytes. */
static void raw_block(FILE *f, const void *data, uint64_t bytes)
{
    fwrite(&bytes, sizeof bytes, 1, f);
    if (bytes)
        fwrite(data, 1, (size_t)bytes, f);
}

static const char *type_name(const hf_vtk_array *a) { return a->i64 ? "Int64" : "Float64"; }
static size_t elem_bytes(const hf_vtk_array *a) { return a->i64 ? 8 : 8; }

static uint64_t write_array_headers(FILE *f, const hf_vtk_array *arrays, int n_arrays,
                                    size_t n, uint64_t offset)
{
    for (int a = 0; a < n_arrays; a++) {
        fprintf(f,
                "<DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" "
                "format=\"appended\" offset=\"%llu\"/>\n",
                type_name(&arrays[a]), arrays[a].name, arrays[a].ncomp,
                (unsigned long long)offset);
        offset += 8 + (uint64_t)n * arrays[a].ncomp * elem_bytes(&arrays[a]);
    }
    return offset;
}

static void write_array_blocks(FILE *f, const hf_vtk_array *arrays, int n_arrays, size_t n)
{
    for (int a = 0; a < n_arrays; a++) {
        const void *d = arrays[a].i64 ? (const void *)arrays[a].i64 : (const void *)arrays[a].d;
        raw_block(f, d, (uint64_t)n * arrays[a].ncomp * elem_bytes(&arrays[a]));
    }
}

hf_status hf_vtk_write_points(const char *path, size_t n, const double *x,
                              const hf_vtk_array *arrays, int n_arrays, hf_diag *diag)
{
    char tmp[4200];
    FILE *f = open_tmp(path, tmp, sizeof tmp, diag);
    if (!f)
        return HF_EIO;
    uint64_t offset = 0;
    fprintf(f, "<?xml version=\"1.0\"?>\n"
               "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"%s\" "
               "header_type=\"UInt64\">\n<PolyData>\n",
            little_endian() ? "LittleEndian" : "BigEndian");
    fprintf(f, "<Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"%zu\" NumberOfLines=\"0\" "
               "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
            n, n);
    fprintf(f, "<PointData>\n");
    offset = write_array_headers(f, arrays, n_arrays, n, offset);
    fprintf(f, "</PointData>\n<Points>\n"
               "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" "
               "offset=\"%llu\"/>\n</Points>\n",
            (unsigned long long)offset);
    offset += 8 + (uint64_t)n * 24;
    fprintf(f, "<Verts>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" "
               "offset=\"%llu\"/>\n",
            (unsigned long long)offset);
    offset += 8 + (uint64_t)n * 8;
    fprintf(f, "<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" "
               "offset=\"%llu\"/>\n</Verts>\n",
            (unsigned long long)offset);
    fprintf(f, "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_");
    write_array_blocks(f, arrays, n_arrays, n);
    raw_block(f, x, (uint64_t)n * 24);
    /* connectivity 0..n-1 and offsets 1..n, written in chunks */
    for (int pass = 0; pass < 2; pass++) {
        uint64_t bytes = (uint64_t)n * 8;
        fwrite(&bytes, sizeof bytes, 1, f);
        int64_t buf[1024];
        for (size_t i = 0; i < n;) {
            size_t m = 0;
            for (; m < 1024 && i < n; m++, i++)
                buf[m] = (int64_t)i + pass;
            fwrite(buf, sizeof buf[0], m, f);
        }
    }
    fprintf(f, "\n</AppendedData>\n</VTKFile>\n");
    return close_rename(f, tmp, path, diag);
}

/* ------------------------------------------------------------------------------------------ */
/* Surfaces                                                                                   */

void hf_mesh_init(hf_mesh *m) { memset(m, 0, sizeof *m); }

void hf_mesh_free(hf_mesh *m)
{
    free(m->pts);
    free(m->tri);
    hf_mesh_init(m);
}

static int mesh_grow(hf_mesh *m, size_t add_pts, size_t add_tri)
{
    if (m->n_pts + add_pts > m->cap_pts) {
        size_t cap = (m->n_pts + add_pts) * 2;
        double *p = realloc(m->pts, cap * 3 * sizeof *p);
        if (!p)
            return 0;
        m->pts = p;
        m->cap_pts = cap;
    }
    if (m->n_tri + add_tri > m->cap_tri) {
        size_t cap = (m->n_tri + add_tri) * 2;
        int64_t *t = realloc(m->tri, cap * 3 * sizeof *t);
        if (!t)
            return 0;
        m->tri = t;
        m->cap_tri = cap;
    }
    return 1;
}

static int64_t add_pt(hf_mesh *m, double x, double y, double z)
{
    double *p = m->pts + 3 * m->n_pts;
    p[0] = x;
    p[1] = y;
    p[2] = z;
    return (int64_t)m->n_pts++;
}

static void add_tri(hf_mesh *m, int64_t a, int64_t b, int64_t c)
{
    int64_t *t = m->tri + 3 * m->n_tri++;
    t[0] = a;
    t[1] = b;
    t[2] = c;
}

hf_status hf_mesh_annulus(hf_mesh *m, double cx, double cy, double z, double r_in, double r_out,
                          int segments)
{
    if (!mesh_grow(m, 2 * (size_t)segments + 1, 2 * (size_t)segments))
        return HF_ENOMEM;
    const int64_t base = (int64_t)m->n_pts;
    int64_t centre = -1;
    for (int s = 0; s < segments; s++) {
        double a = 2.0 * M_PI * s / segments;
        add_pt(m, cx + r_in * cos(a), cy + r_in * sin(a), z);
        add_pt(m, cx + r_out * cos(a), cy + r_out * sin(a), z);
    }
    if (r_in <= 0.0)
        centre = add_pt(m, cx, cy, z);
    for (int s = 0; s < segments; s++) {
        int64_t i0 = base + 2 * s, o0 = i0 + 1;
        int64_t i1 = base + 2 * ((s + 1) % segments), o1 = i1 + 1;
        if (centre >= 0) {
            add_tri(m, centre, o0, o1);
        } else {
            add_tri(m, i0, o0, o1);
            add_tri(m, i0, o1, i1);
        }
    }
    return HF_OK;
}

hf_status hf_mesh_cylinder(hf_mesh *m, double cx, double cy, double r, double zlo, double zhi,
                           int segments)
{
    return hf_mesh_frustum(m, cx, cy, r, zlo, r, zhi, segments);
}

hf_status hf_mesh_frustum(hf_mesh *m, double cx, double cy, double r_lo, double zlo,
                          double r_hi, double zhi, int segments)
{
    if (!mesh_grow(m, 2 * (size_t)segments, 2 * (size_t)segments))
        return HF_ENOMEM;
    const int64_t base = (int64_t)m->n_pts;
    for (int s = 0; s < segments; s++) {
        double a = 2.0 * M_PI * s / segments;
        add_pt(m, cx + r_lo * cos(a), cy + r_lo * sin(a), zlo);
        add_pt(m, cx + r_hi * cos(a), cy + r_hi * sin(a), zhi);
    }
    for (int s = 0; s < segments; s++) {
        int64_t l0 = base + 2 * s, h0 = l0 + 1;
        int64_t l1 = base + 2 * ((s + 1) % segments), h1 = l1 + 1;
        add_tri(m, l0, l1, h1);
        add_tri(m, l0, h1, h0);
    }
    return HF_OK;
}

hf_status hf_vtk_write_mesh(const char *path, const hf_mesh *m, hf_diag *diag)
{
    char tmp[4200];
    FILE *f = open_tmp(path, tmp, sizeof tmp, diag);
    if (!f)
        return HF_EIO;
    const uint64_t pts_bytes = (uint64_t)m->n_pts * 24, tri_bytes = (uint64_t)m->n_tri * 24;
    fprintf(f, "<?xml version=\"1.0\"?>\n"
               "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"%s\" "
               "header_type=\"UInt64\">\n<PolyData>\n",
            little_endian() ? "LittleEndian" : "BigEndian");
    fprintf(f, "<Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
               "NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n",
            m->n_pts, m->n_tri);
    fprintf(f, "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" "
               "format=\"appended\" offset=\"0\"/>\n</Points>\n");
    fprintf(f, "<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" "
               "offset=\"%llu\"/>\n",
            (unsigned long long)(8 + pts_bytes));
    fprintf(f, "<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" "
               "offset=\"%llu\"/>\n</Polys>\n",
            (unsigned long long)(16 + pts_bytes + tri_bytes));
    fprintf(f, "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_");
    raw_block(f, m->pts, pts_bytes);
    raw_block(f, m->tri, tri_bytes);
    uint64_t off_bytes = (uint64_t)m->n_tri * 8;
    fwrite(&off_bytes, sizeof off_bytes, 1, f);
    for (size_t t = 0; t < m->n_tri; t++) {
        int64_t o = 3 * (int64_t)(t + 1);
        fwrite(&o, sizeof o, 1, f);
    }
    fprintf(f, "\n</AppendedData>\n</VTKFile>\n");
    return close_rename(f, tmp, path, diag);
}

/* ------------------------------------------------------------------------------------------ */

hf_status hf_vtk_write_pvd(const char *path, const hf_pvd_entry *e, size_t n, hf_diag *diag)
{
    char tmp[4200];
    FILE *f = open_tmp(path, tmp, sizeof tmp, diag);
    if (!f)
        return HF_EIO;
    fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n"
               "<Collection>\n");
    for (size_t i = 0; i < n; i++)
        fprintf(f, "<DataSet timestep=\"%.17g\" part=\"%d\" file=\"%s\"/>\n", e[i].time,
                e[i].part, e[i].file);
    fprintf(f, "</Collection>\n</VTKFile>\n");
    return close_rename(f, tmp, path, diag);
}

/* ------------------------------------------------------------------------------------------ */
/* Uniform grids                                                                              */

hf_status hf_vtk_write_image(const char *path, const int n[3], const double lo[3], double h,
                             const hf_vtk_array *point_arrays, int n_point,
                             const hf_vtk_array *cell_arrays, int n_cell, hf_diag *diag)
{
    char tmp[4200];
    FILE *f = open_tmp(path, tmp, sizeof tmp, diag);
    if (!f)
        return HF_EIO;
    const size_t np = (size_t)(n[0] + 1) * (size_t)(n[1] + 1) * (size_t)(n[2] + 1);
    const size_t nc = (size_t)n[0] * (size_t)n[1] * (size_t)n[2];
    fprintf(f, "<?xml version=\"1.0\"?>\n"
               "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"%s\" "
               "header_type=\"UInt64\">\n",
            little_endian() ? "LittleEndian" : "BigEndian");
    fprintf(f, "<ImageData WholeExtent=\"0 %d 0 %d 0 %d\" Origin=\"%.17g %.17g %.17g\" "
               "Spacing=\"%.17g %.17g %.17g\">\n<Piece Extent=\"0 %d 0 %d 0 %d\">\n",
            n[0], n[1], n[2], lo[0], lo[1], lo[2], h, h, h, n[0], n[1], n[2]);
    fprintf(f, "<PointData>\n");
    uint64_t offset = write_array_headers(f, point_arrays, n_point, np, 0);
    fprintf(f, "</PointData>\n<CellData>\n");
    write_array_headers(f, cell_arrays, n_cell, nc, offset);
    fprintf(f, "</CellData>\n</Piece>\n</ImageData>\n<AppendedData encoding=\"raw\">\n_");
    write_array_blocks(f, point_arrays, n_point, np);
    write_array_blocks(f, cell_arrays, n_cell, nc);
    fprintf(f, "\n</AppendedData>\n</VTKFile>\n");
    return close_rename(f, tmp, path, diag);
}
