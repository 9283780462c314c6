/* The phi-functions of a small dense matrix applied to vectors, the linear part of the
 * exponential integrator (exprb.c): phi_0(z) = e^z, phi_k(z) = sum_{i>=0} z^i / (i + k)!,
 * so that h phi_k(h A) x = int_0^h e^{(h - s) A} s^{k-1} / (k - 1)! ds x for k >= 1.
 *
 * Scaling and squaring on vectors: X = h A / 2^s with ||X||_1 <= THETA. The plan holds the
 * matrices E_l = exp(2^l X), l = 0..s-1 (E_0 from its Taylor polynomial of degree 18,
 * Paterson-Stockmeyer; then squarings). Applied to a vector x: phi_j(X) x for j <= k from
 * the Taylor polynomial of phi_k (Horner, degree 18 - k) and phi_j = I / j! + X phi_{j+1};
 * then s doublings (Skaflestad & Wright 2009, Appl. Numer. Math. 59(3))
 *   phi_j(2Y) x = 2^-j [ e^Y phi_j(Y) x + sum_{i=1..j} phi_i(Y) x / (j - i)! ],
 * one product with E_l per j and level. The level before the last gives the same functions
 * at h / 2. A matrix product costs as much as n of these products with a vector, so forming
 * the five phi-functions as matrices (squaring all of them) would cost about twice as much.
 * Truncation: every series is cut after degree 18 (counting from phi_0), THETA^19 / 19!
 * relative to its leading term: < 1e-16 (times k! <= 120 for phi_k).
 *
 * Matrices are stored transposed, so that a product with a vector runs along rows (axpy,
 * vectorised; the order of each sum is fixed, so results do not depend on the CPU).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

#define EXP_DEGREE 18                 /* every series is cut after this degree of phi_0 */
static const double THETA = 1.0;      /* ||X||_1 after scaling */

/* out = M x for M stored transposed (mt = M^T, n x n): rows of mt scaled by x, summed in
 * order, four per pass */
static void matvec_t(const double *mt, const double *x, double *out, i64 n)
{
    memset(out, 0, sizeof(double) * (size_t)n);
    i64 j = 0;
    for (; j + 4 <= n; j += 4) {
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
        const double *r0 = mt + j * n, *r1 = r0 + n, *r2 = r1 + n, *r3 = r2 + n;
        for (i64 i = 0; i < n; i++)
            out[i] = (((out[i] + x0 * r0[i]) + x1 * r1[i]) + x2 * r2[i]) + x3 * r3[i];
    }
    for (; j < n; j++) {
        const double x0 = x[j], *r0 = mt + j * n;
        for (i64 i = 0; i < n; i++)
            out[i] += x0 * r0[i];
    }
}

/* c = a b (n x n, row-major; c must not alias a or b): row i of c is b^T's product with
 * row i of a */
static void matmul(const double *a, const double *b, double *c, i64 n)
{
    for (i64 i = 0; i < n; i++)
        matvec_t(b, a + i * n, c + i * n, n);
}

i64 rpr_phi_plan_size(i64 n) { return (RPR_PHI_MAX_LEVELS + 1) * n * n; }

i64 rpr_phi_workspace(i64 n) { return 5 * n * n + 2 * (RPR_PHI_MAX_ORDER + 1) * n + n; }

int rpr_phi_prepare(const double *a, i64 n, double h, rpr_phi_plan *plan, double *ws)
{
    const i64 nn = n * n;
    double norm = 0.0;
    for (i64 j = 0; j < n; j++) {
        double col = 0.0;
        for (i64 i = 0; i < n; i++)
            col += fabs(a[i * n + j]);
        norm = rpr_max(norm, fabs(h) * col);
    }
    if (!isfinite(norm))
        return 0;
    /* at least one doubling: the h / 2 functions are its input */
    int s = norm > 2.0 * THETA ? (int)ceil(log2(norm / THETA)) : 1;
    if (s > RPR_PHI_MAX_LEVELS)
        return 0;
    plan->n = n;
    plan->levels = s;
    double *Xt = plan->data, *E = Xt + nn;
    double *X2 = ws, *X3 = X2 + nn, *X4 = X3 + nn, *t = X4 + nn, *acc = t + nn;
    const double scale = ldexp(h, -s);
    for (i64 i = 0; i < n; i++)
        for (i64 j = 0; j < n; j++)
            Xt[j * n + i] = scale * a[i * n + j];
    /* E_0^T = exp(X^T) = sum_{i<=18} (X^T)^i / i!, Horner in (X^T)^4 over chunks of 4 */
    matmul(Xt, Xt, X2, n);
    matmul(X2, Xt, X3, n);
    matmul(X2, X2, X4, n);
    const double *pw[4] = {NULL, Xt, X2, X3};
    double coef[EXP_DEGREE + 1];
    coef[0] = 1.0;
    for (int i = 1; i <= EXP_DEGREE; i++)
        coef[i] = coef[i - 1] / (double)i;
    for (int c = EXP_DEGREE / 4 * 4; c >= 0; c -= 4) {
        const int count = c + 4 <= EXP_DEGREE ? 4 : EXP_DEGREE - c + 1;
        if (c + 4 <= EXP_DEGREE)
            matmul(X4, acc, t, n);
        else
            memset(t, 0, sizeof(double) * (size_t)nn);
        for (i64 i = 0; i < nn; i++) {
            double v = t[i];
            for (int j = 1; j < count; j++)
                v += coef[c + j] * pw[j][i];
            acc[i] = v;
        }
        for (i64 i = 0; i < n; i++)
            acc[i * n + i] += coef[c];
    }
    memcpy(E, acc, sizeof(double) * (size_t)nn);
    for (int l = 1; l < s; l++)
        matmul(E + (l - 1) * nn, E + (l - 1) * nn, E + l * nn, n);
    return 1;
}

void rpr_phi_apply(const rpr_phi_plan *plan, const double *x, i64 k, double *out,
                   double *half, double *ws)
{
    const i64 n = plan->n;
    const double *Xt = plan->data, *E = Xt + n * n;
    double *a = ws + 5 * n * n, *next = a + (RPR_PHI_MAX_ORDER + 1) * n, *t = next
        + (RPR_PHI_MAX_ORDER + 1) * n;
    /* a_j = phi_j(X) x (rows j = 1..k of a): phi_k by Horner, then downwards */
    double f = 1.0; /* 1 / (i + k)! for i = degree, downwards */
    const int degree = EXP_DEGREE - (int)k;
    for (int i = 1; i <= degree + (int)k; i++)
        f /= (double)i;
    double *ak = a + k * n;
    for (i64 i = 0; i < n; i++)
        ak[i] = f * x[i];
    for (int i = degree - 1; i >= 0; i--) {
        f *= (double)(i + 1 + k);
        matvec_t(Xt, ak, t, n);
        for (i64 q = 0; q < n; q++)
            ak[q] = t[q] + f * x[q];
    }
    double inv = 1.0; /* 1 / j! */
    for (i64 j = 2; j <= k; j++)
        inv /= (double)j;
    for (i64 j = k - 1; j >= 1; j--) {
        inv *= (double)(j + 1);
        matvec_t(Xt, a + (j + 1) * n, t, n);
        for (i64 q = 0; q < n; q++)
            a[j * n + q] = t[q] + inv * x[q];
    }
    /* doublings with E_l */
    for (int l = 0; l < plan->levels; l++) {
        if (half && l == plan->levels - 1)
            memcpy(half, a + n, sizeof(double) * (size_t)(k * n));
        for (i64 j = 1; j <= k; j++) {
            double *nj = next + j * n;
            matvec_t(E + l * n * n, a + j * n, nj, n);
            double w = 1.0; /* 1 / (j - i)! for i = j, j - 1, .. */
            for (i64 i = j; i >= 1; i--) {
                const double *ai = a + i * n;
                for (i64 q = 0; q < n; q++)
                    nj[q] += w * ai[q];
                w /= (double)(j - i + 1);
            }
            const double down = ldexp(1.0, -(int)j);
            for (i64 q = 0; q < n; q++)
                nj[q] *= down;
        }
        memcpy(a + n, next + n, sizeof(double) * (size_t)(k * n));
    }
    memcpy(out, a + n, sizeof(double) * (size_t)(k * n));
}

i64 rpr_phi_functions(const double *a, i64 n, double h, i64 p, double *out, double *half)
{
    if (p < 1 || p > RPR_PHI_MAX_ORDER)
        return RPR_BAD_OPTION;
    double *mem = malloc(sizeof(double) * (size_t)(rpr_phi_plan_size(n) + rpr_phi_workspace(n)
                                                  + 3 * p * n));
    if (!mem)
        return RPR_NO_MEMORY;
    rpr_phi_plan plan = {0, 0, mem};
    double *ws = mem + rpr_phi_plan_size(n), *col = ws + rpr_phi_workspace(n);
    double *ph = col + n, *phh = ph + p * n;
    i64 status = RPR_BAD_OPTION;
    if (rpr_phi_prepare(a, n, h, &plan, ws)) {
        for (i64 c = 0; c < n; c++) {
            memset(col, 0, sizeof(double) * (size_t)n);
            col[c] = 1.0;
            rpr_phi_apply(&plan, col, p, ph, phh, ws);
            for (i64 j = 0; j < p; j++)
                for (i64 i = 0; i < n; i++) {
                    out[(j * n + i) * n + c] = ph[j * n + i];
                    if (half)
                        half[(j * n + i) * n + c] = phh[j * n + i];
                }
        }
        status = RPR_OK;
    }
    free(mem);
    return status;
}
