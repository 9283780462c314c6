/* Adaptive DOP853 (Dormand-Prince 8(5,3)) over one output interval, the explicit integrator.
 *
 * Step-size control and error norm follow scipy.integrate.DOP853 (Hairer's combined 5th/3rd
 * order estimate), with a smaller safety factor (SAFETY below); the tableau is scipy's dop853_coefficients, compiled in here
 * (test/test_solver.py compares it with scipy's, exactly). After each accepted step the state
 * is projected onto Phi = 0 and the velocity constraints (rpr_project). The step size ends up
 * set by the stability of the stiffest link modes, not by the tolerance. */
#include <math.h>
#include <string.h>

#include "kernel.h"

#define S 12 /* stages; the 13th evaluation is the first of the next step (FSAL) */

/* step control */
/* of the optimal step factor: 0.7, not scipy's 0.9, because the error estimate of the
 * ringing link modes fluctuates from step to step; at 0.9 a fifth of the steps (3-RPR, atol
 * 1e-8) were rejected, at 0.7 under 1 %, for 20 % fewer evaluations at equal accuracy
 * (benchmarks/bench_accuracy.py) */
static const double SAFETY = 0.7;
static const double MIN_FACTOR = 0.2;       /* smallest shrink after a rejected step */
static const double MAX_FACTOR = 10.0;      /* largest growth after an accepted step */
static const double ERROR_EXPONENT = -1.0 / 8.0; /* 1 / (order + 1) of the error estimate */
static const double FAILED_FACTOR = 0.2;    /* shrink after a non-finite or singular stage */
static const double CLAMP_FRACTION = 1e-3;  /* stretch the last step rather than leave less */
static const double E3_WEIGHT = 0.01;       /* weight of the 3rd-order estimate in the norm */

/* stage coefficients a_sj (row s) */
static const double A[S][S] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0},
    {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0},
    {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0},
    {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0}};

/* 8th-order weights */
static const double B[12] = {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259};

/* stage times c_s */
static const double C[12] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0};

/* 3rd-order error weights (13: with the FSAL stage) */
static const double E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};

/* 5th-order error weights */
static const double E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};

void rpr_dop853_tableau(double *out)
{
    memcpy(out, A, sizeof A);
    out += S * S;
    memcpy(out, B, sizeof B);
    out += S;
    memcpy(out, C, sizeof C);
    out += S;
    memcpy(out, E3, sizeof E3);
    out += S + 1;
    memcpy(out, E5, sizeof E5);
}

/* out = base + h sum_j weights[j] K_j over count rows of K (base NULL: zero) */
static void combine(double *out, const double *base, i64 size, double h, const double *weights,
                    const double *K, i64 count)
{
    if (base)
        memcpy(out, base, sizeof(double) * (size_t)size);
    else
        memset(out, 0, sizeof(double) * (size_t)size);
    for (i64 j = 0; j < count; j++) {
        double w = h * weights[j];
        if (w != 0.0) {
            const double *row = K + j * size;
            for (i64 i = 0; i < size; i++)
                out[i] += w * row[i];
        }
    }
}

/* K (S + 1 rows of 2N), ystage, ynew, err5, err3 (2N each), then the scratch of
 * rpr_accelerations and rpr_project */
static i64 workspace(const rpr_model *m)
{
    const i64 S2 = 2 * rpr_coords(m);
    return (S + 1) * S2 + 4 * S2 + rpr_accelerations_workspace(m) + rpr_project_workspace(m);
}

static i64 interval(const rpr_model *m, const rpr_run_options *opt, const rpr_interval *iv,
                    double *y, double *lam, double *h_io, i64 *stats, double *ws)
{
    const i64 S2 = 2 * rpr_coords(m);
    double *K = ws;
    double *ystage = K + (S + 1) * S2;
    double *ynew = ystage + S2;
    double *err5 = ynew + S2;
    double *err3 = err5 + S2;
    double *acc_ws = err3 + S2;
    double *proj_ws = acc_ws + rpr_accelerations_workspace(m);
    const double t0 = iv->t0, span = iv->span, *dc = iv->dc;
    const double rtol = opt->rtol, atol = opt->atol;
    double h = *h_io, tau = 0.0, drv[9];
    i64 status = RPR_OK;

    rpr_drive_eval(dc, 0.0, drv);
    if (!rpr_accelerations(m, y, t0, drv, K, lam, acc_ws)) {
        status = RPR_SINGULAR;
        goto done;
    }
    i64 steps = 0;
    while (tau < span) {
        if (steps >= opt->max_steps) {
            status = RPR_TOO_MANY_STEPS;
            goto done;
        }
        steps++;
        const double h_free = h;
        if (tau + h >= span || span - (tau + h) < CLAMP_FRACTION * h)
            h = span - tau;
        const int clamped = h < h_free;
        int ok = 1;
        for (int s = 1; s < S; s++) {
            combine(ystage, y, S2, h, A[s], K, s);
            rpr_drive_eval(dc, tau + C[s] * h, drv);
            ok &= rpr_accelerations(m, ystage, t0 + tau + C[s] * h, drv, K + s * S2, lam,
                                    acc_ws);
        }
        combine(ynew, y, S2, h, B, K, S);
        rpr_drive_eval(dc, tau + h, drv);
        ok &= rpr_accelerations(m, ynew, t0 + tau + h, drv, K + S * S2, lam, acc_ws);
        stats[RPR_STAT_EVALUATIONS] += S;
        combine(err5, NULL, S2, 1.0, E5, K, S + 1);
        combine(err3, NULL, S2, 1.0, E3, K, S + 1);
        double e5 = 0.0, e3 = 0.0;
        for (i64 i = 0; i < S2; i++) {
            double sc = atol + rtol * rpr_max(fabs(y[i]), fabs(ynew[i]));
            double a5 = err5[i] / sc, a3 = err3[i] / sc;
            e5 += a5 * a5;
            e3 += a3 * a3;
        }
        double err;
        if (e5 == 0.0 && e3 == 0.0)
            err = 0.0;
        else
            err = h * e5 / sqrt((e5 + E3_WEIGHT * e3) * (double)S2);
        if (!ok || !isfinite(err)) {
            stats[RPR_STAT_REJECTED] += 1;
            h = FAILED_FACTOR * h;
            if (h < iv->h_min) {
                status = RPR_SINGULAR;
                goto done;
            }
            continue;
        }
        if (err < 1.0) {
            const double factor = err == 0.0
                ? MAX_FACTOR : rpr_min(MAX_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
            tau = (clamped || tau + h >= span) ? span : tau + h;
            memcpy(y, ynew, sizeof(double) * (size_t)S2);
            rpr_drive_eval(dc, tau, drv);
            rpr_project(m, y, drv, opt->projection_iterations, proj_ws);
            if (!rpr_accelerations(m, y, t0 + tau, drv, K, lam, acc_ws)) {
                status = RPR_SINGULAR;
                goto done;
            }
            stats[RPR_STAT_ACCEPTED] += 1;
            stats[RPR_STAT_EVALUATIONS] += 1;
            h = clamped ? h_free : h * factor;
        } else {
            stats[RPR_STAT_REJECTED] += 1;
            h = h * rpr_max(MIN_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
            if (h < iv->h_min) {
                status = RPR_STEP_UNDERFLOW;
                goto done;
            }
        }
    }
done:
    *h_io = h;
    return status;
}

const rpr_integrator rpr_dop853 = {
    .name = "dop853",
    .workspace = workspace,
    .interval = interval,
};
