/* Internal: analytic walls (src/dem/walls.c). */
#ifndef HF_DEM_WALLS_H
#define HF_DEM_WALLS_H

#include "dem/contact.h"

typedef enum hf_wall_type {
    HF_WALL_PLANE,    /* half space: particles live on the side n points to */
    HF_WALL_CYLINDER, /* inner surface of a vertical cylinder (axis along z) */
    HF_WALL_BASE      /* horizontal plate z = p[2] with a central circular orifice */
} hf_wall_type;

typedef struct hf_wall {
    hf_wall_type type; /* kind of surface */
    char name[16];     /* "xlo", "lid", "base", ... for messages and output */
    double p[3];       /* plane: a point; cylinder, base: a point on the axis (base: on the plate) */
    double n[3];       /* plane: unit normal towards the particles */
    double radius;     /* cylinder radius; base: orifice radius (0: no orifice), m */
    double zlo, zhi;   /* cylinder: axial extent, m */
    int plug;          /* base: 1 while the removable plug closes the orifice */
    hf_contact_law law; /* the wall's own stiffness, restitution, friction */
} hf_wall;

/* Constructors (the law is set by the caller). */
hf_wall hf_wall_plane(const char *name, const double p[3], const double n[3]);
hf_wall hf_wall_lid(double z);
hf_wall hf_wall_cylinder(double cx, double cy, double radius, double zlo, double zhi);
hf_wall hf_wall_base(double cx, double cy, double z, double orifice_radius, int plug);

/* Contact of a sphere (centre x, radius r) with the wall: returns 1 and fills n (unit, from
 * the sphere towards the wall) and delta when delta > -margin (delta > 0: overlap; margin >= 0
 * lets the force loop see contacts that start within half a step), 0 otherwise. *edge is set
 * to 1 when the contact is with the orifice rim (the circular edge), else 0. */
int hf_wall_contact(const hf_wall *w, const double x[3], double r, double margin, double n[3],
                    double *delta, int *edge);

#endif
