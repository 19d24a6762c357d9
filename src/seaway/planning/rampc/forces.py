"""Cartesian thruster forces: the input coordinates of the tube design (docs/rampc.md).

With the inputs u = (tau_l, tau_r, tau_b, alpha_l, alpha_r) the thrust enters as
tau cos(alpha), tau sin(alpha): d(force)/d(alpha) vanishes at zero thrust and changes
sign at alpha = +-pi/2, and no constant feedback gain contracts the error over the
operating region (docs/rampc.md, the polar study). In the force components of each
thruster,

    f = (Fx_l, Fy_l, Fx_r, Fy_r, F_b),   tau_body = B_f diag(theta_l, theta_l, theta_r,
                                                            theta_r, theta_b) f,

the body force is *linear* in f for every theta (B_f is the extended thrust
configuration of :func:`seaway.control.allocation.extended_thrust_matrix`, read off the
vessel model's own thrust matrix), so the input matrix of the dynamics is constant in
the input and affine in theta. The reachable set of one azimuth (thrust in
[tau_min, tau_max], angle in [alpha_min, alpha_max] = [-pi/2, pi/2]) is the forward
half-disk of radius tau_max joined to the backward half-disk of radius |tau_min|,
which is not convex; the design uses an inner polygon of it (:func:`azimuth_polygon`),
so that the input constraints are the polytope (6.5) the chapter assumes.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np
from scipy.spatial import ConvexHull

from seaway.control.allocation import extended_thrust_matrix, inputs_of_forces
from seaway.vessel.model import NTAU, NTHETA, NX, VesselModel
from seaway.vessel.params import VesselParams

__all__ = ["inputs_of_forces", "forces_of_inputs", "azimuth_polygon", "force_box",
           "cartesian_dynamics", "reachable", "theta_scaling", "norm_rows", "norm_epigraph",
           "thruster_force_bound"]

FORCE_NAMES = ("fx_l", "fy_l", "fx_r", "fy_r", "f_b")
NF = len(FORCE_NAMES)
#: which fault parameter scales each force component
FORCE_THRUSTER = (0, 0, 1, 1, 2)


def theta_scaling(theta: ca.SX | np.ndarray) -> ca.SX | np.ndarray:
    """diag(theta_l, theta_l, theta_r, theta_r, theta_b) as a vector (5,)."""
    if isinstance(theta, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(*[theta[i] for i in FORCE_THRUSTER])
    return np.asarray(theta, dtype=float)[list(FORCE_THRUSTER)]


def forces_of_inputs(u: np.ndarray) -> np.ndarray:
    """f = (tau_l cos a_l, tau_l sin a_l, tau_r cos a_r, tau_r sin a_r, tau_b) ((..., 5))."""
    u = np.asarray(u, dtype=float)
    tl, tr, tb, al, ar = (u[..., i] for i in range(5))
    return np.stack([tl * np.cos(al), tl * np.sin(al), tr * np.cos(ar), tr * np.sin(ar), tb],
                    axis=-1)


def reachable(fx: np.ndarray, fy: np.ndarray, params: VesselParams, tol: float = 1e-9
              ) -> np.ndarray:
    """Whether an azimuth can produce the force (fx, fy) within its thrust and angle limits
    (angle range [-pi/2, pi/2]: forward half-disk of radius tau_max, backward of |tau_min|)."""
    if not (math.isclose(params.alpha_min_rad, -math.pi / 2)
            and math.isclose(params.alpha_max_rad, math.pi / 2)):
        raise ValueError("the force-input design needs the azimuth range [-pi/2, pi/2] "
                         f"(vessel limits: alpha in [{params.alpha_min_rad}, "
                         f"{params.alpha_max_rad}])")
    fx, fy = np.asarray(fx, float), np.asarray(fy, float)
    r = np.hypot(fx, fy)
    return np.where(fx >= 0, r <= params.tau_lr_max_N + tol, r <= -params.tau_lr_min_N + tol)


def azimuth_polygon(params: VesselParams, forward_deg: Sequence[float] = (0, 30, 60),
                    reverse: tuple[float, float] = (1.0, 3.0)) -> tuple[np.ndarray, np.ndarray]:
    """An inner polygon {F | A F <= b} of one azimuth's reachable set.

    Vertices: tau_max (cos phi, +-sin phi) for phi in ``forward_deg`` and (-reverse[0],
    +-reverse[1]) behind. The chapter needs a polytope; the reachable set is not convex and
    its supporting line at (0, |tau_min|) is horizontal, so a convex inner set trades
    lateral force against reverse thrust. The defaults keep 6.9 N of side force at 60 deg
    and 1 N of reverse thrust; every edge is checked to be reachable (ValueError if not)."""
    tmax = params.tau_lr_max_N
    pts = [(-reverse[0], -reverse[1]), (-reverse[0], reverse[1])]
    for phi in forward_deg:
        a = math.radians(phi)
        pts += [(tmax * math.cos(a), tmax * math.sin(a)), (tmax * math.cos(a), -tmax * math.sin(a))]
    V = np.unique(np.round(np.array(pts), 12), axis=0)
    hull = ConvexHull(V)
    s = np.linspace(0.0, 1.0, 201)[:, None]
    for i, j in hull.simplices:
        seg = V[i] + s * (V[j] - V[i])
        if not reachable(seg[:, 0], seg[:, 1], params).all():
            raise ValueError(f"azimuth polygon edge {V[i]} -> {V[j]} leaves the reachable set")
    A, b = hull.equations[:, :2], -hull.equations[:, 2]
    return A, b


def force_box(params: VesselParams, **polygon) -> tuple[np.ndarray, np.ndarray]:
    """The input polytope {f | A f <= b} in R^5: the azimuth polygon for each azimuth and
    the bow thruster's interval."""
    Ap, bp = azimuth_polygon(params, **polygon)
    m = len(bp)
    A = np.zeros((2 * m + 2, NF))
    A[:m, 0:2], A[m:2 * m, 2:4] = Ap, Ap
    A[2 * m, 4], A[2 * m + 1, 4] = 1.0, -1.0
    b = np.concatenate([bp, bp, [params.tau_b_max_N, -params.tau_b_min_N]])
    return A, b


def cartesian_dynamics(model: VesselModel) -> ca.Function:
    """xdot(x, f, theta, tau_d) with the force components as input, from the model's own
    drift and thrust matrix: drift(x) + [0; M^-1 (B_f (theta_scaling * f) + tau_d)]."""
    x = ca.SX.sym("x", NX)
    f = ca.SX.sym("f", NF)
    th = ca.SX.sym("theta", NTHETA)
    td = ca.SX.sym("tau_d", NTAU)
    Bf = ca.DM(extended_thrust_matrix(model))
    Minv = ca.DM(model.M_inv)
    acc = Minv @ (Bf @ (theta_scaling(th) * f) + td)
    xdot = model.drift(x) + ca.vertcat(ca.DM.zeros(3, 1), acc)
    return ca.Function("f_cont_forces", [x, f, th, td], [xdot],
                       ["x", "f", "theta", "tau_d"], ["xdot"])


#: directions of the polyhedral bound on an azimuth's force norm (norm_rows)
NORM_DIRECTIONS = 16


def norm_rows(directions: int = NORM_DIRECTIONS) -> tuple[np.ndarray, np.ndarray]:
    """Linear rows ``A_f f + A_t t <= 0`` that imply t_i >= ||f_(i)|| for each thruster i.

    For an azimuth, d_m . f_(i) <= cos(pi / M) t_i along M directions d_m evenly spaced:
    every vector is within pi / M of one of them, so max_m d_m . v >= cos(pi / M) ||v||,
    and the rows force t_i >= ||f_(i)|| (at most 1 / cos(pi / M) - 1 above it: 1.9 % at
    M = 16). For the bow thruster, +-F_b <= t_b. Returns (A_f (n, 5), A_t (n, 3))."""
    Af, At = [], []
    c = math.cos(math.pi / directions)
    for i in range(NTHETA):
        cols = [j for j in range(NF) if FORCE_THRUSTER[j] == i]
        dirs = ([(math.cos(a), math.sin(a)) for a in
                 2 * math.pi * np.arange(directions) / directions] if len(cols) == 2
                else [(1.0,), (-1.0,)])
        for d in dirs:
            rf, rt = np.zeros(NF), np.zeros(NTHETA)
            rf[cols] = d
            rt[i] = -(c if len(cols) == 2 else 1.0)
            Af.append(rf)
            At.append(rt)
    return np.array(Af), np.array(At)


def norm_epigraph(f: np.ndarray, directions: int = NORM_DIRECTIONS) -> np.ndarray:
    """The smallest t (..., 3) the rows of :func:`norm_rows` allow for the forces (..., 5)."""
    Af, At = _norm_rows_cached(directions)
    owner = np.argmin(At, axis=1)
    vals = (np.asarray(f, dtype=float) @ Af.T) / -At[np.arange(len(At)), owner]
    t = np.zeros(vals.shape[:-1] + (NTHETA,))
    for i in range(NTHETA):
        t[..., i] = np.maximum(vals[..., owner == i].max(axis=-1), 0.0)
    return t


@functools.lru_cache(maxsize=4)
def _norm_rows_cached(directions: int) -> tuple[np.ndarray, np.ndarray]:
    return norm_rows(directions)


def thruster_force_bound(params: VesselParams, **polygon) -> np.ndarray:
    """The largest ||f_(i)|| per thruster (3,) over the input polytope (force_box)."""
    A, b = force_box(params, **polygon)
    Ap, bp = A[:len(A) // 2 - 1, 0:2], b[:len(b) // 2 - 1]
    # vertices of the azimuth polygon: intersections of pairs of its edges that satisfy all
    best = 0.0
    for i in range(len(bp)):
        for j in range(i + 1, len(bp)):
            M = Ap[[i, j]]
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            v = np.linalg.solve(M, bp[[i, j]])
            if np.all(Ap @ v <= bp + 1e-9):
                best = max(best, float(np.linalg.norm(v)))
    bow = max(abs(params.tau_b_max_N), abs(params.tau_b_min_N))
    return np.array([best, best, bow])
