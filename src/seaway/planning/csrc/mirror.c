/* Eigenvalue mirroring of a batch of small symmetric matrices, for seaway's RTI backend.
 *
 * H_c = V max(|Lambda|, eps) V' for each symmetric block H = V Lambda V' (the
 * convexification of the exact Lagrangian Hessian blocks). The eigendecomposition is
 * Householder tridiagonalization and the implicit QL method (EISPACK tred2 / tql2),
 * about 2 us for a 9 x 9 group, where LAPACK's dsyev takes about 20 us for a 12 x 12
 * block and cyclic Jacobi (the method before 2026-12-20, warm-started from the previous
 * eigenvectors) 3-4 sweeps, 3x the time, at the SQP iterations where the multipliers
 * make many blocks indefinite. A group whose eigenvalues all exceed eps (a Cholesky
 * test) is left as it is. Matrices are row-major, n <= 16.
 */
#include <math.h>
#include <string.h>

#define NMAX 16

/* Eigendecomposition of the symmetric a (n x n, row-major) by Householder reduction to
 * tridiagonal form and the implicit QL method (EISPACK tred2 / tql2, as in JAMA):
 * a = V diag(d) V' with the eigenvectors in the columns of V (row-major). Returns the QL
 * iterations done, or -1 if an eigenvalue took more than 30. */
static int tred2_tql2(int n, const double *a, double *V, double *d) {
    double e[NMAX];
    for (int i = 0; i < n * n; ++i) V[i] = a[i];
#define VV(i, j) V[(i) * n + (j)]
    for (int j = 0; j < n; ++j) d[j] = VV(n - 1, j);
    for (int i = n - 1; i > 0; --i) {
        double scale = 0.0, h = 0.0;
        for (int k = 0; k < i; ++k) scale += fabs(d[k]);
        if (scale == 0.0) {
            e[i] = d[i - 1];
            for (int j = 0; j < i; ++j) {
                d[j] = VV(i - 1, j);
                VV(i, j) = 0.0;
                VV(j, i) = 0.0;
            }
        } else {
            for (int k = 0; k < i; ++k) {
                d[k] /= scale;
                h += d[k] * d[k];
            }
            double f = d[i - 1], g = sqrt(h);
            if (f > 0) g = -g;
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            for (int j = 0; j < i; ++j) e[j] = 0.0;
            for (int j = 0; j < i; ++j) {
                f = d[j];
                VV(j, i) = f;
                g = e[j] + VV(j, j) * f;
                for (int k = j + 1; k <= i - 1; ++k) {
                    g += VV(k, j) * d[k];
                    e[k] += VV(k, j) * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for (int j = 0; j < i; ++j) {
                e[j] /= h;
                f += e[j] * d[j];
            }
            double hh = f / (h + h);
            for (int j = 0; j < i; ++j) e[j] -= hh * d[j];
            for (int j = 0; j < i; ++j) {
                f = d[j];
                g = e[j];
                for (int k = j; k <= i - 1; ++k) VV(k, j) -= (f * e[k] + g * d[k]);
                d[j] = VV(i - 1, j);
                VV(i, j) = 0.0;
            }
        }
        d[i] = h;
    }
    for (int i = 0; i < n - 1; ++i) {
        VV(n - 1, i) = VV(i, i);
        VV(i, i) = 1.0;
        double h = d[i + 1];
        if (h != 0.0) {
            for (int k = 0; k <= i; ++k) d[k] = VV(k, i + 1) / h;
            for (int j = 0; j <= i; ++j) {
                double g = 0.0;
                for (int k = 0; k <= i; ++k) g += VV(k, i + 1) * VV(k, j);
                for (int k = 0; k <= i; ++k) VV(k, j) -= g * d[k];
            }
        }
        for (int k = 0; k <= i; ++k) VV(k, i + 1) = 0.0;
    }
    for (int j = 0; j < n; ++j) {
        d[j] = VV(n - 1, j);
        VV(n - 1, j) = 0.0;
    }
    VV(n - 1, n - 1) = 1.0;
    /* tql2 */
    for (int i = 1; i < n; ++i) e[i - 1] = e[i];
    e[n - 1] = 0.0;
    double f = 0.0, tst1 = 0.0;
    const double eps = 2.220446049250313e-16;
    int total = 0;
    for (int l = 0; l < n; ++l) {
        double t = fabs(d[l]) + fabs(e[l]);
        if (t > tst1) tst1 = t;
        int m = l;
        while (m < n) {
            if (fabs(e[m]) <= eps * tst1) break;
            ++m;
        }
        if (m > l) {
            int iter = 0;
            do {
                if (++iter > 30) return -1;
                double g = d[l];
                double p = (d[l + 1] - g) / (2.0 * e[l]);
                double r = hypot(p, 1.0);
                if (p < 0) r = -r;
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                double dl1 = d[l + 1];
                double h = g - d[l];
                for (int i = l + 2; i < n; ++i) d[i] -= h;
                f += h;
                p = d[m];
                double c = 1.0, c2 = 1.0, c3 = 1.0, el1 = e[l + 1], s = 0.0, s2 = 0.0;
                for (int i = m - 1; i >= l; --i) {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    g = c * e[i];
                    h = c * p;
                    r = hypot(p, e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    for (int k = 0; k < n; ++k) {
                        h = VV(k, i + 1);
                        VV(k, i + 1) = s * VV(k, i) + c * h;
                        VV(k, i) = c * VV(k, i) - s * h;
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
            } while (fabs(e[l]) > eps * tst1);
            total += iter;
        }
        d[l] += f;
        e[l] = 0.0;
    }
#undef VV
    return total;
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
 * Hessian); write the result to hc. Returns the total number of QL iterations, or -1
 * if a block did not converge or was not finite. */
int seaway_mirror(int nblk, int n, const double *h, double eps, double *hc, int ngrp,
                  const int *gsize, const int *gidx) {
    double hg[NMAX * NMAX], V[NMAX * NMAX], lam[NMAX];
    for (int g = 0; g < ngrp; ++g)
        if (gsize[g] > NMAX) return -1;
    int total = 0;
    for (int b = 0; b < nblk; ++b) {
        const double *hb = h + (size_t) b * n * n;
        double *out = hc + (size_t) b * n * n;
        for (int i = 0; i < n * n; ++i) {
            if (!isfinite(hb[i])) return -1;
            out[i] = 0.0;
        }
        const int *idx = gidx;
        for (int g = 0; g < ngrp; idx += gsize[g], ++g) {
            int m = gsize[g];
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < m; ++j)
                    hg[i * m + j] = 0.5 * (hb[idx[i] * n + idx[j]] + hb[idx[j] * n + idx[i]]);
            if (above_eps(m, hg, eps)) {          /* nothing to mirror: the group as it is */
                for (int i = 0; i < m; ++i)
                    for (int j = 0; j < m; ++j) out[idx[i] * n + idx[j]] = hg[i * m + j];
                continue;
            }
            int it = tred2_tql2(m, hg, V, lam);
            if (it < 0) return -1;
            total += it;
            for (int i = 0; i < m; ++i) {
                double l = fabs(lam[i]);
                lam[i] = l > eps ? l : eps;
            }
            /* out[idx, idx] = V diag(lam) V' */
            for (int i = 0; i < m; ++i)
                for (int j = i; j < m; ++j) {
                    double x = 0.0;
                    for (int k = 0; k < m; ++k) x += V[i * m + k] * lam[k] * V[j * m + k];
                    out[idx[i] * n + idx[j]] = x;
                    out[idx[j] * n + idx[i]] = x;
                }
        }
    }
    return total;
}
