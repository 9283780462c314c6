/* Dense LU with partial pivoting, real and complex (the implicit methods' Newton matrices
 * (mu / h) I - J). Row-major, in place; whole rows are swapped, so P A = L U and a solve
 * permutes b first. Complex arithmetic is written out in real pairs (no <complex.h>, whose
 * multiplication checks for infinities on every operation). */
#include <math.h>

#include "kernel.h"

int rpr_lu(double *a, i64 *piv, i64 n)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = k;
        double big = fabs(a[k * n + k]);
        for (i64 i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > big) {
                big = fabs(a[i * n + k]);
                p = i;
            }
        if (big == 0.0)
            return 0;
        piv[k] = p;
        if (p != k)
            for (i64 j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
        const double inv = 1.0 / a[k * n + k];
        for (i64 i = k + 1; i < n; i++) {
            double f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if (f != 0.0)
                for (i64 j = k + 1; j < n; j++)
                    a[i * n + j] -= f * a[k * n + j];
        }
    }
    return 1;
}

/* b in the row order of the factor: the row swaps of piv applied in turn */
static void permute(const i64 *piv, i64 n, double *b)
{
    for (i64 k = 0; k < n; k++) {
        const i64 p = piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
    }
}

void rpr_lu_solve(const double *a, const i64 *piv, i64 n, double *b)
{
    permute(piv, n, b);
    for (i64 k = 0; k < n; k++)
        for (i64 i = k + 1; i < n; i++)
            b[i] -= a[i * n + k] * b[k];
    for (i64 k = n - 1; k >= 0; k--) {
        double acc = b[k];
        for (i64 j = k + 1; j < n; j++)
            acc -= a[k * n + j] * b[j];
        b[k] = acc / a[k * n + k];
    }
}

int rpr_lu_complex(double *a, i64 *piv, i64 n)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = k;
        double big = fabs(a[2 * (k * n + k)]) + fabs(a[2 * (k * n + k) + 1]);
        for (i64 i = k + 1; i < n; i++) {
            double v = fabs(a[2 * (i * n + k)]) + fabs(a[2 * (i * n + k) + 1]);
            if (v > big) {
                big = v;
                p = i;
            }
        }
        if (big == 0.0)
            return 0;
        piv[k] = p;
        if (p != k)
            for (i64 j = 0; j < 2 * n; j++) {
                double t = a[2 * k * n + j];
                a[2 * k * n + j] = a[2 * p * n + j];
                a[2 * p * n + j] = t;
            }
        const double pr = a[2 * (k * n + k)], pi = a[2 * (k * n + k) + 1];
        const double d = pr * pr + pi * pi, ir = pr / d, ii = -pi / d;
        for (i64 i = k + 1; i < n; i++) {
            double *f = a + 2 * (i * n + k);
            const double fr = f[0] * ir - f[1] * ii, fi = f[0] * ii + f[1] * ir;
            f[0] = fr;
            f[1] = fi;
            if (fr != 0.0 || fi != 0.0)
                for (i64 j = k + 1; j < n; j++) {
                    double *x = a + 2 * (i * n + j);
                    const double *u = a + 2 * (k * n + j);
                    x[0] -= fr * u[0] - fi * u[1];
                    x[1] -= fr * u[1] + fi * u[0];
                }
        }
    }
    return 1;
}

void rpr_lu_complex_solve(const double *a, const i64 *piv, i64 n, double *br, double *bi)
{
    permute(piv, n, br);
    permute(piv, n, bi);
    for (i64 k = 0; k < n; k++) {
        for (i64 i = k + 1; i < n; i++) {
            const double *f = a + 2 * (i * n + k);
            br[i] -= f[0] * br[k] - f[1] * bi[k];
            bi[i] -= f[0] * bi[k] + f[1] * br[k];
        }
    }
    for (i64 k = n - 1; k >= 0; k--) {
        double ar = br[k], ai = bi[k];
        for (i64 j = k + 1; j < n; j++) {
            const double *u = a + 2 * (k * n + j);
            ar -= u[0] * br[j] - u[1] * bi[j];
            ai -= u[0] * bi[j] + u[1] * br[j];
        }
        const double *d = a + 2 * (k * n + k);
        const double dd = d[0] * d[0] + d[1] * d[1];
        br[k] = (ar * d[0] + ai * d[1]) / dd;
        bi[k] = (ai * d[0] - ar * d[1]) / dd;
    }
}
