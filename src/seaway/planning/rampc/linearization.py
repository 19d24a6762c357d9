"""The error dynamics the tube design works on, derived from ``VesselModel.split``.

The discrete model is the theta-linear split x+ = f(x) + G(u) theta (5.1)/(6.14).
The incremental Lyapunov function measures the deviation in the **nominal body
frame** (docs/rampc.md, "why a rotating frame"):

    e = T(psi_bar) (x - x_bar),  T(psi) = blockdiag(R2(psi)^T, 1, 1, 1, 1),

with the heading difference wrapped to (-pi, pi]. The model is equivariant under
rotations and translations of the plane, so one step of the error obeys

    e+ = Rot(-phi) [F(x~) - F(x~_bar)],   phi = psi_bar+ - psi_bar,

where x~_bar = (0, 0, 0, nu_bar) and x~ = x~_bar + e are the two states seen from
the nominal's frame and Rot(-phi) = T(phi) rotates the position error into the next
nominal frame. Its Jacobian is

    A~ = Rot(-phi) A(psi_rel, nu),   B~ = B(u, theta)

(B has no position rows, so the rotation leaves it unchanged), with A = df/dx and
B = d(G(u) theta)/du from ``ca.jacobian`` of the split -- nothing is written twice.
A depends on the heading only through psi_rel (the heading along the segment between
x~_bar and x~, bounded by the tube) and on (u, v, r); B on the inputs and affinely
on theta.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from seaway.vessel.model import NTHETA, NU, NX, VesselModel

#: names of the grid coordinates, in order: heading along the segment, body
#: velocities, inputs, and the rotation of the nominal frame over one step
GRID_NAMES = ("psi_rel", "u", "v", "r", "tau_l", "tau_r", "tau_b", "alpha_l", "alpha_r", "phi")


def frame_rotation(psi: float | np.ndarray) -> np.ndarray:
    """T(psi): the position rows rotated by R2(psi)^T, the others unchanged ((n,) -> (n,6,6))."""
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    T = np.tile(np.eye(NX), (psi.size, 1, 1))
    c, s = np.cos(psi), np.sin(psi)
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, s, -s, c
    return T


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def frame_error(x: np.ndarray, x_bar: np.ndarray) -> np.ndarray:
    """e = T(psi_bar)(x - x_bar) with the heading difference wrapped; rows are states."""
    x, x_bar = np.atleast_2d(x), np.atleast_2d(x_bar)
    d = x - x_bar
    d[:, 2] = wrap(d[:, 2])
    T = frame_rotation(x_bar[:, 2])
    return np.einsum("nij,nj->ni", T, d)


@dataclass(frozen=True)
class ErrorModel:
    """CasADi functions of the error dynamics of one discretization (dt_s, substeps).

    ``jac(g, theta) -> (A~, B~)`` with g the 10 grid coordinates of :data:`GRID_NAMES`;
    ``dpsi(nu, u, theta) -> phi`` the nominal heading increment over one step;
    ``f``, ``G`` the split itself (x -> x+, u -> 6x3).
    """

    dt_s: float
    substeps: int
    jac: ca.Function
    dpsi: ca.Function
    f: ca.Function
    G: ca.Function
    depends: tuple[bool, ...]   # which grid coordinates enter (A~, B~)

    def jacobians(self, grid: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate (A~, B~) at many points: grid (n, 10), theta (n, 3) -> (n,6,6), (n,6,5)."""
        grid, theta = np.atleast_2d(grid), np.atleast_2d(theta)
        n = grid.shape[0]
        A, B = self.jac.map(n)(grid.T, theta.T)
        A = np.asarray(A).reshape(NX, NX, n, order="F").transpose(2, 0, 1)
        B = np.asarray(B).reshape(NX, NU, n, order="F").transpose(2, 0, 1)
        return A, B

    def G_many(self, u: np.ndarray) -> np.ndarray:
        """G(u) at many inputs: (n, 5) -> (n, 6, 3)."""
        u = np.atleast_2d(u)
        n = u.shape[0]
        G = np.asarray(self.G.map(n)(u.T))
        return G.reshape(NX, NTHETA, n, order="F").transpose(2, 0, 1)

    def heading_increment(self, nu: np.ndarray, u: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """phi = psi_bar+ - psi_bar at many points ((n,3), (n,5), (n,3) -> (n,))."""
        nu, u, theta = np.atleast_2d(nu), np.atleast_2d(u), np.atleast_2d(theta)
        return np.asarray(self.dpsi.map(nu.shape[0])(nu.T, u.T, theta.T)).ravel()


def error_model(model: VesselModel, dt_s: float, substeps: int = 1) -> ErrorModel:
    """Build the error-dynamics Jacobians from ``model.split(dt_s, substeps)``."""
    sp = model.split(dt_s, substeps)
    g = ca.SX.sym("g", len(GRID_NAMES))
    th = ca.SX.sym("theta", NTHETA)
    x = ca.vertcat(0, 0, g[0], g[1], g[2], g[3])
    u = g[4:9]
    phi = g[9]
    xs = ca.SX.sym("x", NX)
    us = ca.SX.sym("u", NU)
    A_of_x = ca.Function("A_split", [xs], [ca.jacobian(sp.f(xs), xs)])
    B_of_u = ca.Function("B_split", [us, th], [ca.jacobian(sp.G(us) @ th, us)])
    c, s = ca.cos(phi), ca.sin(phi)
    rot = ca.SX.eye(NX)
    rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, s, -s, c      # T(phi) = Rot(-phi)
    A = rot @ A_of_x(x)
    B = rot @ B_of_u(u, th)
    depends = tuple(bool(ca.depends_on(ca.vertcat(ca.vec(A), ca.vec(B)), g[i]))
                    for i in range(len(GRID_NAMES)))
    jac = ca.Function("rampc_jac", [g, th], [A, B], ["g", "theta"], ["A", "B"])
    nu = ca.SX.sym("nu", 3)
    x0 = ca.vertcat(0, 0, 0, nu)
    step = sp.f(x0) + sp.G(us) @ th
    dpsi = ca.Function("rampc_dpsi", [nu, us, th], [step[2]], ["nu", "u", "theta"], ["phi"])
    return ErrorModel(dt_s=float(dt_s), substeps=int(substeps), jac=jac, dpsi=dpsi,
                      f=sp.f, G=sp.G, depends=depends)
