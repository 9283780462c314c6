/* The drive (trajectory.py): the reference circle of Eq (22), rigid inverse kinematics of a
 * chain with rates, and the quintic Hermite polynomial that interpolates the drive samples
 * over an output interval (C2 across intervals), with its evaluation. */
#include <math.h>

#include "kernel.h"

/* x ** 3, ** 4, ** 5 as numba evaluated a constant integer power (square-and-multiply) */
static double pow3(double h) { return h * (h * h); }
static double pow4(double h) { double h2 = h * h; return h2 * h2; }
static double pow5(double h) { double h2 = h * h; return h * (h2 * h2); }

void rpr_drive_eval(const double *dc, double tau, double *out)
{
    for (int k = 0; k < 3; k++) {
        const double *c = dc + 6 * k;
        out[0 * 3 + k] = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
        out[1 * 3 + k] = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])));
        out[2 * 3 + k] = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]));
    }
}

void rpr_hermite(double h, const double *start, const double *end, double *dc)
{
    for (int k = 0; k < 3; k++) {
        double p0 = start[k], v0 = start[3 + k], a0 = start[6 + k];
        double p1 = end[k], v1 = end[3 + k], a1 = end[6 + k];
        double *d = dc + 6 * k;
        d[0] = p0;
        d[1] = v0;
        d[2] = 0.5 * a0;
        d[3] = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h * h) / (2 * pow3(h));
        d[4] = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h * h) / (2 * pow4(h));
        d[5] = (12 * (p1 - p0) - 6 * (v1 + v0) * h - (a0 - a1) * h * h) / (2 * pow5(h));
    }
}

void rpr_circle(const double *t, i64 count, double cx, double cy, double radius, double omega,
                double phi, double *out)
{
    for (i64 k = 0; k < count; k++) {
        double c = cos(omega * t[k]), s = sin(omega * t[k]);
        double *o = out + 9 * k;
        o[0] = cx + radius * c;
        o[1] = cy + radius * s;
        o[2] = phi;
        o[3] = -radius * omega * s;
        o[4] = radius * omega * c;
        o[5] = 0.0;
        o[6] = -radius * omega * omega * c;
        o[7] = -radius * omega * omega * s;
        o[8] = 0.0;
    }
}

void rpr_chain_ik(const double *pose, i64 count, double ax, double ay, double phi_i, double r_pc,
                  double length, double *out)
{
    for (i64 k = 0; k < count; k++) {
        const double *p = pose + 9 * k;
        double *o = out + 6 * k;
        double phi = phi_i + p[2];
        double dphi = p[5], ddphi = p[8];
        double ex = cos(phi), ey = sin(phi);
        double nx = -ey, ny = ex;
        double dx = p[0] + r_pc * ex - ax;
        double dy = p[1] + r_pc * ey - ay;
        double vx = p[3] + r_pc * dphi * nx;
        double vy = p[4] + r_pc * dphi * ny;
        double wx = p[6] + r_pc * ddphi * nx - r_pc * dphi * dphi * ex;
        double wy = p[7] + r_pc * ddphi * ny - r_pc * dphi * dphi * ey;
        double d2 = dx * dx + dy * dy;
        double d = sqrt(d2);
        double dot = dx * vx + dy * vy;
        double cross = dx * vy - dy * vx;
        o[0] = d - length;
        o[1] = atan2(dy, dx);
        o[2] = dot / d;
        o[3] = cross / d2;
        o[4] = (vx * vx + vy * vy + dx * wx + dy * wy) / d - dot * dot / (d2 * d);
        o[5] = (dx * wy - dy * wx) / d2 - 2.0 * cross * dot / (d2 * d2);
    }
}

void rpr_reference_drive(const rpr_model *m, const rpr_reference *ref, double t, double *drive)
{
    double pose[9], ik[6];
    const double *chain = m->chains + 3 * m->driven;
    rpr_circle(&t, 1, ref->centre[0], ref->centre[1], ref->radius, ref->omega,
               ref->orientation, pose);
    rpr_chain_ik(pose, 1, chain[0], chain[1], chain[2], m->attachment_radius, m->length, ik);
    for (int d = 0; d < 3; d++) {
        drive[3 * d] = ik[2 * d];
        drive[3 * d + 1] = ik[2 * d + 1];
        drive[3 * d + 2] = pose[3 * d + 2];
    }
}
