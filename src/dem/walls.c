/*
 * Analytic walls: exact distances from a sphere centre to each surface.
 *
 *   Plane through p with unit normal n (particles on the +n side): s = (x - p).n,
 *     contact when -r < s < r, delta = r - s, contact normal -n.
 *   Inner surface of a vertical cylinder of radius R about the axis through (cx, cy):
 *     rho = |x - axis|, contact when rho > R - r (and zlo <= z <= zhi), delta = rho + r - R,
 *     contact normal +rho_hat.
 *   Flat base (a plate of zero thickness at z0) with a central orifice of radius R0:
 *     rho >= R0 (over the plate) or plug closed: plate contact, delta = r - |z - z0|, normal
 *       -sign(z - z0) z_hat (either face of the plate);
 *     rho < R0 (over the hole): the nearest solid point is on the rim circle,
 *       q = (cx, cy, z0) + R0 rho_hat, contact when |x - q| < r, delta = r - |x - q|,
 *       normal (q - x)/|q - x|. A particle over the edge touches the edge, not the plane.
 *     With plate = 0 (a conical hopper's outlet) only the plug acts: a disc over the orifice
 *     while it is closed, nothing once it is pulled.
 *   Inner surface of a conical frustum about the axis, widening upwards at the half-angle t
 *     from the vertical from the rim circle (radius R0 at zlo) to zhi: in the meridional plane
 *     through x, with q = (rho - R0, z - zlo), the slant direction (sin t, cos t) and the
 *     inward normal m = (-cos t, sin t): a = q.(sin t, cos t) along the slant, s = q.m.
 *     0 <= a <= L (the slant's length): surface contact when -r < s < r, delta = r - s,
 *       normal -m (in 3D cos t rho_hat - sin t z_hat);
 *     a < 0 (below the rim): the nearest solid point is on the rim circle, as the base's rim;
 *     a > L: none (the junction with the cylinder above is a concave corner: the sphere
 *       touches the two surfaces there, never the edge).
 *   Lid: a plane facing down (-z).
 * Walls are at rest; the same contact law as between particles is used with the wall's own
 * coefficients and m* = m, r_wall = 0.
 */
#include "dem/walls.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static hf_wall blank(hf_wall_type t, const char *name)
{
    hf_wall w;
    memset(&w, 0, sizeof w);
    w.type = t;
    snprintf(w.name, sizeof w.name, "%s", name);
    return w;
}

hf_wall hf_wall_plane(const char *name, const double p[3], const double n[3])
{
    hf_wall w = blank(HF_WALL_PLANE, name);
    const double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; k++) {
        w.p[k] = p[k];
        w.n[k] = n[k] / l;
    }
    return w;
}

hf_wall hf_wall_lid(double z)
{
    const double p[3] = {0.0, 0.0, z}, n[3] = {0.0, 0.0, -1.0};
    return hf_wall_plane("lid", p, n);
}

hf_wall hf_wall_cylinder(double cx, double cy, double radius, double zlo, double zhi)
{
    hf_wall w = blank(HF_WALL_CYLINDER, "cylinder");
    w.p[0] = cx;
    w.p[1] = cy;
    w.radius = radius;
    w.zlo = zlo;
    w.zhi = zhi;
    return w;
}

hf_wall hf_wall_base(double cx, double cy, double z, double orifice_radius, int plug)
{
    hf_wall w = blank(HF_WALL_BASE, "base");
    w.p[0] = cx;
    w.p[1] = cy;
    w.p[2] = z;
    w.n[2] = 1.0;
    w.radius = orifice_radius;
    w.plug = plug;
    w.plate = 1;
    return w;
}

hf_wall hf_wall_cone(double cx, double cy, double r_lo, double z_lo, double r_hi, double z_hi)
{
    hf_wall w = blank(HF_WALL_CONE, "cone");
    w.p[0] = cx;
    w.p[1] = cy;
    w.p[2] = z_lo;
    w.radius = r_lo;
    w.zlo = z_lo;
    w.zhi = z_hi;
    const double dr = r_hi - r_lo, dz = z_hi - z_lo, L = sqrt(dr * dr + dz * dz);
    w.cs[0] = dz / L; /* cos t: t from the vertical */
    w.cs[1] = dr / L;
    w.cs[2] = L;
    return w;
}

/* Contact with the rim circle of radius R0 about the axis at height z0 (base, cone): the
 * nearest solid point q = axis + R0 e; returns 1 when |x - q| < r. */
static int rim_contact(const hf_wall *w, double z0, const double x[3], double r0, double r,
                       const double e[2], double n[3], double *delta)
{
    const double dx = x[0] - w->p[0], dy = x[1] - w->p[1];
    const double sx = w->radius * e[0] - dx, sy = w->radius * e[1] - dy, sz = z0 - x[2];
    const double d2 = sx * sx + sy * sy + sz * sz;
    if (d2 >= r * r || d2 == 0.0)
        return 0;
    const double d = sqrt(d2);
    *delta = r0 - d;
    n[0] = sx / d;
    n[1] = sy / d;
    n[2] = sz / d;
    return 1;
}

int hf_wall_contact(const hf_wall *w, const double x[3], double r0, double margin, double n[3],
                    double *delta, int *edge)
{
    const double r = r0 + margin; /* detection radius; delta is reported against r0 */
    *edge = 0;
    switch (w->type) {
    case HF_WALL_PLANE: {
        const double s = (x[0] - w->p[0]) * w->n[0] + (x[1] - w->p[1]) * w->n[1] +
                         (x[2] - w->p[2]) * w->n[2];
        if (s >= r || s <= -r)
            return 0;
        *delta = r0 - s;
        n[0] = -w->n[0];
        n[1] = -w->n[1];
        n[2] = -w->n[2];
        return 1;
    }
    case HF_WALL_CYLINDER: {
        if (x[2] < w->zlo || x[2] > w->zhi)
            return 0;
        const double dx = x[0] - w->p[0], dy = x[1] - w->p[1];
        const double rho2 = dx * dx + dy * dy, lim = w->radius - r;
        if (lim > 0.0 && rho2 <= lim * lim)
            return 0;
        const double rho = sqrt(rho2);
        if (rho >= w->radius + r || rho == 0.0)
            return 0;
        *delta = rho + r0 - w->radius;
        n[0] = dx / rho;
        n[1] = dy / rho;
        n[2] = 0.0;
        return 1;
    }
    case HF_WALL_BASE: {
        const double h = x[2] - w->p[2];
        if (h >= r || h <= -r)
            return 0;
        const double dx = x[0] - w->p[0], dy = x[1] - w->p[1];
        const double rho2 = dx * dx + dy * dy, R0 = w->radius;
        if (!w->plate && (!w->plug || rho2 >= R0 * R0))
            return 0; /* the plug alone, pulled or not under it */
        if (w->plug || rho2 >= R0 * R0) {
            *delta = r0 - fabs(h);
            n[0] = n[1] = 0.0;
            n[2] = h >= 0.0 ? -1.0 : 1.0;
            return 1;
        }
        /* over the hole: the nearest solid point is on the rim */
        const double rho = sqrt(rho2);
        const double e[2] = {rho > 0.0 ? dx / rho : 1.0, rho > 0.0 ? dy / rho : 0.0};
        if (!rim_contact(w, w->p[2], x, r0, r, e, n, delta))
            return 0;
        *edge = 1;
        return 1;
    }
    case HF_WALL_CONE: {
        double e[2], a, s, dist;
        hf_wall_cone_frame(w, x, e, &a, &s, &dist);
        if (dist >= r || a > w->cs[2])
            return 0;
        if (a < 0.0) {
            if (!rim_contact(w, w->zlo, x, r0, r, e, n, delta))
                return 0;
            *edge = 1;
            return 1;
        }
        if (s <= -r)
            return 0;
        *delta = r0 - s;
        n[0] = w->cs[0] * e[0];
        n[1] = w->cs[0] * e[1];
        n[2] = -w->cs[1];
        return 1;
    }
    }
    return 0;
}
