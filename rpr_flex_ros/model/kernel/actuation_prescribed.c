/* The paper's actuation: the driving coordinates rho_d, theta_d of the driven chain and the
 * platform angle phi_p follow the drive (Eqs 23-25), three moving constraints whose
 * multipliers are the actuator force on rho_d (N), the actuator torque on theta_d (N m) and
 * the torque that holds phi_p (N m). drv rows: pos, vel, acc of (rho_d, theta_d, phi_p). */
#include "kernel.h"

/* the constrained coordinates, in the order of the drive's columns */
static void driven_indices(const rpr_model *m, i64 *idx)
{
    idx[0] = m->driven;
    idx[1] = rpr_theta(m, m->driven);
    idx[2] = rpr_platform(m) + 2;
}

static void constraints(const rpr_model *m, const double *q, const double *drv, double *phi,
                        double *jac)
{
    const i64 N = rpr_coords(m);
    i64 idx[3];
    driven_indices(m, idx);
    for (int k = 0; k < 3; k++) {
        phi[k] = q[idx[k]] - drv[k];
        jac[k * N + idx[k]] = 1.0;
    }
}

/* Phi'' = q''_d - drive acceleration: gamma is the drive acceleration */
static void gamma_rows(const rpr_model *m, const double *q, const double *qd,
                       const double *drv, double *out)
{
    (void)m, (void)q, (void)qd;
    for (int k = 0; k < 3; k++)
        out[k] = drv[6 + k];
}

static void velocity(const rpr_model *m, const double *drv, double *v)
{
    (void)m;
    for (int k = 0; k < 3; k++)
        v[k] -= drv[3 + k];
}

const rpr_actuation rpr_actuation_prescribed = {
    .name = "prescribed",
    .rows = 3,
    .constraints = constraints,
    .gamma = gamma_rows,
    .velocity = velocity,
    .forces = 0,
};
