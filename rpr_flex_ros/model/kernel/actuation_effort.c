/* Effort actuation: no driving constraints (the 2n closure rows stay); the effort u_j of
 * each actuated joint enters as a generalised force on its coordinate, Q_q += u_j: a force
 * (N) along the cylinder axis for rho_i, a torque (N m) about A_i for theta_i, a torque
 * (N m) on the platform about P from the ground frame for phi_p (an ideal actuator).
 * drv rows: the efforts, their rates and second derivatives, columns in the order of
 * m->actuated (at most 3); the interval's quintic (rpr_hermite) interpolates them, so
 * equal rows at both ends with zero rates hold them (zero-order hold). */
#include "kernel.h"

static void forces(const rpr_model *m, const double *q, const double *qd, const double *drv,
                   double *force)
{
    (void)q, (void)qd;
    for (i64 j = 0; j < m->n_actuated; j++)
        force[m->actuated[j]] += drv[j];
}

/* no driving rows: nothing to fill */
static void no_constraints(const rpr_model *m, const double *q, const double *drv,
                           double *phi, double *jac)
{
    (void)m, (void)q, (void)drv, (void)phi, (void)jac;
}

static void no_gamma(const rpr_model *m, const double *q, const double *qd, const double *drv,
                     double *out)
{
    (void)m, (void)q, (void)qd, (void)drv, (void)out;
}

static void no_velocity(const rpr_model *m, const double *drv, double *v)
{
    (void)m, (void)drv, (void)v;
}

const rpr_actuation rpr_actuation_effort = {
    .name = "effort",
    .rows = 0,
    .constraints = no_constraints,
    .gamma = no_gamma,
    .velocity = no_velocity,
    .forces = forces,
};
