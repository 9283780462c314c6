/* The tables of the kernel: method id -> integrator, actuation id -> actuation mode (each
 * entry defined in its own file), and the names Python reads them, the statuses, the
 * counters and the layout entries by. Adding an integrator or an actuation mode: its id in
 * kernel.h's enum, its file, one line here. */
#include <stddef.h>

#include "kernel.h"

extern const rpr_integrator rpr_dop853;
extern const rpr_integrator rpr_radau;
extern const rpr_integrator rpr_exprb;
extern const rpr_actuation rpr_actuation_prescribed;
extern const rpr_actuation rpr_actuation_effort;

const rpr_integrator *const rpr_integrators[RPR_N_METHODS] = {
    [RPR_METHOD_DOP853] = &rpr_dop853,
    [RPR_METHOD_RADAU] = &rpr_radau,
    [RPR_METHOD_EXPRB] = &rpr_exprb,
};

const rpr_actuation *const rpr_actuations[RPR_N_ACTUATIONS] = {
    [RPR_ACTUATION_PRESCRIBED] = &rpr_actuation_prescribed,
    [RPR_ACTUATION_EFFORT] = &rpr_actuation_effort,
};

static const char *const status_names[RPR_N_STATUS] = {
    [RPR_OK] = "ok",
    [RPR_SINGULAR] = "singular",
    [RPR_STEP_UNDERFLOW] = "step_underflow",
    [RPR_TOO_MANY_STEPS] = "too_many_steps",
    [RPR_STROKE] = "stroke",
    [RPR_DRIFT] = "drift",
    [RPR_NO_MEMORY] = "no_memory",
    [RPR_BAD_OPTION] = "bad_option",
};

static const char *const stat_names[RPR_N_STATS] = {
    [RPR_STAT_ACCEPTED] = "accepted",
    [RPR_STAT_REJECTED] = "rejected",
    [RPR_STAT_EVALUATIONS] = "evaluations",
    [RPR_STAT_FACTORISATIONS] = "factorisations",
    [RPR_STAT_JACOBIANS] = "jacobians",
    [RPR_STAT_PHI] = "phi",
};

static const char *const layout_names[RPR_N_LAYOUT] = {
    [RPR_LAYOUT_COORDINATES] = "coordinates",
    [RPR_LAYOUT_RHO] = "rho",
    [RPR_LAYOUT_THETA] = "theta",
    [RPR_LAYOUT_PLATFORM] = "platform",
    [RPR_LAYOUT_ETA] = "eta",
    [RPR_LAYOUT_CONSTRAINTS] = "constraints",
    [RPR_LAYOUT_CLOSURE_ROWS] = "closure_rows",
    [RPR_LAYOUT_DRIVING_ROWS] = "driving_rows",
    [RPR_LAYOUT_DRIVING] = "driving",
};

/* names by id, NULL past the last one (how Python enumerates them) */
const char *rpr_status_name(i64 status)
{
    return status >= 0 && status < RPR_N_STATUS ? status_names[status] : NULL;
}

const char *rpr_method_name(i64 method)
{
    return method >= 0 && method < RPR_N_METHODS ? rpr_integrators[method]->name : NULL;
}

const char *rpr_actuation_name(i64 actuation)
{
    return actuation >= 0 && actuation < RPR_N_ACTUATIONS ? rpr_actuations[actuation]->name
                                                          : NULL;
}

const char *rpr_stat_name(i64 stat)
{
    return stat >= 0 && stat < RPR_N_STATS ? stat_names[stat] : NULL;
}

const char *rpr_layout_name(i64 entry)
{
    return entry >= 0 && entry < RPR_N_LAYOUT ? layout_names[entry] : NULL;
}

i64 rpr_actuation_rows(i64 actuation)
{
    return actuation >= 0 && actuation < RPR_N_ACTUATIONS ? rpr_actuations[actuation]->rows : -1;
}

void rpr_struct_sizes(i64 *out)
{
    out[0] = (i64)sizeof(rpr_model);
    out[1] = (i64)sizeof(rpr_run_options);
    out[2] = (i64)sizeof(rpr_run_io);
    out[3] = (i64)sizeof(rpr_reference);
}
