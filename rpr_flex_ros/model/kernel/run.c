/* The output-grid loop every integrator shares (integrator.py): per interval the quintic
 * drive through the samples at both ends, the method's `interval` (registry.c), then at the
 * output time the closure residual, the rows of the results and the checks (finite state,
 * residual bound, stroke). The drive samples are given, or computed here from the built-in
 * reference (the stepping API's default: no second call per interval). One call integrates
 * any number of intervals: the batch API passes the whole grid, the stepping API one
 * interval, carrying the step size, so both give the same numbers on the same grid. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

/* the step floor: this fraction of max(1 s, |last grid time|) */
static const double STEP_FLOOR = 1e-14;

static int all_finite(const double *v, i64 n)
{
    for (i64 i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static const rpr_integrator *integrator_of(const rpr_model *m, const rpr_run_options *opt)
{
    if (opt->method < 0 || opt->method >= RPR_N_METHODS || rpr_check_model(m) != RPR_OK)
        return NULL;
    return rpr_integrators[opt->method];
}

/* lam (mc), the residual's scratch, the method's scratch */
i64 rpr_run_workspace(const rpr_model *m, const rpr_run_options *opt)
{
    const rpr_integrator *integ = integrator_of(m, opt);
    if (!integ)
        return -1;
    return rpr_cons(m) + rpr_project_workspace(m) + integ->workspace(m);
}

i64 rpr_run_memory(const rpr_model *m, const rpr_run_options *opt)
{
    const rpr_integrator *integ = integrator_of(m, opt);
    if (!integ)
        return -1;
    return integ->memory ? integ->memory(m) : 0;
}

i64 rpr_run(const rpr_model *m, const rpr_run_options *opt, rpr_run_io *io)
{
    const rpr_integrator *integ = integrator_of(m, opt);
    memset(io->stats, 0, sizeof io->stats);
    io->stroke_chain = -1;
    io->k = 0;
    if (!integ || io->n_grid < 1)
        return RPR_BAD_OPTION;
    const i64 N = rpr_coords(m), mc = rpr_cons(m), S2 = 2 * N;
    const i64 n = m->n, n_grid = io->n_grid;
    const double *t_grid = io->t_grid;
    const i64 size = rpr_run_workspace(m, opt);
    double *mem = io->workspace, *allocated = NULL;
    if (!mem) {
        mem = allocated = malloc(sizeof(double) * (size_t)size);
        if (!mem)
            return RPR_NO_MEMORY;
    } else if (io->workspace_size < size) {
        return RPR_BAD_OPTION;
    }
    const i64 memory = integ->memory ? integ->memory(m) : 0;
    if (memory > 0 && (!io->memory || io->memory_size < memory)) {
        free(allocated);
        return RPR_BAD_OPTION;
    }
    double *lam = mem, *res_ws = lam + mc, *method_ws = res_ws + rpr_project_workspace(m);
    double *y = io->y, h = io->h, drv[9];
    i64 status = RPR_OK, k;
    rpr_interval iv;
    iv.memory = memory > 0 ? io->memory : NULL;
    iv.h_min = STEP_FLOOR * rpr_max(1.0, fabs(t_grid[n_grid - 1]));

    for (k = 0; k < n_grid - 1; k++) {
        const double t0 = t_grid[k], t1 = t_grid[k + 1];
        if (io->reference)
            rpr_reference_drive(m, io->reference, t1, io->drives + 9 * (k + 1));
        rpr_hermite(t1 - t0, io->drives + 9 * k, io->drives + 9 * (k + 1), iv.dc);
        iv.t0 = t0;
        iv.span = t1 - t0;
        status = integ->interval(m, opt, &iv, y, lam, &h, io->stats, method_ws);
        if (status != RPR_OK)
            goto done;
        /* interval done: y is at t1, lam evaluated there */
        rpr_drive_eval(iv.dc, iv.span, drv);
        double res = rpr_closure_residual_ws(m, y, drv, res_ws);
        memcpy(io->out_y + (k + 1) * S2, y, sizeof(double) * (size_t)S2);
        memcpy(io->out_lam + (k + 1) * mc, lam, sizeof(double) * (size_t)mc);
        io->out_res[k + 1] = res;
        if (!all_finite(y, S2) || !all_finite(lam, mc)) {
            status = RPR_SINGULAR;
            goto done;
        }
        if (res > opt->max_residual) {
            status = RPR_DRIFT;
            goto done;
        }
        for (i64 i = 0; i < n; i++) {
            if (y[i] < 0.0 || y[i] > m->length) {
                io->stroke_chain = i;
                status = RPR_STROKE;
                goto done;
            }
        }
    }
    k = n_grid - 1;
done:
    free(allocated);
    io->h = h;
    io->k = k;
    return status;
}
