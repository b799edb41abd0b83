/* Internal: analytic walls (src/dem/walls.c). */
#ifndef HF_DEM_WALLS_H
#define HF_DEM_WALLS_H

#include "dem/contact.h"

#include <math.h>

typedef enum hf_wall_type {
    HF_WALL_PLANE,    /* half space: particles live on the side n points to */
    HF_WALL_CYLINDER, /* inner surface of a vertical cylinder (axis along z) */
    HF_WALL_BASE,     /* horizontal plate z = p[2] with a central circular orifice */
    HF_WALL_CONE      /* inner surface of a conical frustum (axis along z) widening upwards
                         from the orifice rim, radius `radius` at zlo, to zhi */
} hf_wall_type;

typedef struct hf_wall {
    hf_wall_type type; /* kind of surface */
    char name[16];     /* "xlo", "lid", "base", ... for messages and output */
    double p[3];       /* plane: a point; cylinder, base: a point on the axis (base: on the plate) */
    double n[3];       /* plane: unit normal towards the particles */
    double radius;     /* cylinder radius; base: orifice radius (0: no orifice); cone: radius
                          at zlo (the orifice's), m */
    double zlo, zhi;   /* cylinder, cone: axial extent, m */
    double cs[3];      /* cone: cos and sin of the half-angle from the vertical, and the
                          length of the slant from zlo to zhi, m */
    int plug;          /* base: 1 while the removable plug closes the orifice */
    int plate;         /* base: 1 (default) the plate around the orifice; 0 only the plug
                          (a disc over the orifice while closed: a conical hopper's outlet) */
    hf_contact_law law; /* the wall's own stiffness, restitution, friction */
} hf_wall;

/* Constructors (the law is set by the caller). */
hf_wall hf_wall_plane(const char *name, const double p[3], const double n[3]);
hf_wall hf_wall_lid(double z);
hf_wall hf_wall_cylinder(double cx, double cy, double radius, double zlo, double zhi);
hf_wall hf_wall_base(double cx, double cy, double z, double orifice_radius, int plug);
/* The frustum from radius r_lo at z_lo up to r_hi > r_lo at z_hi > z_lo about the axis through
 * (cx, cy); its lower circle is a rim (an edge, as the base's orifice rim). */
hf_wall hf_wall_cone(double cx, double cy, double r_lo, double z_lo, double r_hi, double z_hi);

/* A cone's geometry for a point x in its meridional plane: rho = |x - axis| (and its unit
 * direction e, any when rho = 0), a = the distance along the slant from the rim, s = the
 * signed distance from the slant's line (> 0 inside). dist: the distance to the slant segment
 * (to the rim circle below it, to the upper circle above it). */
static inline void hf_wall_cone_frame(const hf_wall *w, const double x[3], double e[2],
                                      double *a, double *s, double *dist)
{
    const double dx = x[0] - w->p[0], dy = x[1] - w->p[1], rho = sqrt(dx * dx + dy * dy);
    e[0] = rho > 0.0 ? dx / rho : 1.0;
    e[1] = rho > 0.0 ? dy / rho : 0.0;
    const double qr = rho - w->radius, qz = x[2] - w->zlo; /* from the rim */
    const double c = w->cs[0], sn = w->cs[1], L = w->cs[2];
    *a = qr * sn + qz * c;   /* along the slant (sin, cos) */
    *s = -qr * c + qz * sn;  /* along the inward normal (-cos, sin) */
    if (*a < 0.0) *dist = sqrt(qr * qr + qz * qz);
    else if (*a > L) *dist = sqrt((*a - L) * (*a - L) + *s * *s);
    else *dist = fabs(*s);
}

/* Contact of a sphere (centre x, radius r) with the wall: returns 1 and fills n (unit, from
 * the sphere towards the wall) and delta when delta > -margin (delta > 0: overlap; margin >= 0
 * lets the force loop see contacts that start within half a step), 0 otherwise. *edge is set
 * to 1 when the contact is with the orifice rim (the circular edge), else 0. */
int hf_wall_contact(const hf_wall *w, const double x[3], double r, double margin, double n[3],
                    double *delta, int *edge);

#endif
