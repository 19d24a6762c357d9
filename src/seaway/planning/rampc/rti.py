"""The real-time backend of the contingency problem (6.7): SQP-RTI on HPIPM's tree QP.

(6.7) is a tree: the root holds the measured state and the shared first input
(6.7j), and each of the four plans (PLANS) is one branch of N nodes. Node (plan b,
stage k) has the state X = (z_k, delta_k) (8) and the input U = (f_k, t_k) (8), with
t_k the force-norm epigraph of (6.7e); the root has z_0 and U_0 = (f_0, t_0) (shared
by every plan). In these variables every part of (6.7) but the vessel dynamics is
linear: the tube recursion (6.7d) with w eliminated through (6.7e),
delta_{k+1} = rho delta_k + d_bar + a . t_k, the tightened input, velocity and rule rows
(6.7f)-(6.7g), the epigraph rows and the bounds; and the cost (3.3) is quadratic. So one
SQP iteration linearizes only the RK4 step (6.7c) at the current iterate (the Jacobians
of all 4N stages from one compiled CasADi function) and solves one tree QP (HPIPM,
:mod:`seaway.planning.hpipm_tree`); the Gauss-Newton Hessian is the cost's own, exact
for everything but the dynamics' curvature.

The contingency plans leave their thruster idle after the first input (problem.py), so
their nodes have the forces alone as inputs (5), and their tube grows by d_bar.
HPIPM's cost grows with every general constraint row, and most rows of a node are far
from active (the polygon of an azimuth has 7 edges, the force norm 16 directions); a
warm solve keeps the rule half-spaces and the rows within a margin of active at the
current iterate, and checks every row at the QP's solution: a row violated there is
added and the QP solved again. The cold first solve keeps all rows.

As the chapter-3 RTI backend (:mod:`seaway.planning.rti`): the first solve, and the
first after a failed one, iterates to convergence; later solves run ``iterations`` (1:
real-time iteration; more while the primary plan's poses still move by more than
``step_tol``); an iteration cap, not a time budget, so runs are reproducible. In the
four-ship crowd run of benchmarks/rampc.py 3 iterations cost 2x the time of 1 with no
fewer relaxed steps (docs/rampc.md). A QP that HPIPM cannot
solve (infeasible, or not converged) fails the solve and the planner applies its shifted
plan, unless the relaxed QP has a solution: the same QP with the rows after the first
input softened by an exact L1 penalty (the hard plan whenever one exists, the least
violation otherwise); such a solve has the status ``relaxed`` and its plan is applied.
While the hard problem stays infeasible the relaxed QP is solved directly. A warm start
far outside the region (a relaxed plan can be one) is replaced before linearizing
(``_sane``). When no QP can be solved at all, the solve fails (the planner applies its
shifted plan); with ``fallback`` it is handed to the IPOPT backend on the same problem
instead (``fallbacks`` counts them; off by default: in the four-ship crowd run IPOPT
took up to 48 s on such a step and found 10 of 16 infeasible). The tube values returned
are exactly the recursion's (recomputed from the returned forces), and so is the first
predicted state (the RK4 step from the measured state); the later stages carry the
linearization gap, reported as the solve's ``max_violation`` from the full nonlinear
constraints of (6.7).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from seaway.codegen import compiled
from seaway.planning.backends import PlanResult, SolveStatus, WarmStart, constraint_violation
from seaway.planning.hpipm_tree import TreeQP
from seaway.planning.problem import HS, NA, NZ
from seaway.planning.rampc.forces import FORCE_THRUSTER, NF, norm_epigraph
from seaway.planning.rampc.problem import PLANS, T_WEIGHT, RAMPCProblem, fault_box
from seaway.vessel.model import NTHETA, NX

NXN, NUN = NZ + 1, NF + NTHETA        # node state (z, delta) and the primary's input (f, t)
ID = NZ                              # index of delta in the node state
BIG = 1e8                            # HPIPM's "infinity"
F_BOX = 100.0                        # loose box on the forces (the polytope rows bind)
T_REG = 1e-6                         # curvature on t (keeps R definite)
HPIPM = {"mode": "speed_abs", "iter_max": 60, "tol": 1e-5, "reg": 1e-9}
#: a warm solve keeps a row whose slack at the current iterate is below this; half-spaces
#: always. The force and velocity rows of Z are scaled to range 1 over Z (design.py), so
#: 1.0 keeps every one of them (inside Z a row pair's two slacks sum to at most 1); only
#: the force-norm rows (in N) are screened. Screening the velocity rows at 0.1 of their
#: range missed rows at most steps after a fault (a second QP each; docs/rampc.md)
MARGINS = {"force": 1.0, "norm": 0.5, "velocity": 1.0}
SCREEN_ROUNDS = 4                    # QP solves per SQP iteration at most (rows added)
#: exact L1 penalty (and a small quadratic one) of the relaxed QP, per unit of violation
RELAX_L1, RELAX_L2 = 3e3, 300.0
#: the contingency plans' share of it: when (6.7) has no solution, the primary plan (the
#: current estimate) decides the shared first input, and a contingency plan that cannot
#: keep its constraints gives way. At the full weight their violation chose the first
#: input: in the six-ship run a contingency plan for a lost azimuth that could not stay
#: ahead of the ship just overtaken turned the ASV to port and slowed it until that
#: ship ran into it (docs/rampc.md)
CONTINGENCY_RELAX = 0.3
#: a warm start whose velocities leave the design's box by more than this factor (or whose
#: forces leave their bounds) is not linearized at: the RK4 step's Jacobians blow up there
SANE_FACTOR = 3.0
_SLOTS = (4, 6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40, 48, 64)


class RAMPCRTIBackend:
    """SQP-RTI with the Gauss-Newton Hessian on HPIPM's tree QP (module docstring)."""

    name = "rti"

    def __init__(self, prob: RAMPCProblem, first_iterations: int = 25,
                 first_tol: float = 1e-5, iterations: int = 1, step_tol: float = 0.005,
                 screen: bool = True, relax: bool = True, fallback: bool = False) -> None:
        self.prob = prob
        self.relax = relax
        self.fallback = fallback
        self.fallbacks = 0            # solves handed to IPOPT (see solve)
        self.resets = 0               # plans re-initialized from an insane warm start
        self._ipopt = None
        self.relaxed = False          # the last solve needed the relaxed QP
        self.primary_slack = 0.0      # the primary plan's largest slack in it
        self.max_slack = 0.0
        self.first_iterations, self.first_tol = first_iterations, first_tol
        self.iterations, self.step_tol = iterations, step_tol
        self.screen = screen
        self._first = True
        self._failed_last = False
        self._relaxing = False
        self._allow_relax = True
        N, m, dk = prob.N, prob.m, prob.size.dk_s
        self.N, self.m, self.dk = N, m, dk
        nb = len(PLANS)
        self.nu = [NUN] + [NF] * (nb - 1)
        # one RK4 step and its Jacobians, mapped over every stage of every plan
        x, f, th = ca.SX.sym("x", NX), ca.SX.sym("f", NF), ca.SX.sym("th", NTHETA)
        xn = prob.em.step(x, f, th)
        lin = ca.Function("rampc_rti_lin", [x, f, th],
                          [xn, ca.vec(ca.jacobian(xn, x)), ca.vec(ca.jacobian(xn, f))])
        self._lin = compiled(lin.map(nb * N, "serial"))
        self._step1 = ca.Function("rampc_rti_step", [x, f, th], [xn]).map(nb)
        # the quadratic cost (3.3) of a stage: Hessian and gradient at zero
        z, fz = ca.SX.sym("z", NZ), ca.SX.sym("f", NF)
        r, ur, qu = ca.SX.sym("r", 4), ca.SX.sym("ur"), ca.SX.sym("qu")
        v = ca.vertcat(z, fz)
        ell = prob.stage_cost(z, fz, r, ur, qu)
        H = ca.hessian(ell, v)[0]
        g0 = ca.substitute(ca.gradient(ell, v), v, ca.DM.zeros(v.shape[0]))
        quad = ca.Function("rampc_rti_cost", [r, ur, qu], [ca.vec(ca.densify(H)), g0])
        self._quad = compiled(quad.map(N, "serial"))
        kt = ca.SX.sym("kt", 2)
        ellN = prob.stage_cost(z, None, r, ur, qu, 1.0, kt)
        HN = ca.hessian(ellN, z)[0]
        gN = ca.substitute(ca.gradient(ellN, z), z, ca.DM.zeros(NZ))
        self._quadN = compiled(ca.Function("rampc_rti_cost_n", [r, ur, qu, kt],
                                           [ca.vec(ca.densify(HN)), gN]))
        self._g = ca.Function("rampc_rti_g", [prob.w, prob.p], [prob.g])
        self._cost = ca.Function("rampc_rti_cost_total", [prob.w, prob.p], [prob.cost])
        self._constant_rows()
        self._qps: dict[tuple[tuple[int, int], bool], TreeQP] = {}
        self.qp: TreeQP | None = None
        self.qp_solves = 0

    def _tree(self, ng: tuple[int, int], soft: bool = False) -> TreeQP:
        """The QP workspace with ng[0] rows per primary node and ng[1] per contingency
        node (HPIPM's cost per node grows with its rows; the contingency nodes have no
        force-norm rows)."""
        if (ng, soft) not in self._qps:
            ngb = [ng[0]] + [ng[1]] * (len(PLANS) - 1)
            qp = TreeQP(
                len(PLANS), self.N, NZ, NUN, self.ng0, NXN, self.nu, ngb, [ID],
                mode=HPIPM["mode"], iter_max=HPIPM["iter_max"] + (40 if soft else 0),
                tol=HPIPM["tol"], reg=HPIPM["reg"], soft_l1=RELAX_L1 if soft else 0.0,
                soft_l2=RELAX_L2 if soft else 0.0)
            if soft:
                for b in range(1, len(PLANS)):
                    qp.set_soft(b, CONTINGENCY_RELAX * RELAX_L1, CONTINGENCY_RELAX * RELAX_L2)
            self._qps[(ng, soft)] = qp
        return self._qps[(ng, soft)]

    # -- the parts of the QP that do not change ------------------------------------------
    def _constant_rows(self) -> None:
        prob, N, m = self.prob, self.N, self.m
        nb = len(PLANS)
        fr, sr = prob.force_rows, prob.state_rows
        nfr, nsr, nn = len(fr), len(sr), len(prob.norm_f)
        self.ng0 = nb * nfr + nn
        nc = nfr + nn + nsr + m                       # candidate rows of a node
        self._rows = {"force": slice(0, nfr), "norm": slice(nfr, nfr + nn),
                      "velocity": slice(nfr + nn, nfr + nn + nsr),
                      "hs": slice(nfr + nn + nsr, nc)}
        self._margin = np.zeros(nc)
        for kind, mg in MARGINS.items():
            self._margin[self._rows[kind]] = mg
        self._margin[self._rows["hs"]] = np.inf
        #: which thruster each norm row belongs to
        self._norm_thruster = np.argmin(prob.norm_t, axis=1)
        D0 = np.zeros((self.ng0, NUN))
        ug0 = np.zeros(self.ng0)
        C = np.zeros((nb, N, nc, NXN))
        D = np.zeros((nb, N, nc, NUN))
        ug = np.full((nb, N, nc), BIG)
        valid = np.zeros((nb, N, nc), dtype=bool)
        for b, plan in enumerate(PLANS):
            d = prob.designs[plan]
            Lf = d.L_s[fr][:, NX:]
            D0[b * nfr:(b + 1) * nfr, :NF] = Lf
            ug0[b * nfr:(b + 1) * nfr] = d.l_s[fr] - d.eps_s[fr] * min(d.n_bar, d.delta_bar)
            sl = self._rows["force"]                  # stages 1..N-1 (none at the leaves)
            D[b, :N - 1, sl, :NF] = Lf
            C[b, :N - 1, sl, ID] = d.eps_s[fr]
            ug[b, :N - 1, sl] = d.l_s[fr]
            valid[b, :N - 1, sl] = True
            if b:
                # the idle thruster's own polygon rows: its forces are fixed at zero after
                # the first input and its rows untightened (K leaves it idle), so they
                # hold as 0 <= l_s and only cost HPIPM time
                own = np.asarray(FORCE_THRUSTER) == b - 1
                idle = ~np.any(Lf[:, ~own] != 0.0, axis=1)
                if np.any(d.l_s[fr][idle] < 0.0):
                    raise ValueError(f"{plan}: zero force violates its idle thruster's rows")
                valid[b, :N - 1, np.flatnonzero(idle)] = False
            if b == 0:                                # the primary's force norms
                sl = self._rows["norm"]
                D[b, :N - 1, sl, :NF] = prob.norm_f
                D[b, :N - 1, sl, NF:] = prob.norm_t
                ug[b, :N - 1, sl] = 0.0
            sl = self._rows["velocity"]               # stages 1..N
            C[b, :, sl, :NX] = d.L_s[sr][:, :NX]
            C[b, :, sl, ID] = d.eps_s[sr]
            ug[b, :, sl] = d.l_s[sr]
            valid[b, :, sl] = True
        D0[nb * nfr:, :NF] = prob.norm_f
        D0[nb * nfr:, NF:] = prob.norm_t
        self._D0, self._ug0 = D0, ug0
        self._Cc, self._Dc, self._ugc, self._valid = C, D, ug, valid
        self._lg0 = np.full(self.ng0, -BIG)
        lbu = np.concatenate([np.full(NF, -F_BOX), np.zeros(NTHETA)])
        ubu = np.concatenate([np.full(NF, F_BOX), prob.t_bar])
        self._lbu0, self._ubu0 = lbu, ubu
        self._lbu = np.tile(lbu, (nb, N, 1))
        self._ubu = np.tile(ubu, (nb, N, 1))
        for b in range(1, nb):                        # the contingency plans' idle thruster
            cols = [j for j in range(NF) if FORCE_THRUSTER[j] == b - 1]
            self._lbu[b, :, cols] = self._ubu[b, :, cols] = 0.0
            self._lbu[b, :, NF:] = self._ubu[b, :, NF:] = 0.0
        self._lbx = np.zeros((nb, N, 1))
        self._ubx = np.array([[[prob.designs[p].delta_bar]] * N for p in PLANS])
        self._rho = np.array([prob.designs[p].rho for p in PLANS])
        self._dbar = np.array([prob.designs[p].d_bar for p in PLANS])
        self._delta0 = np.array([min(prob.designs[p].n_bar, prob.designs[p].delta_bar)
                                 for p in PLANS])
        self._eps_o = np.array([prob.designs[p].eps_o for p in PLANS])
        self._eps_psi = np.array([prob.designs[p].eps_psi for p in PLANS])
        self._scale = np.array([1.0] + [prob.rweights.contingency_weight] * (nb - 1))

    # -- one QP ---------------------------------------------------------------------------
    def _boxes(self, p: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        sl = self.prob.p_slices
        return [(p[sl["theta"]], p[sl["eta"]])] + [fault_box(i) for i in range(NTHETA)]

    def _rows_of(self, p: np.ndarray, a_w: np.ndarray):
        """Candidate rows of every node for this solve: the constant ones and the rule
        half-spaces (6.7g) of stages 1..N from each plan's parameter block, tightened per
        plan."""
        prob, N, m = self.prob, self.N, self.m
        hs = p[prob.p_slices["hs"]].reshape(len(PLANS), N, m, HS)
        C, ug, valid = self._Cc.copy(), self._ugc.copy(), self._valid.copy()
        a = hs[..., :NA]                                                  # (nb, N, m, 3)
        sl = self._rows["hs"]
        C[:, :, sl, :NA] = a
        nxy = np.sqrt(a[..., 0] ** 2 + a[..., 1] ** 2 + 1e-12)
        C[:, :, sl, ID] = (self._eps_o[:, None, None] * nxy
                           + self._eps_psi[:, None, None] * np.abs(a[..., 2]))
        ug[:, :, sl] = hs[..., NA]
        valid[:, :, sl] = np.any(a != 0.0, axis=3)                        # (nb, N, m)
        if not prob.rweights.contingency_floors:
            floor = (a[1:, ..., 0] ** 2 + a[1:, ..., 1] ** 2) == 0.0
            valid[1:, :, sl] &= ~floor
        # the primary's norm rows matter only for thrusters with uncertainty
        nsl = self._rows["norm"]
        valid[0, :N - 1, nsl] = (a_w[0] > 0.0)[self._norm_thruster][None, :]
        return C, self._Dc, ug, valid

    def _edges(self, Z, F, boxes, a_w):
        """The linearized dynamics of every edge; the largest gap of the iterate."""
        N, dk = self.N, self.dk
        nb = len(PLANS)
        th = np.repeat(np.array([b[0] for b in boxes]), N, axis=0)
        xs = Z[:, :N, :NX].reshape(nb * N, NX)
        fs = F.reshape(nb * N, NF)
        xn, Av, Bv = self._lin(xs.T, fs.T, th.T)
        xn = xn.T.reshape(nb, N, NX)
        A6 = Av.T.reshape(nb, N, NX, NX).transpose(0, 1, 3, 2)        # column-major vec
        B6 = Bv.T.reshape(nb, N, NF, NX).transpose(0, 1, 3, 2)
        c6 = xn - np.einsum("bkij,bkj->bki", A6, xs.reshape(nb, N, NX)) \
            - np.einsum("bkij,bkj->bki", B6, fs.reshape(nb, N, NF))
        A = np.zeros((nb, N, NXN, NXN))
        A[:, :, :NX, :NX] = A6
        A[:, :, NX, 3], A[:, :, NX, NX] = dk, 1.0
        A[:, :, ID, ID] = self._rho[:, None]
        B = np.zeros((nb, N, NXN, NUN))
        B[:, :, :NX, :NF] = B6
        B[0, :, ID, NF:] = a_w[0]                 # the primary's tube grows with its t
        bvec = np.zeros((nb, N, NXN))
        bvec[:, :, :NX] = c6
        bvec[:, :, ID] = self._dbar[:, None]
        A0, B0, b0 = A[:, 0, :, :NZ], B[:, 0].copy(), bvec[:, 0].copy()
        B0[:, ID, NF:] = a_w                      # every plan's first step: the shared t_0
        b0[:, ID] += self._rho * self._delta0
        return A0, B0, b0, A[:, 1:], B[:, 1:], bvec[:, 1:]

    def _costs(self, p):
        prob, N = self.prob, self.N
        nb = len(PLANS)
        sl = prob.p_slices
        ref = p[sl["ref"]].reshape(N + 1, 4)
        u_ref, q_u = p[sl["u_ref"]], p[sl["q_u"]]
        Hv, gv = self._quad(ref[:N].T, np.full((1, N), u_ref), np.full((1, N), q_u))
        nv = NZ + NF
        Hs = Hv.T.reshape(N, nv, nv)
        gs = gv.T
        HN, gN = self._quadN(ref[N], u_ref, q_u, p[sl["k_term"]])
        HN = HN.reshape(NZ, NZ)
        sc = self._scale[:, None, None, None]
        Q = np.zeros((nb, N, NXN, NXN))
        Q[:, :N - 1, :NZ, :NZ] = sc * Hs[None, 1:, :NZ, :NZ]
        Q[:, N - 1, :NZ, :NZ] = self._scale[:, None, None] * HN
        S = np.zeros((nb, N, NUN, NXN))
        S[:, :N - 1, :NF, :NZ] = sc * Hs[None, 1:, NZ:, :NZ]
        R = np.zeros((nb, N, NUN, NUN))
        R[:, :N - 1, :NF, :NF] = sc * Hs[None, 1:, NZ:, NZ:]
        R[:, :, range(NF, NUN), range(NF, NUN)] = T_REG
        q = np.zeros((nb, N, NXN))
        q[:, :N - 1, :NZ] = self._scale[:, None, None] * gs[None, 1:, :NZ]
        q[:, N - 1, :NZ] = self._scale[:, None] * gN
        r = np.zeros((nb, N, NUN))
        r[:, :N - 1, :NF] = self._scale[:, None, None] * gs[None, 1:, NZ:]
        r[:, :, NF:] = T_WEIGHT
        tot = float(self._scale.sum())
        root = {"Q0": tot * Hs[0, :NZ, :NZ], "S0": np.zeros((NUN, NZ)),
                "R0": np.zeros((NUN, NUN)), "q0": tot * gs[0, :NZ], "r0": np.zeros(NUN)}
        root["S0"][:NF] = tot * Hs[0, NZ:, :NZ]
        root["R0"][:NF, :NF] = tot * Hs[0, NZ:, NZ:]
        root["R0"][range(NF, NUN), range(NF, NUN)] = T_REG
        root["r0"][:NF] = tot * gs[0, NZ:]
        root["r0"][NF:] = len(PLANS) * T_WEIGHT   # each plan's t_0 in (6.7), shared here
        return root, {"Q": Q, "S": S, "R": R, "q": q, "r": r}

    @staticmethod
    def _slack(C, D, ug, X, U):
        return ug - np.einsum("bkcx,bkx->bkc", C, X) - np.einsum("bkcu,bku->bkc", D, U)

    def _qp(self, Z, F, Tt, Dl, p, z0, boxes, a_w, rows, costs, cold: bool):
        """Linearize at the iterate (Z (nb, N+1, NZ), F (nb, N, NF), T (nb, N, 3), delta
        (nb, N+1)) and solve the QP with the rows that may be active (module docstring).
        Returns the QP's (Z, F, T, delta)."""
        N = self.N
        nb = len(PLANS)
        A0, B0, b0, A, B, bvec = self._edges(Z, F, boxes, a_w)
        C, D, ug, valid = rows
        X = np.concatenate([Z[:, 1:], Dl[:, 1:, None]], axis=2)          # (nb, N, NXN)
        U = np.zeros((nb, N, NUN))
        U[:, :N - 1, :NF] = F[:, 1:]
        U[:, :N - 1, NF:] = Tt[:, 1:]
        if cold or not self.screen:
            sel = valid.copy()
        else:
            sel = valid & (self._slack(C, D, ug, X, U) < self._margin)
        root, node_costs = costs
        for _ in range(SCREEN_ROUNDS):
            count = sel.sum(axis=2).max(axis=1)
            # a slot of QP sizes per kind of branch (one workspace each), never more rows
            # than there are
            ngs = tuple(min(next((s for s in _SLOTS if s >= c), c), C.shape[2])
                        for c in (int(count[0]), int(count[1:].max())))
            ng = max(ngs)
            order = np.argsort(~sel, axis=2, kind="stable")[:, :, :ng]
            keep = np.take_along_axis(sel, order, axis=2)
            Cq = np.take_along_axis(C, order[..., None], axis=2) * keep[..., None]
            Dq = np.take_along_axis(D, order[..., None], axis=2) * keep[..., None]
            ugq = np.where(keep, np.take_along_axis(ug, order, axis=2), BIG)
            data = dict(
                **root, x0=z0, lbu0=self._lbu0, ubu0=self._ubu0, D0=self._D0, lg0=self._lg0,
                ug0=self._ug0, A0=A0, B0=B0, b0=b0, **node_costs, lbx=self._lbx,
                ubx=self._ubx, lbu=self._lbu, ubu=self._ubu, C=Cq, D=Dq,
                lg=np.full(ugq.shape, -BIG), ug=ugq, A=A, B=B, b=bvec)
            # while the hard problem stays infeasible, go straight to the relaxed QP
            status = -1
            if not (self.relax and self._relaxing):
                qp = self._tree(ngs)
                status = qp.solve(**data)
                self.qp_solves += 1
            if status != 0 and self.relax and self._allow_relax:
                # no hard solution: the least-violation plan (exact L1 penalty) of the rows
                # after the first input (that one stays in the tightened force polytope)
                qp = self._tree(ngs, soft=True)
                status = qp.solve(**data)
                self.qp_solves += 1
                if status == 0:
                    self.max_slack = max(self.max_slack, qp.max_slack)
                    self.primary_slack = max(self.primary_slack, qp.branch_slack(0))
            self.qp = qp
            if status != 0:
                raise RuntimeError(f"HPIPM returned status {status}")
            Xs, Us = qp.x, qp.u.copy()
            Us[:, N - 1] = 0.0
            missed = valid & ~sel & (self._slack(C, D, ug, Xs, Us) < -1e-7)
            if not missed.any():
                break
            sel |= missed
        else:
            raise RuntimeError("row screening did not settle")
        Zn = np.empty_like(Z)
        Zn[:, 0] = z0
        Zn[:, 1:] = Xs[:, :, :NZ]
        Fn = np.empty_like(F)
        Fn[:, 0] = qp.u0[:NF]
        Fn[:, 1:] = Us[:, :N - 1, :NF]
        Tn = np.empty((nb, N, NTHETA))
        Tn[:, 0] = qp.u0[NF:]
        Tn[:, 1:] = Us[:, :N - 1, NF:]
        Tn[1:, 1:] = 0.0
        Dn = np.empty((nb, N + 1))
        Dn[:, 0] = self._delta0
        Dn[:, 1:] = Xs[:, :, ID]
        return Zn, Fn, Tn, Dn

    def _pack(self, Z, F, T, Dl, a_w, boxes) -> np.ndarray:
        """The decision vector of (6.7). t is raised to the epigraph of the forces where
        the QP's tolerance left it below (or where it is free: no uncertainty), and the
        tube is recomputed from it by (6.7d)-(6.7e): the returned tube is exactly the
        recursion's, never smaller. The first predicted state of every plan is the RK4
        step (6.7c) from the measured state with the applied input, not its
        linearization: the one-step tube (tube_checks) is then exactly the theory's."""
        Z = Z.copy()
        th = np.array([b[0] for b in boxes])
        Z[:, 1, :NX] = np.asarray(self._step1(Z[:, 0, :NX].T, F[:, 0].T, th.T)).T
        Z[:, 1, NX] = Z[:, 0, NX] + Z[:, 0, 3] * self.dk
        plans = {}
        for b, plan in enumerate(PLANS):
            epi = norm_epigraph(F[b])
            Tb = np.where(a_w[b][None, :] > 0.0, np.maximum(T[b], epi), epi)
            W = self._dbar[b] + Tb @ a_w[b]
            delta = np.empty(self.N + 1)
            delta[0] = Dl[b, 0]
            for k in range(self.N):
                delta[k + 1] = self._rho[b] * delta[k] + W[k]
            plans[plan] = {"z": Z[b], "f": F[b], "t": Tb, "delta": delta, "w": W}
        return self.prob.pack(plans)

    def _fallback(self, p, lbw, ubw, warm, t0) -> PlanResult:
        """IPOPT on (6.7) from the same warm start, when no QP could be solved."""
        from seaway.planning.backends import IpoptBackend

        if self._ipopt is None:
            self._ipopt = IpoptBackend(self.prob, max_iter=300, max_wall_time_s=30.0)
        self.fallbacks += 1
        res = self._ipopt.solve(p, lbw, ubw, WarmStart(warm.w))
        ms = (time.perf_counter() - t0) * 1e3
        self._failed_last = not res.usable
        return PlanResult(res.status, res.w, None, None, res.cost, ms, res.iterations,
                          res.max_violation)

    def _insane(self, Z: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Per plan: whether its iterate is outside the region the linearization means
        anything in (non-finite, velocities beyond SANE_FACTOR x the design's box, forces
        beyond their bounds)."""
        s = self.prob.design.settings
        vmax = SANE_FACTOR * np.array([max(abs(s.surge[0]), abs(s.surge[1])), s.sway_max,
                                       s.yaw_rate_max])
        finite = np.isfinite(Z).all(axis=(1, 2)) & np.isfinite(F).all(axis=(1, 2))
        with np.errstate(invalid="ignore"):
            vel = (np.abs(Z[:, :, 3:6]) <= vmax).all(axis=(1, 2))
            idx = np.asarray(FORCE_THRUSTER)
            frc = (np.abs(F) <= SANE_FACTOR * self.prob.t_bar[idx]).all(axis=(1, 2))
        return ~(finite & vel & frc)

    def _sane(self, Z, F, z0, boxes):
        """Replace an insane plan's iterate (``_insane``) by the primary's, or, if that
        is insane too, by a nominal roll-out from z0 at the previous plan's first force
        (clipped), so that every QP linearizes at a physical trajectory."""
        bad = self._insane(Z, F)
        if not bad.any():
            return Z, F
        Z, F = Z.copy(), F.copy()
        if bad[0]:
            f = np.nan_to_num(F[0, 0], nan=0.0, posinf=0.0, neginf=0.0)
            idx = np.asarray(FORCE_THRUSTER)
            f = np.clip(f, -self.prob.t_bar[idx], self.prob.t_bar[idx])
            Z[0, 0] = z0
            F[0] = f
            th = boxes[0][0]
            for k in range(self.N):
                xn = np.asarray(self.prob.em.step(Z[0, k, :NX], f, th)).ravel()
                Z[0, k + 1, :NX] = xn
                Z[0, k + 1, NX] = Z[0, k, NX] + self.dk * Z[0, k, 3]
        for b in np.flatnonzero(bad):
            if b:
                Z[b], F[b] = Z[0], F[0]
                cols = [j for j in range(NF) if FORCE_THRUSTER[j] == b - 1]
                F[b, 1:, cols] = 0.0
        self.resets += int(bad.sum())
        return Z, F

    def solve(self, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              warm: WarmStart) -> PlanResult:
        prob = self.prob
        t0 = time.perf_counter()
        w = np.clip(warm.w, lbw, ubw)
        parts = [prob.unpack(w, plan) for plan in PLANS]
        Z = np.stack([v["z"] for v in parts])
        F = np.stack([v["f"] for v in parts])
        Tt = np.stack([v["t"] for v in parts])
        Dl = np.stack([v["delta"] for v in parts])
        z0 = lbw[prob.index["primary"]["z"][0]]
        boxes = self._boxes(p)
        a_w = np.array([prob.designs[plan].w_coefficients(box, prob.t_bar)
                        for plan, (_, box) in zip(PLANS, boxes, strict=True)])
        rows = self._rows_of(p, a_w)
        costs = self._costs(p)
        # cold (all rows, iterated to convergence) at the first solve and after a failure
        cold = self._first or self._failed_last
        iters = self.first_iterations if cold else self.iterations
        tol = self.first_tol if cold else self.step_tol
        status, done, sol = SolveStatus.FAILED, 0, None
        self.max_slack = 0.0
        Z, F = self._sane(Z, F, z0, boxes)
        # skip the hard QP only while the primary plan itself needed slack: a relaxation of
        # the contingency plans alone, cheaper per unit (CONTINGENCY_RELAX), can persist
        # in the relaxed QP after the hard problem has become feasible again
        self._relaxing = self.relaxed and self.primary_slack > 1e-6
        self.primary_slack = 0.0
        for it in range(iters):
            # a later iteration of a warm solve that finds the hard QP infeasible stops
            # there (keeping its last iterate) rather than relaxing
            self._allow_relax = cold or it == 0 or self._relaxing
            try:
                Zn, Fn, Tn, Dn = self._qp(Z, F, Tt, Dl, p, z0, boxes, a_w, rows, costs, cold)
            except (RuntimeError, np.linalg.LinAlgError):
                break               # keep the last iterate that solved, if any
            done += 1
            if cold:
                step = max(float(np.max(np.abs(Zn[:, :, :NA] - Z[:, :, :NA]))),
                           float(np.max(np.abs(Fn - F))))
            else:
                # the primary plan's poses: the lightly weighted contingency plans converge
                # slowly (their cost is 1 % of the primary's) and are iterated on over the
                # steps, as RTI does; their constraints are satisfied by every QP
                step = float(np.max(np.abs(Zn[0, :, :NA] - Z[0, :, :NA])))
            Z, F, Tt, Dl = Zn, Fn, Tn, Dn
            sol = (Zn, Fn, Tn, Dn)
            status = SolveStatus.OK
            if step < tol:
                break
        self._first = self._first and status is not SolveStatus.OK
        self._failed_last = sol is None
        self.relaxed = status is SolveStatus.OK and self.max_slack > 1e-6
        if self.relaxed:
            status = SolveStatus.RELAXED
        if sol is None:
            if self.fallback:
                return self._fallback(p, lbw, ubw, warm, t0)
            ms = (time.perf_counter() - t0) * 1e3
            return PlanResult(SolveStatus.FAILED, warm.w, None, None, float("inf"), ms, 0,
                              float("inf"))
        wn = self._pack(*sol, a_w, boxes)
        g = np.asarray(self._g(wn, p)).ravel()
        viol = constraint_violation(prob, g, wn, lbw, ubw)
        cost = float(self._cost(wn, p))
        ms = (time.perf_counter() - t0) * 1e3
        return PlanResult(status, wn, None, None, cost, ms, done, viol)
