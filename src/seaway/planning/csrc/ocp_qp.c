/* A persistent HPIPM OCP-QP solver for seaway's RTI backend, called through ctypes.
 *
 * The structure (N, nx, nu, ng, which variables are bounded) is fixed at creation;
 * every solve only copies numbers into the existing HPIPM structures, so no memory
 * is allocated per solve. Stage k: variables (u_k, x_k), dynamics
 * x_{k+1} = A_k x_k + B_k u_k + b_k, cost 1/2 [u;x]' [R S; S' Q] [u;x] + r'u + q'x,
 * box bounds on all of u_k (k < N) and on x_0, general constraints lg <= C_k x_k <= ug
 * (ng_0 = 0). With soft_l1 > 0 the general constraints are softened with slacks s >= 0,
 * C_k x_k <= ug + s, costing soft_l1 * s + soft_l2 / 2 * s^2: an exact penalty, so the
 * solution is the hard one whenever that exists and soft_l1 exceeds its multipliers,
 * and the least violation otherwise. Matrices are column-major. Compiled with the HPIPM and BLASFEO that
 * ship inside the CasADi wheel.
 */
#include <stdlib.h>
#include <string.h>

#include <hpipm_d_ocp_qp.h>
#include <hpipm_d_ocp_qp_dim.h>
#include <hpipm_d_ocp_qp_ipm.h>
#include <hpipm_d_ocp_qp_sol.h>

typedef struct {
    int N, nx, nu, ng, soft;
    double *slack_buf;
    struct d_ocp_qp_dim dim;
    struct d_ocp_qp qp;
    struct d_ocp_qp_sol sol;
    struct d_ocp_qp_ipm_arg arg;
    struct d_ocp_qp_ipm_ws ws;
    void *mem_dim, *mem_qp, *mem_sol, *mem_arg, *mem_ws;
    int *nxv, *nuv, *nbxv, *nbuv, *ngv, *nsv;
    int *idxbx, *idxbu;
} seaway_ocp;

void *seaway_ocp_create(int N, int nx, int nu, int ng, int mode, int iter_max, double tol,
                        double soft_l1, double soft_l2) {
    seaway_ocp *s = calloc(1, sizeof(seaway_ocp));
    s->N = N; s->nx = nx; s->nu = nu; s->ng = ng;
    s->soft = soft_l1 > 0 && ng > 0;
    s->nxv = calloc(N + 1, sizeof(int)); s->nuv = calloc(N + 1, sizeof(int));
    s->nbxv = calloc(N + 1, sizeof(int)); s->nbuv = calloc(N + 1, sizeof(int));
    s->ngv = calloc(N + 1, sizeof(int)); s->nsv = calloc(N + 1, sizeof(int));
    for (int k = 0; k <= N; ++k) {
        s->nxv[k] = nx;
        s->nuv[k] = k < N ? nu : 0;
        s->nbxv[k] = k == 0 ? nx : 0;
        s->nbuv[k] = k < N ? nu : 0;
        s->ngv[k] = k == 0 ? 0 : ng;
        s->nsv[k] = (s->soft && k > 0) ? ng : 0;
    }
    s->idxbx = calloc(nx, sizeof(int));
    s->idxbu = calloc(nu, sizeof(int));
    for (int i = 0; i < nx; ++i) s->idxbx[i] = i;
    for (int i = 0; i < nu; ++i) s->idxbu[i] = i;

    s->mem_dim = malloc(d_ocp_qp_dim_memsize(N));
    d_ocp_qp_dim_create(N, &s->dim, s->mem_dim);
    d_ocp_qp_dim_set_all(s->nxv, s->nuv, s->nbxv, s->nbuv, s->ngv, s->nsv, &s->dim);
    s->mem_qp = malloc(d_ocp_qp_memsize(&s->dim));
    d_ocp_qp_create(&s->dim, &s->qp, s->mem_qp);
    s->mem_sol = malloc(d_ocp_qp_sol_memsize(&s->dim));
    d_ocp_qp_sol_create(&s->dim, &s->sol, s->mem_sol);
    s->mem_arg = malloc(d_ocp_qp_ipm_arg_memsize(&s->dim));
    d_ocp_qp_ipm_arg_create(&s->dim, &s->arg, s->mem_arg);
    d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) mode, &s->arg);
    d_ocp_qp_ipm_arg_set_iter_max(&iter_max, &s->arg);
    d_ocp_qp_ipm_arg_set_tol_stat(&tol, &s->arg);
    d_ocp_qp_ipm_arg_set_tol_eq(&tol, &s->arg);
    d_ocp_qp_ipm_arg_set_tol_ineq(&tol, &s->arg);
    d_ocp_qp_ipm_arg_set_tol_comp(&tol, &s->arg);
    s->mem_ws = malloc(d_ocp_qp_ipm_ws_memsize(&s->dim, &s->arg));
    d_ocp_qp_ipm_ws_create(&s->dim, &s->arg, &s->ws, s->mem_ws);
    if (s->soft) {       /* slack i softens general constraint i (index nb + i) */
        int *idxs = calloc(ng, sizeof(int));
        double *Z = calloc(ng, sizeof(double)), *z = calloc(ng, sizeof(double));
        double *zero = calloc(ng, sizeof(double));
        for (int k = 1; k <= N; ++k) {
            int nb = s->nbxv[k] + s->nbuv[k];
            for (int i = 0; i < ng; ++i) { idxs[i] = nb + i; Z[i] = soft_l2; z[i] = soft_l1; }
            d_ocp_qp_set_idxs(k, idxs, &s->qp);
            d_ocp_qp_set_Zl(k, Z, &s->qp); d_ocp_qp_set_Zu(k, Z, &s->qp);
            d_ocp_qp_set_zl(k, z, &s->qp); d_ocp_qp_set_zu(k, z, &s->qp);
            d_ocp_qp_set_lls(k, zero, &s->qp); d_ocp_qp_set_lus(k, zero, &s->qp);
        }
        free(idxs); free(Z); free(z); free(zero);
        s->slack_buf = calloc(ng, sizeof(double));
    }
    return s;
}

void seaway_ocp_free(void *h) {
    seaway_ocp *s = h;
    if (!s) return;
    free(s->mem_dim); free(s->mem_qp); free(s->mem_sol); free(s->mem_arg); free(s->mem_ws);
    free(s->nxv); free(s->nuv); free(s->nbxv); free(s->nbuv); free(s->ngv); free(s->nsv);
    free(s->idxbx); free(s->idxbu); free(s->slack_buf);
    free(s);
}

/* Solve the QP set up in s; its status, iteration count and largest slack. */
static int run_ipm(seaway_ocp *s, int *iter, double *max_slack) {
    int N = s->N, ng = s->ng;
    d_ocp_qp_ipm_solve(&s->qp, &s->sol, &s->arg, &s->ws);
    int status = 0;
    d_ocp_qp_ipm_get_status(&s->ws, &status);
    d_ocp_qp_ipm_get_iter(&s->ws, iter);
    *max_slack = 0.0;
    if (s->soft) {
        for (int k = 1; k <= N; ++k) {
            d_ocp_qp_sol_get_su(k, &s->sol, s->slack_buf);
            for (int i = 0; i < ng; ++i)
                if (s->slack_buf[i] > *max_slack) *max_slack = s->slack_buf[i];
        }
    }
    return status;
}

/* One SQP iteration's QP of the MPCC RTI backend (seaway.planning.rti), assembled here
 * from the compiled stage function's raw outputs so that no numpy array is built per
 * iteration. Stage k has z_k (nx) and u_k (nu), nb = nx + nu; w = [z_0 u_0 ... z_N].
 *   Hraw: the N stage Hessians (nb x nb each, consecutive), mirrored here (seaway_mirror,
 *         groups gsize/gidx) into Q, S, R; HN (nx x nx, row-major) with groups gsizeN/gidxN;
 *   graw: the N stage gradients (nb each), gN (nx);
 *   Jraw: the N dynamics Jacobians d f / d(z, u) (nx x nb each, column-major): A | B;
 *   fraw: f(z_k, u_k) (nx each): the gaps b_k = f(z_k, u_k) - z_{k+1};
 *   lbw/ubw: variable bounds (the QP's are their distance from w);
 *   hs: (N, m, npose + 1) row-major half-spaces a'pose <= l for stages 1..N, the first
 *       s->ng slots used, on the first npose entries of z_k.
 * Outputs: dw (the step, laid out as w), pi (N x nx), *iter, *max_slack, and viol[0] the
 * largest gap, viol[1] the largest half-space violation at w. Returns HPIPM's status,
 * or -2 when a Hessian block is not finite or its eigendecomposition failed. */
int seaway_rti_qp(void *h, const double *Hraw, const double *HN, const double *graw,
                  const double *gN, const double *Jraw, const double *fraw, const double *w,
                  const double *lbw, const double *ubw, const double *hs, int m, int npose,
                  double eps, int ngrp, const int *gsize, const int *gidx, int ngrpN,
                  const int *gsizeN, const int *gidxN, double *work, double *dw, double *pi,
                  int *iter, double *max_slack, double *viol) {
    seaway_ocp *s = h;
    int N = s->N, nx = s->nx, nu = s->nu, ng = s->ng, nb = nx + nu;
    int hsz = npose + 1;
    double *Hc = work;                              /* N nb x nb, then nx x nx */
    double *HNc = Hc + (size_t) N * nb * nb;
    double *tmp = HNc + nx * nx;        /* nb * nb + 4 nb scratch (OcpQP._work) */
    if (seaway_mirror(N, nb, Hraw, eps, Hc, ngrp, gsize, gidx) < 0) return -2;
    if (seaway_mirror(1, nx, HN, eps, HNc, ngrpN, gsizeN, gidxN) < 0) return -2;
    double gap_max = 0.0, hs_max = 0.0;
    for (int k = 0; k < N; ++k) {
        const double *Hk = Hc + (size_t) k * nb * nb;   /* symmetric, row-major */
        const double *zk = w + (size_t) k * nb, *zn = w + (size_t) (k + 1) * nb;
        double *Q = tmp, *S = tmp + nx * nx, *R = S + nu * nx, *b = R + nu * nu;
        double *lo = b + nx, *hi = lo + nu;
        for (int j = 0; j < nx; ++j)
            for (int i = 0; i < nx; ++i) Q[j * nx + i] = Hk[i * nb + j];
        for (int j = 0; j < nx; ++j)
            for (int i = 0; i < nu; ++i) S[j * nu + i] = Hk[(nx + i) * nb + j];
        for (int j = 0; j < nu; ++j)
            for (int i = 0; i < nu; ++i) R[j * nu + i] = Hk[(nx + i) * nb + nx + j];
        for (int i = 0; i < nx; ++i) {
            b[i] = fraw[k * nx + i] - zn[i];
            double a = b[i] < 0 ? -b[i] : b[i];
            if (a > gap_max) gap_max = a;
        }
        for (int i = 0; i < nu; ++i) {
            lo[i] = lbw[k * nb + nx + i] - zk[nx + i];
            hi[i] = ubw[k * nb + nx + i] - zk[nx + i];
        }
        const double *Jk = Jraw + (size_t) k * nx * nb;
        d_ocp_qp_set_A(k, (double *) Jk, &s->qp);
        d_ocp_qp_set_B(k, (double *) (Jk + nx * nx), &s->qp);
        d_ocp_qp_set_b(k, b, &s->qp);
        d_ocp_qp_set_Q(k, Q, &s->qp);
        d_ocp_qp_set_S(k, S, &s->qp);
        d_ocp_qp_set_R(k, R, &s->qp);
        d_ocp_qp_set_q(k, (double *) (graw + (size_t) k * nb), &s->qp);
        d_ocp_qp_set_r(k, (double *) (graw + (size_t) k * nb + nx), &s->qp);
        d_ocp_qp_set_idxbu(k, s->idxbu, &s->qp);
        d_ocp_qp_set_lbu(k, lo, &s->qp);
        d_ocp_qp_set_ubu(k, hi, &s->qp);
        if (k == 0) {                  /* x_0's box: nx entries, past the inputs' */
            double *lo0 = hi + nu, *hi0 = lo0 + nx;
            for (int i = 0; i < nx; ++i) {
                lo0[i] = lbw[i] - w[i];
                hi0[i] = ubw[i] - w[i];
            }
            d_ocp_qp_set_idxbx(0, s->idxbx, &s->qp);
            d_ocp_qp_set_lbx(0, lo0, &s->qp);
            d_ocp_qp_set_ubx(0, hi0, &s->qp);
        }
    }
    {
        double *Q = tmp;
        for (int j = 0; j < nx; ++j)
            for (int i = 0; i < nx; ++i) Q[j * nx + i] = HNc[i * nx + j];
        d_ocp_qp_set_Q(N, Q, &s->qp);
        d_ocp_qp_set_q(N, (double *) gN, &s->qp);
    }
    if (ng > 0) {
        double *C = tmp, *lg = C + ng * nx, *ug = lg + ng, *D = ug + ng;
        for (int i = 0; i < ng * nu; ++i) D[i] = 0.0;
        for (int k = 1; k <= N; ++k) {
            const double *zk = w + (size_t) k * nb;
            for (int i = 0; i < ng * nx; ++i) C[i] = 0.0;
            for (int i = 0; i < ng; ++i) {
                const double *row = hs + ((size_t) (k - 1) * m + i) * hsz;
                double lhs = 0.0;
                for (int c = 0; c < npose; ++c) {
                    C[c * ng + i] = row[c];
                    lhs += row[c] * zk[c];
                }
                double up = row[npose] - lhs;
                if (-up > hs_max) hs_max = -up;
                lg[i] = -1e8;
                ug[i] = up < 1e8 ? up : 1e8;
            }
            if (k < N) d_ocp_qp_set_D(k, D, &s->qp);
            d_ocp_qp_set_C(k, C, &s->qp);
            d_ocp_qp_set_lg(k, lg, &s->qp);
            d_ocp_qp_set_ug(k, ug, &s->qp);
        }
    }
    viol[0] = gap_max;
    viol[1] = hs_max;
    int status = run_ipm(s, iter, max_slack);
    for (int k = 0; k <= N; ++k) d_ocp_qp_sol_get_x(k, &s->sol, dw + (size_t) k * nb);
    for (int k = 0; k < N; ++k) {
        d_ocp_qp_sol_get_u(k, &s->sol, dw + (size_t) k * nb + nx);
        d_ocp_qp_sol_get_pi(k, &s->sol, pi + k * nx);
    }
    return status;
}
