/* Eigenvalue mirroring of a batch of small symmetric matrices, for seaway's RTI backend.
 *
 * H_c = V max(|Lambda|, eps) V' for each symmetric block H = V Lambda V' (the
 * convexification of the exact Lagrangian Hessian blocks). The eigendecomposition is
 * cyclic Jacobi warm-started from the eigenvectors of the previous call for the same
 * block (kept by the caller in V): the stage Hessians change little between SQP
 * iterations and control steps, so V' H V is nearly diagonal and one or two sweeps
 * finish it, where LAPACK's dsyev takes about 20 us for each 12 x 12 block. A group
 * whose eigenvalues all exceed eps (a Cholesky test) is left as it is, without Jacobi.
 * Matrices are row-major, n <= 16.
 */
#include <math.h>
#include <string.h>

#define NMAX 16

/* Re-orthonormalize the columns of v (n x n, row-major) by modified Gram-Schmidt,
 * so that rounding does not accumulate over many warm starts. Returns 0 if a column
 * became degenerate. */
static int orthonormalize(int n, double *v) {
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < j; ++i) {
            double d = 0.0;
            for (int k = 0; k < n; ++k) d += v[k * n + i] * v[k * n + j];
            for (int k = 0; k < n; ++k) v[k * n + j] -= d * v[k * n + i];
        }
        double nrm = 0.0;
        for (int k = 0; k < n; ++k) nrm += v[k * n + j] * v[k * n + j];
        if (!(nrm > 1e-12)) return 0;
        nrm = 1.0 / sqrt(nrm);
        for (int k = 0; k < n; ++k) v[k * n + j] *= nrm;
    }
    return 1;
}

/* Cyclic Jacobi on the symmetric a (n x n, row-major, overwritten by the rotated
 * matrix), accumulating the rotations into the columns of v. Returns the sweeps done,
 * or -1 if the off-diagonal part did not vanish (relative 1e-24 in squares). */
static int jacobi(int n, double *a, double *v) {
    for (int sweep = 0; sweep < 30; ++sweep) {
        double off = 0.0, tot = 0.0;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                double x = a[i * n + j] * a[i * n + j];
                tot += x;
                if (i != j) off += x;
            }
        if (off <= 1e-24 * tot) return sweep;
        for (int p = 0; p < n - 1; ++p)
            for (int q = p + 1; q < n; ++q) {
                double apq = a[p * n + q];
                if (apq == 0.0) continue;
                double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                double t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; ++k) {
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; ++k) {
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; ++k) {
                    double vkp = v[k * n + p], vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
    }
    return -1;
}

/* 1 if the symmetric a (n x n, row-major) minus eps I is positive definite (Cholesky
 * with positive pivots): then every eigenvalue exceeds eps and mirroring leaves a as
 * it is. */
static int above_eps(int n, const double *a, double eps) {
    double l[NMAX * NMAX];
    for (int j = 0; j < n; ++j) {
        double d = a[j * n + j] - eps;
        for (int k = 0; k < j; ++k) d -= l[j * n + k] * l[j * n + k];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        l[j * n + j] = d;
        for (int i = j + 1; i < n; ++i) {
            double x = a[i * n + j];
            for (int k = 0; k < j; ++k) x -= l[i * n + k] * l[j * n + k];
            l[i * n + j] = x / d;
        }
    }
    return 1;
}

/* For each of the nblk blocks of h (nblk x n x n): symmetrize and mirror each of the
 * ngrp index groups (group g holds the gsize[g] indices listed next in gidx; entries
 * between groups are taken as zero, as they are structurally in the MPCC stage
 * Hessian), warm-started from v when warm != 0, else from the identity (v, of
 * nblk x sum gsize[g]^2, gets the new eigenvectors); write the result to hc.
 * Returns the total number of Jacobi sweeps, or -1 if a block did not converge or
 * was not finite. */
int seaway_mirror(int nblk, int n, const double *h, double *v, double eps, int warm,
                  double *hc, int ngrp, const int *gsize, const int *gidx) {
    double a[NMAX * NMAX], hg[NMAX * NMAX], tmp[NMAX * NMAX], lam[NMAX];
    int vsize = 0;
    for (int g = 0; g < ngrp; ++g) {
        if (gsize[g] > NMAX) return -1;
        vsize += gsize[g] * gsize[g];
    }
    int total = 0;
    for (int b = 0; b < nblk; ++b) {
        const double *hb = h + (size_t) b * n * n;
        double *out = hc + (size_t) b * n * n;
        double *vb = v + (size_t) b * vsize;
        for (int i = 0; i < n * n; ++i) {
            if (!isfinite(hb[i])) return -1;
            out[i] = 0.0;
        }
        const int *idx = gidx;
        for (int g = 0; g < ngrp; ++g) {
            int m = gsize[g];
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < m; ++j)
                    hg[i * m + j] = 0.5 * (hb[idx[i] * n + idx[j]] + hb[idx[j] * n + idx[i]]);
            if (above_eps(m, hg, eps)) {
                /* nothing to mirror: the group as it is (its eigenvectors in v are kept
                 * for the next warm start) */
                for (int i = 0; i < m; ++i)
                    for (int j = 0; j < m; ++j) out[idx[i] * n + idx[j]] = hg[i * m + j];
                vb += m * m;
                idx += m;
                continue;
            }
            if (!warm || !orthonormalize(m, vb)) {
                memset(vb, 0, sizeof(double) * m * m);
                for (int i = 0; i < m; ++i) vb[i * m + i] = 1.0;
            }
            /* a = V' hg V */
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < m; ++j) {
                    double x = 0.0;
                    for (int k = 0; k < m; ++k) x += hg[i * m + k] * vb[k * m + j];
                    tmp[i * m + j] = x;
                }
            for (int i = 0; i < m; ++i)
                for (int j = i; j < m; ++j) {
                    double x = 0.0;
                    for (int k = 0; k < m; ++k) x += vb[k * m + i] * tmp[k * m + j];
                    a[i * m + j] = x;
                    a[j * m + i] = x;
                }
            int sw = jacobi(m, a, vb);
            if (sw < 0) return -1;
            total += sw;
            for (int i = 0; i < m; ++i) {
                double l = fabs(a[i * m + i]);
                lam[i] = l > eps ? l : eps;
            }
            /* out[idx, idx] = V diag(lam) V' */
            for (int i = 0; i < m; ++i)
                for (int j = i; j < m; ++j) {
                    double x = 0.0;
                    for (int k = 0; k < m; ++k) x += vb[i * m + k] * lam[k] * vb[j * m + k];
                    out[idx[i] * n + idx[j]] = x;
                    out[idx[j] * n + idx[i]] = x;
                }
            vb += m * m;
            idx += m;
        }
    }
    return total;
}
