"""The SDP (6.8) in its discrete-time form, in CVXPY (Clarabel, SCS as fallback).

Decision variables X = P^-1 (6x6), Y = K X (5x6) and the squared tightening constants
s_j = eps_j^2, s_o = eps_o^2, s_psi = eps_psi^2. Constraints, for every Jacobian
sample (A_i, B_i) (grid point x vertex of theta), following Koehler, Soloperto, Mueller
& Allgoewer, IEEE TAC 2021 (docs/rampc.md lists each deviation from the print):

    [[rho^2 X, (A_i X + B_i Y)^T], [A_i X + B_i Y, X]] >= 0        contraction, (6.8b)
    [[1, d^T], [d, X]] >= 0 for every vertex d of the box D          scale: ||d||_P <= 1, (6.8c)
    [[s_j, L_j [X; Y]], [(L_j [X; Y])^T, X]] >= 0                    eps_j, (6.8d)
    C X C^T <= s_o I,   X_psi,psi <= s_psi                           eps_o, eps_psi, (6.8e)
    X >= 0                                                           (6.8f)

minimizing sum_j c_j s_j + c_o s_o + c_psi s_psi (6.8a), with c_j = 1 / range_j^2.
Everything is solved in scaled coordinates x = S_x x~, u = S_u u~ (S_x = diag(d_box),
S_u = input half-ranges) so that the data are O(1); the result is scaled back.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from seaway.vessel.model import NU, NX

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SdpData:
    """Everything the SDP needs, in physical units."""

    A: np.ndarray           # (n, 6, 6) Jacobian samples A~_i
    B: np.ndarray           # (n, 6, 5) B~_i
    L_s: np.ndarray         # (n_s, 11) rows of L^s [x; u] <= l^s
    c_s: np.ndarray         # (n_s,) objective weights of s_j
    C: np.ndarray           # (2, 6) position selector
    c_o: float
    c_psi: float
    d_vertices: np.ndarray  # (m, 6) vertices of D (or of its rotations)
    x_scale: np.ndarray     # (6,)
    u_scale: np.ndarray     # (5,)
    idle_inputs: tuple[int, ...] = ()   # inputs the feedback K must not use (rows of Y = 0)


@dataclass(frozen=True)
class SdpSolution:
    rho: float
    X: np.ndarray
    Y: np.ndarray
    eps_s: np.ndarray
    eps_o: float
    eps_psi: float
    objective: float
    status: str
    solver: str

    @property
    def P(self) -> np.ndarray:
        return np.linalg.inv(self.X)

    @property
    def K(self) -> np.ndarray:
        return self.Y @ self.P


class TubeSdp:
    """(6.8) built once for a set of Jacobian samples; rho is a CVXPY parameter."""

    def __init__(self, data: SdpData) -> None:
        self.data = data
        Sx, Su = np.diag(data.x_scale), np.diag(data.u_scale)
        Sx_inv = np.diag(1 / data.x_scale)
        Xs = cp.Variable((NX, NX), symmetric=True, name="X")
        Ys = cp.Variable((NU, NX), name="Y")
        r2 = cp.Parameter(nonneg=True, name="rho2")
        s = cp.Variable(data.L_s.shape[0], nonneg=True, name="s")
        s_o = cp.Variable(nonneg=True, name="s_o")
        s_psi = cp.Variable(nonneg=True, name="s_psi")
        cons = [Xs >> 1e-9 * np.eye(NX)]
        if data.idle_inputs:
            cons.append(Ys[list(data.idle_inputs), :] == 0)
        for A, B in zip(data.A, data.B, strict=True):
            As = Sx_inv @ A @ Sx
            Bs = Sx_inv @ B @ Su
            M = As @ Xs + Bs @ Ys
            cons.append(cp.bmat([[r2 * Xs, M.T], [M, Xs]]) >> 0)
        for d in data.d_vertices:
            ds = (d / data.x_scale)[:, None]
            cons.append(cp.bmat([[np.ones((1, 1)), ds.T], [ds, Xs]]) >> 0)
        Ls = data.L_s @ np.diag(np.concatenate([data.x_scale, data.u_scale]))
        XY = cp.vstack([Xs, Ys])
        for j, row in enumerate(Ls):
            r = row[None, :] @ XY
            cons.append(cp.bmat([[cp.reshape(s[j], (1, 1), order="C"), r], [r.T, Xs]]) >> 0)
        Cs = data.C @ Sx
        cons.append(Cs @ Xs @ Cs.T << s_o * np.eye(Cs.shape[0]))
        cons.append(data.x_scale[2] ** 2 * Xs[2, 2] <= s_psi)
        obj = data.c_s @ s + data.c_o * s_o + data.c_psi * s_psi
        self._vars = (Xs, Ys, s, s_o, s_psi)
        self._r2 = r2
        self.problem = cp.Problem(cp.Minimize(obj), cons)

    def solve(self, rho: float) -> SdpSolution | None:
        """Solve at contraction rate rho; None if infeasible (or no solver succeeds)."""
        self._r2.value = rho ** 2
        for solver in ("CLARABEL", "SCS"):
            try:
                self.problem.solve(solver=solver)
            except cp.error.SolverError as exc:
                log.debug("SDP at rho=%.4f: %s failed (%s)", rho, solver, exc)
                continue
            status = self.problem.status
            if status in ("infeasible", "infeasible_inaccurate"):
                return None
            if status in ("optimal", "optimal_inaccurate"):
                return self._solution(rho, status, solver)
        return None

    def _solution(self, rho: float, status: str, solver: str) -> SdpSolution:
        Xs, Ys, s, s_o, s_psi = self._vars
        Sx, Su = np.diag(self.data.x_scale), np.diag(self.data.u_scale)
        X = Sx @ Xs.value @ Sx
        X = (X + X.T) / 2
        Y = Su @ Ys.value @ Sx
        return SdpSolution(rho=rho, X=X, Y=Y, eps_s=np.sqrt(np.maximum(s.value, 0.0)),
                           eps_o=float(np.sqrt(max(s_o.value, 0.0))),
                           eps_psi=float(np.sqrt(max(s_psi.value, 0.0))),
                           objective=float(self.problem.value), status=status, solver=solver)


def contraction_factors(P: np.ndarray, K: np.ndarray, A: np.ndarray,
                        B: np.ndarray) -> np.ndarray:
    """||A_i + B_i K||_P = ||P^1/2 (A_i + B_i K) P^-1/2||_2 for every sample (n,)."""
    Lc = np.linalg.cholesky(P)            # P = Lc Lc^T, ||z||_P = ||Lc^T z||
    M = Lc.T @ (A + B @ K) @ np.linalg.inv(Lc).T
    return np.linalg.norm(M, ord=2, axis=(1, 2))


def lmi_min_eigenvalues(sol: SdpSolution, A: np.ndarray, B: np.ndarray,
                        x_scale: np.ndarray) -> np.ndarray:
    """Smallest eigenvalue of the contraction LMI at every sample, in the SDP's scaling.

    The LMI is homogeneous in (X, Y); it is evaluated in the scaled coordinates the
    SDP was solved in (X~ = S^-1 X S^-1), where X~ = O(1).
    """
    Sinv = np.diag(1 / x_scale)
    Xs = Sinv @ sol.X @ Sinv
    M = np.einsum("ij,njk,kl->nil", Sinv, A @ sol.X + B @ sol.Y, Sinv)
    top = np.concatenate([np.broadcast_to(sol.rho ** 2 * Xs, M.shape), M.transpose(0, 2, 1)], 2)
    bot = np.concatenate([M, np.broadcast_to(Xs, M.shape)], 2)
    return np.linalg.eigvalsh(np.concatenate([top, bot], 1))[:, 0]
