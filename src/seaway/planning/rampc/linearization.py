"""The error dynamics the tube design works on, in the Cartesian force inputs.

The nominal model is the RK4 step x+ = F(x, f, theta) of the continuous dynamics with the
thruster force components f as inputs (:func:`~seaway.planning.rampc.forces.cartesian_dynamics`),
affine in theta and f in continuous time. The incremental Lyapunov function measures the
deviation in the **nominal body frame** (docs/rampc.md, "why a rotating frame"):

    e = T(psi_bar) (x - x_bar),  T(psi) = blockdiag(R2(psi)^T, 1, 1, 1, 1),

with the heading difference wrapped to (-pi, pi]. The model is equivariant under
rotations and translations of the plane, so one step of the error obeys

    e+ = Rot(-phi) [F(x~, f, theta) - F(x~_bar, f_bar, theta)],   phi = psi_bar+ - psi_bar,

where x~_bar = (0, 0, 0, nu_bar) and x~ = x~_bar + e are the two states seen from
the nominal's frame and Rot(-phi) = T(phi) rotates the position error into the next
nominal frame. Its Jacobian is

    A~ = Rot(-phi) dF/dx (psi_rel, nu, f, theta),   B~ = Rot(-phi) dF/df (...),

from ``ca.jacobian`` -- nothing is written twice. The heading enters only through psi_rel
(the heading along the segment between x~_bar and x~, bounded by the tube); phi is the
nominal's own heading increment F(x~_bar, f, theta)[2]. In continuous time B does not
depend on f at all; RK4 couples it to the state within the step (O(dt^2)).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from seaway.planning.rampc.forces import FORCE_NAMES, NF, cartesian_dynamics
from seaway.vessel.model import NTAU, NTHETA, NX, VesselModel

#: names of the grid coordinates, in order: heading along the segment, body velocities,
#: thruster force components
GRID_NAMES = ("psi_rel", "u", "v", "r", *FORCE_NAMES)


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

    ``jac(g, theta) -> (A~, B~)`` with g the 9 grid coordinates of :data:`GRID_NAMES`;
    ``step(x, f, theta) -> x+`` the nominal RK4 step; ``G(x, f, theta) -> dF/dtheta`` (6x3),
    the input map of the fault parameters (6.23).
    """

    dt_s: float
    substeps: int
    jac: ca.Function
    step: ca.Function
    G: ca.Function
    depends: tuple[bool, ...]   # which grid coordinates enter (A~, B~)

    def jacobians(self, grid: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate (A~, B~) at many points: grid (n, 9), theta (n, 3) -> (n,6,6), (n,6,5)."""
        grid, theta = np.atleast_2d(grid), np.atleast_2d(theta)
        n = grid.shape[0]
        A, B = self.jac.map(n)(grid.T, theta.T)
        A = np.asarray(A).reshape(NX, NX, n, order="F").transpose(2, 0, 1)
        B = np.asarray(B).reshape(NX, NF, n, order="F").transpose(2, 0, 1)
        return A, B

    def G_many(self, x: np.ndarray, f: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """dF/dtheta at many points: (n, 6), (n, 5), (n, 3) -> (n, 6, 3)."""
        x, f, theta = np.atleast_2d(x), np.atleast_2d(f), np.atleast_2d(theta)
        n = max(x.shape[0], f.shape[0], theta.shape[0])
        x, f, theta = (np.broadcast_to(a, (n, a.shape[1])) for a in (x, f, theta))
        G = np.asarray(self.G.map(n)(x.T, f.T, theta.T))
        return G.reshape(NX, NTHETA, n, order="F").transpose(2, 0, 1)

    def steps(self, x: np.ndarray, f: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """F(x, f, theta) at many points ((n, 6), (n, 5), (n, 3) -> (n, 6))."""
        x, f, theta = np.atleast_2d(x), np.atleast_2d(f), np.atleast_2d(theta)
        n = max(x.shape[0], f.shape[0], theta.shape[0])
        x, f, theta = (np.broadcast_to(a, (n, a.shape[1])) for a in (x, f, theta))
        return np.asarray(self.step.map(n)(x.T, f.T, theta.T)).T


def error_model(model: VesselModel, dt_s: float, substeps: int = 1) -> ErrorModel:
    """Build the error-dynamics Jacobians of the RK4 step in the force inputs."""
    fc = cartesian_dynamics(model)
    xs = ca.SX.sym("x", NX)
    fs = ca.SX.sym("f", NF)
    th = ca.SX.sym("theta", NTHETA)
    zero = ca.DM.zeros(NTAU)
    h = dt_s / substeps
    xn = xs
    for _ in range(substeps):
        k1 = fc(xn, fs, th, zero)
        k2 = fc(xn + h / 2 * k1, fs, th, zero)
        k3 = fc(xn + h / 2 * k2, fs, th, zero)
        k4 = fc(xn + h * k3, fs, th, zero)
        xn = xn + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("rampc_step", [xs, fs, th], [xn], ["x", "f", "theta"], ["x_next"])
    G = ca.Function("rampc_G", [xs, fs, th], [ca.jacobian(xn, th)], ["x", "f", "theta"], ["G"])
    g = ca.SX.sym("g", len(GRID_NAMES))
    x = ca.vertcat(0, 0, g[0], g[1], g[2], g[3])
    f = g[4:4 + NF]
    phi = step(ca.vertcat(0, 0, 0, g[1], g[2], g[3]), f, th)[2]
    A_of = ca.Function("A_step", [xs, fs, th], [ca.jacobian(xn, xs)])
    B_of = ca.Function("B_step", [xs, fs, th], [ca.jacobian(xn, fs)])
    c, s = ca.cos(phi), ca.sin(phi)
    rot = ca.SX.eye(NX)
    rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, s, -s, c      # T(phi) = Rot(-phi)
    A = rot @ A_of(x, f, th)
    B = rot @ B_of(x, f, th)
    depends = tuple(bool(ca.depends_on(ca.vertcat(ca.vec(A), ca.vec(B)), g[i]))
                    for i in range(len(GRID_NAMES)))
    jac = ca.Function("rampc_jac", [g, th], [A, B], ["g", "theta"], ["A", "B"])
    return ErrorModel(dt_s=float(dt_s), substeps=int(substeps), jac=jac, step=step, G=G,
                      depends=depends)
