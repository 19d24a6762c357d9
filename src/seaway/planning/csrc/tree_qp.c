/* A persistent HPIPM tree OCP-QP solver for seaway's contingency RTI backend (ctypes).
 *
 * The tree is HPIPM's scenario tree with md branches at the root and none after
 * (robust horizon 1, horizon N): node 0 is the root (stage 0), branch b has one node at
 * each stage k = 1..N. The root has nx0 states, all fixed by box bounds, nu0 inputs,
 * all boxed, and ng0 general constraints on its inputs (lg <= D u <= ug). Every other
 * node has nx states, of which the nbx listed in idxbx are boxed, nub[b] inputs (none
 * at the leaves, k = N), all boxed, and ngb[b] general constraints lg <= C x + D u <= ug
 * (C only at the leaves). Input and row arrays are padded to nu = max_b nub[b] and
 * ng = max_b ngb[b]: each matrix is stored column-major with its full padded row count,
 * and the leading nub[b] inputs and ngb[b] rows are used. The edge into a node carries x = A x_dad + B u_dad + b. Cost per node
 * 1/2 [u;x]' [R S; S' Q] [u;x] + r'u + q'x. Matrices are column-major. Compiled with
 * the HPIPM and BLASFEO inside the CasADi wheel; the structure is fixed at creation and
 * a solve only copies numbers. With soft_l1 > 0 the general constraints of every node but
 * the root, and their state boxes, are softened with slacks s >= 0 (C x + D u <= ug + s), costing
 * soft_l1 * s + soft_l2 / 2 * s^2: an exact penalty, so the solution is the hard one
 * whenever that exists and soft_l1 exceeds its multipliers, and the least violation
 * otherwise.
 */
#include <stdlib.h>
#include <string.h>

#include <hpipm_scenario_tree.h>
#include <hpipm_tree.h>
#include <hpipm_d_tree_ocp_qp.h>
#include <hpipm_d_tree_ocp_qp_dim.h>
#include <hpipm_d_tree_ocp_qp_ipm.h>
#include <hpipm_d_tree_ocp_qp_sol.h>

typedef struct {
    int md, N, nx0, nu0, ng0, nx, nu, ng, nbx, Nn, soft;
    int *ngb;                  /* general constraints per branch node (ng: the largest) */
    int *nub;             /* inputs of each branch's nodes (nu: the padded size) */
    double *buf;          /* scratch for the unpadded matrices */
    int *node;            /* node[b * N + k - 1]: the node of branch b at stage k */
    int *idxbx, *idxbu, *idxbx0;
    struct sctree st;
    struct tree tt;
    struct d_tree_ocp_qp_dim dim;
    struct d_tree_ocp_qp qp;
    struct d_tree_ocp_qp_sol sol;
    struct d_tree_ocp_qp_ipm_arg arg;
    struct d_tree_ocp_qp_ipm_ws ws;
    void *mem_st, *mem_dim, *mem_qp, *mem_sol, *mem_arg, *mem_ws;
    double *zeros;
} seaway_tree;

void *seaway_tree_create(int md, int N, int nx0, int nu0, int ng0, int nx, const int *nub,
                         const int *ngb, int nbx, const int *idxbx, int mode, int iter_max,
                         double tol, double reg, double soft_l1, double soft_l2) {
    seaway_tree *s = calloc(1, sizeof(seaway_tree));
    int nu = 0, ng = 0;
    s->nub = calloc(md, sizeof(int));
    s->ngb = calloc(md, sizeof(int));
    for (int b = 0; b < md; ++b) {
        s->nub[b] = nub[b]; if (nub[b] > nu) nu = nub[b];
        s->ngb[b] = ngb[b]; if (ngb[b] > ng) ng = ngb[b];
    }
    s->md = md; s->N = N; s->nx0 = nx0; s->nu0 = nu0; s->ng0 = ng0;
    s->nx = nx; s->nu = nu; s->ng = ng; s->nbx = nbx;
    s->soft = soft_l1 > 0 && ng > 0;
    s->mem_st = malloc(sctree_memsize(md, 1, N));
    sctree_create(md, 1, N, &s->st, s->mem_st);
    sctree_cast_to_tree(&s->st, &s->tt);
    int Nn = s->tt.Nn;
    s->Nn = Nn;
    s->node = calloc(md * N, sizeof(int));
    struct node *root = s->tt.root;
    for (int b = 0; b < md; ++b) {
        int n = root[0].kids[b];
        for (int k = 1; k <= N; ++k) {
            s->node[b * N + k - 1] = n;
            if (k < N) n = root[n].kids[0];
        }
    }
    int *nxv = calloc(Nn, sizeof(int)), *nuv = calloc(Nn, sizeof(int));
    int *nbxv = calloc(Nn, sizeof(int)), *nbuv = calloc(Nn, sizeof(int));
    int *ngv = calloc(Nn, sizeof(int)), *nsv = calloc(Nn, sizeof(int));
    nxv[0] = nx0; nuv[0] = nu0; nbxv[0] = nx0; nbuv[0] = nu0; ngv[0] = ng0;
    for (int b = 0; b < md; ++b)
        for (int k = 1; k <= N; ++k) {
            int n = s->node[b * N + k - 1], leaf = k == N;
            nxv[n] = nx; nuv[n] = leaf ? 0 : nub[b]; nbxv[n] = nbx;
            nbuv[n] = leaf ? 0 : nub[b]; ngv[n] = ngb[b];
            nsv[n] = s->soft ? ngb[b] + nbx : 0;
        }
    s->mem_dim = malloc(d_tree_ocp_qp_dim_memsize(Nn));
    d_tree_ocp_qp_dim_create(Nn, &s->dim, s->mem_dim);
    d_tree_ocp_qp_dim_set_all(&s->tt, nxv, nuv, nbxv, nbuv, ngv, nsv, &s->dim);
    free(nxv); free(nuv); free(nbxv); free(nbuv); free(ngv); free(nsv);
    s->mem_qp = malloc(d_tree_ocp_qp_memsize(&s->dim));
    d_tree_ocp_qp_create(&s->dim, &s->qp, s->mem_qp);
    s->mem_sol = malloc(d_tree_ocp_qp_sol_memsize(&s->dim));
    d_tree_ocp_qp_sol_create(&s->dim, &s->sol, s->mem_sol);
    s->mem_arg = malloc(d_tree_ocp_qp_ipm_arg_memsize(&s->dim));
    d_tree_ocp_qp_ipm_arg_create(&s->dim, &s->arg, s->mem_arg);
    d_tree_ocp_qp_ipm_arg_set_default((enum hpipm_mode) mode, &s->arg);
    d_tree_ocp_qp_ipm_arg_set_iter_max(&iter_max, &s->arg);
    d_tree_ocp_qp_ipm_arg_set_tol_stat(&tol, &s->arg);
    d_tree_ocp_qp_ipm_arg_set_tol_eq(&tol, &s->arg);
    d_tree_ocp_qp_ipm_arg_set_tol_ineq(&tol, &s->arg);
    d_tree_ocp_qp_ipm_arg_set_tol_comp(&tol, &s->arg);
    if (reg > 0) d_tree_ocp_qp_ipm_arg_set_reg_prim(&reg, &s->arg);
    s->mem_ws = malloc(d_tree_ocp_qp_ipm_ws_memsize(&s->dim, &s->arg));
    d_tree_ocp_qp_ipm_ws_create(&s->dim, &s->arg, &s->ws, s->mem_ws);
    if (s->soft) {       /* slacks soften the state boxes (indices nbu..nb-1) and every
                            general constraint (index nb + i) */
        int ns = ng + nbx;         /* the largest; branch b has ngb[b] + nbx */
        int *idxs = calloc(ns, sizeof(int));
        double *Z = calloc(ns, sizeof(double)), *z = calloc(ns, sizeof(double));
        double *zero = calloc(ns, sizeof(double));
        for (int b = 0; b < md; ++b)
            for (int k = 1; k <= N; ++k) {
                int n = s->node[b * N + k - 1];
                int nbu_ = k == N ? 0 : nub[b], nb = nbx + nbu_;
                for (int i = 0; i < ngb[b] + nbx; ++i) {
                    idxs[i] = i < nbx ? nbu_ + i : nb + i - nbx;
                    Z[i] = soft_l2; z[i] = soft_l1;
                }
                d_tree_ocp_qp_set_idxs(n, idxs, &s->qp);
                d_tree_ocp_qp_set_Zl(n, Z, &s->qp); d_tree_ocp_qp_set_Zu(n, Z, &s->qp);
                d_tree_ocp_qp_set_zl(n, z, &s->qp); d_tree_ocp_qp_set_zu(n, z, &s->qp);
                d_tree_ocp_qp_set_lls(n, zero, &s->qp); d_tree_ocp_qp_set_lus(n, zero, &s->qp);
            }
        free(idxs); free(Z); free(z); free(zero);
    }
    /* box index sets */
    s->idxbx0 = calloc(nx0, sizeof(int));
    for (int i = 0; i < nx0; ++i) s->idxbx0[i] = i;
    int nmax = nu > nu0 ? nu : nu0;
    s->idxbu = calloc(nmax, sizeof(int));
    for (int i = 0; i < nmax; ++i) s->idxbu[i] = i;
    s->idxbx = calloc(nbx > 0 ? nbx : 1, sizeof(int));
    for (int i = 0; i < nbx; ++i) s->idxbx[i] = idxbx[i];
    int nz = ng * (nu > nx ? nu : nx) + ng0 * nx0 + 1;
    s->zeros = calloc(nz, sizeof(double));
    int big = nx * nu > ng * nu ? nx * nu : ng * nu;
    if (big < ng * nx) big = ng * nx;
    if (big < nu * nu) big = nu * nu;
    if (big < ng + nbx) big = ng + nbx;          /* the slacks of a node (get_su) */
    s->buf = calloc(big + 1, sizeof(double));
    return s;
}

/* The slack weights of one branch's nodes (a soft QP only): l1 per unit of violation and
 * l2 / 2 per unit squared, in place of the soft_l1 and soft_l2 of seaway_tree_create. */
void seaway_tree_set_soft(void *h, int b, double l1, double l2) {
    seaway_tree *s = h;
    if (!s->soft) return;
    int ns = s->ngb[b] + s->nbx;
    double *Z = calloc(ns, sizeof(double)), *z = calloc(ns, sizeof(double));
    for (int i = 0; i < ns; ++i) { Z[i] = l2; z[i] = l1; }
    for (int k = 1; k <= s->N; ++k) {
        int n = s->node[b * s->N + k - 1];
        d_tree_ocp_qp_set_Zl(n, Z, &s->qp); d_tree_ocp_qp_set_Zu(n, Z, &s->qp);
        d_tree_ocp_qp_set_zl(n, z, &s->qp); d_tree_ocp_qp_set_zu(n, z, &s->qp);
    }
    free(Z); free(z);
}

/* The largest slack of one branch's nodes at the last solution (0 for a hard QP). */
double seaway_tree_branch_slack(void *h, int b) {
    seaway_tree *s = h;
    double m = 0.0;
    if (!s->soft) return m;
    for (int k = 1; k <= s->N; ++k) {
        d_tree_ocp_qp_sol_get_su(s->node[b * s->N + k - 1], &s->sol, s->buf);
        for (int j = 0; j < s->ngb[b] + s->nbx; ++j) if (s->buf[j] > m) m = s->buf[j];
    }
    return m;
}

void seaway_tree_free(void *h) {
    seaway_tree *s = h;
    if (!s) return;
    free(s->mem_st); free(s->mem_dim); free(s->mem_qp); free(s->mem_sol); free(s->mem_arg);
    free(s->mem_ws); free(s->node); free(s->idxbx); free(s->idxbu); free(s->idxbx0);
    free(s->zeros); free(s->nub); free(s->ngb); free(s->buf);
    free(s);
}

/* The leading rows x cols of a column-major matrix with ld rows, into s->buf. */
static double *sub(seaway_tree *s, const double *src, int ld, int rows, int cols) {
    for (int c = 0; c < cols; ++c)
        for (int r = 0; r < rows; ++r) s->buf[c * rows + r] = src[c * ld + r];
    return s->buf;
}

/* The node index of branch b at stage k (1..N), for tests. */
int seaway_tree_node(void *h, int b, int k) {
    seaway_tree *s = h;
    return s->node[b * s->N + k - 1];
}

/* Root data: Q0 (nx0*nx0), S0 (nu0*nx0), R0 (nu0*nu0), q0 (nx0), r0 (nu0), x0 (nx0, fixed),
 * lbu0/ubu0 (nu0), D0 (ng0*nu0), lg0/ug0 (ng0); root edges A0 (md, nx*nx0), B0 (md, nx*nu0),
 * b0 (md, nx). Branch data stacked (md, N, ...) over stages 1..N (the input entries of the
 * leaves are ignored): Q (nx*nx), S (nu*nx), R (nu*nu), q (nx), r (nu), lbx/ubx (nbx),
 * lbu/ubu (nu), C (ng*nx), D (ng*nu), lg/ug (ng); the edges from stage k to k+1
 * (md, N-1, ...): A (nx*nx), B (nx*nu), b (nx). Outputs: u0 (nu0), x (md, N, nx),
 * u (md, N, nu). Returns HPIPM's status (0 = solved); *iter the iteration count. */
int seaway_tree_solve(void *h, double *Q0, double *S0, double *R0, double *q0, double *r0,
                      double *x0, double *lbu0, double *ubu0, double *D0, double *lg0,
                      double *ug0, double *A0, double *B0, double *b0,
                      double *Q, double *S, double *R, double *q, double *r,
                      double *lbx, double *ubx, double *lbu, double *ubu,
                      double *C, double *D, double *lg, double *ug,
                      double *A, double *B, double *b,
                      double *u0, double *x, double *u, int *iter, double *max_slack) {
    seaway_tree *s = h;
    int md = s->md, N = s->N, nx0 = s->nx0, nu0 = s->nu0, ng0 = s->ng0;
    int nx = s->nx, nu = s->nu, ng = s->ng, nbx = s->nbx;
    struct d_tree_ocp_qp *qp = &s->qp;
    d_tree_ocp_qp_set_Q(0, Q0, qp);
    d_tree_ocp_qp_set_S(0, S0, qp);
    d_tree_ocp_qp_set_R(0, R0, qp);
    d_tree_ocp_qp_set_q(0, q0, qp);
    d_tree_ocp_qp_set_r(0, r0, qp);
    d_tree_ocp_qp_set_idxbx(0, s->idxbx0, qp);
    d_tree_ocp_qp_set_lbx(0, x0, qp);
    d_tree_ocp_qp_set_ubx(0, x0, qp);
    d_tree_ocp_qp_set_idxbu(0, s->idxbu, qp);
    d_tree_ocp_qp_set_lbu(0, lbu0, qp);
    d_tree_ocp_qp_set_ubu(0, ubu0, qp);
    if (ng0 > 0) {
        d_tree_ocp_qp_set_C(0, s->zeros, qp);
        d_tree_ocp_qp_set_D(0, D0, qp);
        d_tree_ocp_qp_set_lg(0, lg0, qp);
        d_tree_ocp_qp_set_ug(0, ug0, qp);
    }
    for (int bb = 0; bb < md; ++bb) {
        int n1 = s->node[bb * N];
        d_tree_ocp_qp_set_A(n1 - 1, A0 + bb * nx * nx0, qp);
        d_tree_ocp_qp_set_B(n1 - 1, B0 + bb * nx * nu0, qp);
        d_tree_ocp_qp_set_b(n1 - 1, b0 + bb * nx, qp);
        int nb_ = s->nub[bb], ng_ = s->ngb[bb];
        for (int k = 1; k <= N; ++k) {
            int i = bb * N + k - 1, n = s->node[i], leaf = k == N;
            d_tree_ocp_qp_set_Q(n, Q + i * nx * nx, qp);
            d_tree_ocp_qp_set_q(n, q + i * nx, qp);
            if (nbx > 0) {
                d_tree_ocp_qp_set_idxbx(n, s->idxbx, qp);
                d_tree_ocp_qp_set_lbx(n, lbx + i * nbx, qp);
                d_tree_ocp_qp_set_ubx(n, ubx + i * nbx, qp);
            }
            if (ng_ > 0) {      /* C (ng x nx, ld ng): the leading ngb[b] rows */
                d_tree_ocp_qp_set_C(n, sub(s, C + i * ng * nx, ng, ng_, nx), qp);
                d_tree_ocp_qp_set_lg(n, lg + i * ng, qp);
                d_tree_ocp_qp_set_ug(n, ug + i * ng, qp);
            }
            if (!leaf) {
                /* S (nu x nx, ld nu), R (nu x nu), D (ng x nu: ngb[b] rows, nub[b] cols) */
                d_tree_ocp_qp_set_S(n, sub(s, S + i * nu * nx, nu, nb_, nx), qp);
                d_tree_ocp_qp_set_R(n, sub(s, R + i * nu * nu, nu, nb_, nb_), qp);
                d_tree_ocp_qp_set_r(n, r + i * nu, qp);
                d_tree_ocp_qp_set_idxbu(n, s->idxbu, qp);
                d_tree_ocp_qp_set_lbu(n, lbu + i * nu, qp);
                d_tree_ocp_qp_set_ubu(n, ubu + i * nu, qp);
                if (ng_ > 0) d_tree_ocp_qp_set_D(n, sub(s, D + i * ng * nu, ng, ng_, nb_), qp);
                int e = bb * (N - 1) + k - 1;        /* the edge from stage k to k + 1 */
                int nk = s->node[i + 1];
                d_tree_ocp_qp_set_A(nk - 1, A + e * nx * nx, qp);
                d_tree_ocp_qp_set_B(nk - 1, B + e * nx * nu, qp);
                d_tree_ocp_qp_set_b(nk - 1, b + e * nx, qp);
            }
        }
    }
    d_tree_ocp_qp_ipm_solve(qp, &s->sol, &s->arg, &s->ws);
    int status = 0;
    d_tree_ocp_qp_ipm_get_status(&s->ws, &status);
    d_tree_ocp_qp_ipm_get_iter(&s->ws, iter);
    d_tree_ocp_qp_sol_get_u(0, &s->sol, u0);
    for (int i = 0; i < md * N; ++i) {
        int n = s->node[i];
        d_tree_ocp_qp_sol_get_x(n, &s->sol, x + i * nx);
        if ((i % N) != N - 1) d_tree_ocp_qp_sol_get_u(n, &s->sol, u + i * nu);
    }
    *max_slack = 0.0;
    if (s->soft) {
        for (int i = 0; i < md * N; ++i) {
            d_tree_ocp_qp_sol_get_su(s->node[i], &s->sol, s->buf);
            for (int j = 0; j < s->ngb[i / N] + nbx; ++j)
                if (s->buf[j] > *max_slack) *max_slack = s->buf[j];
        }
    }
    return status;
}
