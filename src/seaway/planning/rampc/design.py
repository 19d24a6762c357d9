"""Offline design of the contingency RAMPC (section 6.3, Algorithm 6).

:func:`design_tube` solves the SDP (6.8) (discrete-time form, :mod:`.lmis`) over a
gridding of the operating region and the vertices of the fault set, in the force inputs
of :mod:`.forces` and the nominal-body-frame error of :mod:`.linearization`, and
computes Algorithm 6's constants:

- P = X^-1, K = Y P (6.10), the contraction rate rho, the tightening constants
  eps_j^s of every row of the operating polytope Z (6.5) and eps^o of the position
  (any unit normal of a half-space, (6.36)), and eps_psi of the heading;
- d_bar = max_{d in D} ||d||_P (6.24), with D the disturbance box enlarged by the model
  mismatch of the nominal step (plant sub-steps, curvature in theta), and rotated over
  every heading (the disturbance acts in NED, the metric in the body frame);
- n_bar_P = max ||n||_P over the noise box: the tube starts there (6.7b with a measured
  state, not the true one);
- c_B = sqrt(n_theta), eta_0 = 0.5 max_i (theta_max - theta_min) of [0, 1]^3;
- L_B (6.26): c_B max ||G(x, kappa) - G(x_bar, u_bar)||_P / ||x - x_bar||_P over the
  tube region, by sampling plus local maximization (docs/rampc.md gives the density and
  what it changes);
- L_B,rho (6.29) is zero here: the contraction LMI holds at every vertex of the fault set,
  hence (affine in theta) on its convex hull, so rho holds for any nominal theta_bar in it
  and (6.28) needs no correction;
- delta_bar (6.7h): the largest tube whose P-ball keeps the heading error within the
  gridded psi_rel range.

rho is chosen, not only bisected: the smallest feasible rho_min is found by bisection,
then the rho in ``rho_candidates`` (>= rho_min) that minimizes the worst input-row
tightening after N steps of disturbance, max_j eps_j d_bar (1 - rho^N) / (1 - rho), is
kept (a fast contraction needs large gains, hence large eps; a slow one lets the tube grow).

Designs are cached as JSON under ``$SEAWAY_CACHE/rampc``, keyed by the settings and the
vessel parameters (:func:`load_or_design`); ``seaway design`` recomputes them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import linprog, minimize
from scipy.stats import qmc
from tqdm import tqdm

from seaway.codegen import cache_dir
from seaway.planning.rampc.forces import FORCE_THRUSTER, NF, force_box
from seaway.planning.rampc.linearization import (
    GRID_NAMES,
    ErrorModel,
    error_model,
    frame_rotation,
)
from seaway.planning.rampc.lmis import (
    SdpData,
    SdpSolution,
    TubeSdp,
    contraction_factors,
    lmi_min_eigenvalues,
)
from seaway.vessel.model import NTHETA, NX, THRUSTER_NAMES, VesselModel

log = logging.getLogger(__name__)

DESIGN_VERSION = 4
#: vertices of the worst single-fault set Theta_0 of (6.4): {theta in [0,1]^3 | sum >= 2}
SINGLE_FAULT_VERTICES = ((1.0, 1.0, 1.0), (0.0, 1.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 0.0))
CH5_DISTURBANCE = (0.02, 0.03, 0.003, 0.02, 0.03, 0.01)
CH5_NOISE = (0.01, 0.01, 0.001, 0.007, 0.005, 0.012)


@dataclass(frozen=True)
class DesignSettings:
    """What the offline design covers (units: m, rad, m/s, rad/s, N; per sample)."""

    dt_s: float = 0.25
    substeps: int = 1                     # RK4 sub-steps of the nominal model
    plant_substeps: int = 4               # of the plant, for the model mismatch in D
    horizon: int = 41                     # N, for the choice of rho
    surge: tuple[float, float] = (-0.1, 1.3)
    sway_max: float = 0.3
    yaw_rate_max: float = 0.3
    psi_rel_max: float = 0.15             # heading deviation covered by the grid
    forward_deg: tuple[float, ...] = (0.0, 30.0, 60.0)    # azimuth polygon (forces.py)
    reverse: tuple[float, float] = (1.0, 3.0)
    theta_vertices: tuple[tuple[float, float, float], ...] = SINGLE_FAULT_VERTICES
    disturbance: tuple[float, ...] = CH5_DISTURBANCE
    noise: tuple[float, ...] = CH5_NOISE
    grid_points: int = 40                 # Latin-hypercube points (plus the velocity corners)
    validation_points: int = 2000         # fresh samples to check the contraction on
    lipschitz_samples: int = 4000         # samples for L_B before local maximization
    rho_candidates: tuple[float, ...] = (0.9, 0.93, 0.95, 0.97, 0.98, 0.99)
    cutting_rounds: int = 4               # verification rounds on the validation points
    cutting_points: int = 20              # violators added to the grid per round
    c_o: float = 1.0                      # weight of eps_o^2 (times 1 / range^2 = 1 m^-2)
    c_psi: float = 1.0
    fault_force_N: float = 0.0            # shape P for losing this much force (0: D only)
    idle_thruster: int = -1               # a fault plan's design: K leaves this one idle
    seed: int = 0

    def __post_init__(self) -> None:
        if len(self.disturbance) != NX or len(self.noise) != NX:
            raise ValueError("disturbance and noise need one bound per state (6)")
        if min(self.disturbance) < 0 or min(self.noise) < 0:
            raise ValueError("disturbance and noise bounds must be non-negative")
        if not self.surge[0] < self.surge[1] or self.sway_max <= 0 or self.yaw_rate_max <= 0:
            raise ValueError("the operating region must have positive extent")
        if self.grid_points < 1 or self.dt_s <= 0:
            raise ValueError("grid_points must be >= 1 and dt_s > 0")
        if self.idle_thruster not in (-1, *range(NTHETA)):
            raise ValueError("idle_thruster must be -1 (none) or a thruster index 0..2")

    def key(self, model: VesselModel) -> str:
        blob = json.dumps({"v": DESIGN_VERSION, "s": asdict(self),
                           "p": asdict(model.params)}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass
class TubeDesign:
    """Algorithm 6's output (all in physical units; the error is e = T(psi_bar)(x - x_bar))."""

    settings: DesignSettings
    rho: float
    rho_min: float
    P: np.ndarray
    K: np.ndarray                 # f = f_bar + K e
    L_s: np.ndarray               # rows of Z: L_s [x; f] <= l_s (x in the body frame)
    l_s: np.ndarray
    row_names: list[str]
    eps_s: np.ndarray             # h_j + eps_j delta <= 0
    eps_o: float
    eps_psi: float
    d_box: np.ndarray             # disturbance box + model mismatch, per state
    d_bar: float                  # (6.24)
    curv_bar: float               # curvature in theta, P norm per N^2 of
    #                               ||(theta - theta_bar) o f||^2 (model_mismatch)
    n_bar: float                  # noise in the P norm: the initial tube
    c_B: float
    eta_0: float
    L_B: float                    # (6.26)
    L_B_rho: float                # (6.29), zero: see the module docstring
    G_max: float                  # max ||G||_P over the region (for w_bar)
    c_G: np.ndarray               # ||G~_i||_P <= c_G[i] ||f_(i)|| (input_gains), per N
    delta_bar: float              # (6.7h)
    grid_contraction: float       # max ||A + BK||_P over the grid (<= rho)
    validation_contraction: float  # ... over fresh samples
    lmi_min_eig: float            # smallest eigenvalue of the contraction LMIs (scaled)
    merit: float                  # worst input-row tightening after N steps (fraction)
    info: dict = field(default_factory=dict)

    def w_coefficients(self, eta, t_bar) -> list:
        """The coefficients a_i of the linear bound (6.7e) of the mixed uncertainty,

            w = d_bar + sum_i a_i t_i,   a_i = eta_i c_G,i + curv_bar eta_i^2 t_bar_i,

        with t_i >= ||f_(i)|| (the force norm of thruster i, at most t_bar_i). It bounds
        d_bar + sum_i (eta_i c_G,i ||f_(i)|| + curv_bar eta_i^2 ||f_(i)||^2) (below) from
        above, as ||f_(i)||^2 <= t_bar_i ||f_(i)||: the curvature term is about 3 % of the
        gain term at typical forces, and the bound is linear, so the whole tube recursion
        is linear in (delta, t). Works on numbers and on CasADi symbols alike; the problem
        (6.7) and :meth:`mixed_uncertainty` both take it from here."""
        return [eta[i] * float(self.c_G[i]) + self.curv_bar * eta[i] ** 2 * float(t_bar[i])
                for i in range(NTHETA)]

    def mixed_uncertainty(self, eta: np.ndarray, f: np.ndarray, t_bar: np.ndarray,
                          delta: float | np.ndarray = 0.0, lipschitz: bool = False
                          ) -> float:
        """The mixed-uncertainty bound w of (6.22)-(6.25) for theta in theta_bar +- eta
        (per axis) and the nominal force f (5,), in the linear form of
        :meth:`w_coefficients` at t_i = ||f_(i)|| (t_bar (3,): the largest force norm per
        thruster, forces.thruster_force_bound). It comes from

            w >= d_bar + sum_i eta_i c_G,i ||f_(i)|| + curv_bar sum_i eta_i^2 ||f_(i)||^2,

        the split x+ - x_bar+ = [F(x, kappa, theta) - F(x_bar, f, theta)]
        + [F(x_bar, f, theta) - F(x_bar, f, theta_bar)] + d: the first bracket contracts by
        rho because the LMI holds at the *true* theta (every vertex of the fault set,
        hence its hull), the second is G(x_bar, f)(theta - theta_bar), bounded through the
        input gains c_G (input_gains), plus the step's curvature in theta (model_mismatch).
        ``lipschitz=True`` adds the chapter's eta L_B delta (6.22)/(6.25), which comes from
        splitting at theta_bar instead and is needed only when the contraction holds at
        theta_bar alone; with L_B of this design, rho + eta L_B >= 1 already at
        eta = (1 - rho) / L_B (docs/rampc.md)."""
        eta, f = np.asarray(eta, float), np.asarray(f, float)
        idx = np.asarray(FORCE_THRUSTER)
        fi = np.array([np.linalg.norm(f[idx == i]) for i in range(NTHETA)])
        w = self.d_bar + float(np.dot(self.w_coefficients(eta, t_bar), fi))
        if lipschitz:
            w = w + float(np.max(eta)) * self.L_B * float(delta)
        return w

    def G_norm(self, G: np.ndarray) -> np.ndarray:
        """||G||_P = ||P^1/2 G||_2 (induced from the 2-norm of theta), for (..., 6, 3)."""
        Lc = np.linalg.cholesky(self.P)
        return np.linalg.norm(np.einsum("ji,...jk->...ik", Lc, G), ord=2, axis=(-2, -1))

    def to_json(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = asdict(v) if f.name == "settings" else (
                v.tolist() if isinstance(v, np.ndarray) else v)
        return out

    @classmethod
    def from_json(cls, d: dict) -> TubeDesign:
        s = dict(d["settings"])
        for k in ("surge", "forward_deg", "reverse", "disturbance", "noise", "rho_candidates"):
            s[k] = tuple(s[k])
        s["theta_vertices"] = tuple(tuple(v) for v in s["theta_vertices"])
        kw = dict(d)
        kw["settings"] = DesignSettings(**s)
        for k in ("P", "K", "L_s", "l_s", "eps_s", "d_box", "c_G"):
            kw[k] = np.asarray(kw[k], dtype=float)
        return cls(**kw)


# -- the pieces -------------------------------------------------------------------------

def operating_polytope(model: VesselModel, s: DesignSettings
                       ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Z = {(x, f) | L_s [x; f] <= l_s} (6.5): surge, sway, yaw-rate bounds and the force
    polytope; each row scaled so that its range over Z is 1 (the c_j = 1/range^2 of (6.8a))."""
    Af, bf = force_box(model.params, forward_deg=s.forward_deg, reverse=s.reverse)
    rows, rhs, names = [], [], []
    for i, (lo, hi, nm) in enumerate(((s.surge[0], s.surge[1], "u"),
                                      (-s.sway_max, s.sway_max, "v"),
                                      (-s.yaw_rate_max, s.yaw_rate_max, "r"))):
        r = np.zeros(NX + NF)
        r[3 + i] = 1.0
        rows += [r / (hi - lo), -r / (hi - lo)]
        rhs += [hi / (hi - lo), -lo / (hi - lo)]
        names += [f"{nm}_max", f"{nm}_min"]
    # the range of a force row over the force polytope: its support in -a minus in +a
    for j, (a, b) in enumerate(zip(Af, bf, strict=True)):
        lo = linprog(a, A_ub=Af, b_ub=bf, bounds=[(None, None)] * NF).fun
        rng = b - lo
        r = np.concatenate([np.zeros(NX), a]) / rng
        rows.append(r)
        rhs.append(b / rng)
        names.append(f"force_{j}")
    return np.array(rows), np.array(rhs), names


def _force_samples(model: VesselModel, s: DesignSettings, n: int,
                   rng: np.random.Generator) -> np.ndarray:
    """n force vectors uniformly from the force polytope (rejection from its box)."""
    Af, bf = force_box(model.params, forward_deg=s.forward_deg, reverse=s.reverse)
    p = model.params
    lo = np.array([-p.tau_lr_max_N, -p.tau_lr_max_N, -p.tau_lr_max_N, -p.tau_lr_max_N,
                   p.tau_b_min_N])
    hi = np.array([p.tau_lr_max_N] * 4 + [p.tau_b_max_N])
    out = np.empty((0, NF))
    while len(out) < n:
        c = rng.uniform(lo, hi, (4 * n, NF))
        out = np.vstack([out, c[(c @ Af.T <= bf).all(axis=1)]])
    return out[:n]


def _velocity_samples(s: DesignSettings, n: int, rng: np.random.Generator) -> np.ndarray:
    """n body velocities (u, v, r) uniformly from the operating region."""
    return np.column_stack([rng.uniform(*s.surge, n), rng.uniform(-s.sway_max, s.sway_max, n),
                            rng.uniform(-s.yaw_rate_max, s.yaw_rate_max, n)])


def grid(model: VesselModel, s: DesignSettings, n: int, seed: int) -> np.ndarray:
    """Grid coordinates (psi_rel, u, v, r, f): a Latin hypercube over the state part with
    forces from the polytope, plus the 16 corners of the state part (forces at random)."""
    rng = np.random.default_rng(seed)
    lo = np.array([-s.psi_rel_max, s.surge[0], -s.sway_max, -s.yaw_rate_max])
    hi = -lo
    hi[1] = s.surge[1]
    st = lo + qmc.LatinHypercube(d=4, seed=seed).random(n) * (hi - lo)
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    st = np.vstack([st, corners])
    return np.hstack([st, _force_samples(model, s, len(st), rng)])


def jacobian_samples(em: ErrorModel, g: np.ndarray, thetas: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(A~, B~) at every grid point x every theta vertex."""
    G = np.repeat(g, len(thetas), axis=0)
    T = np.tile(thetas, (len(g), 1))
    return em.jacobians(G, T)


def rotated_box_norm(P: np.ndarray, box: np.ndarray, n_psi: int = 720) -> float:
    """max ||T(psi) d||_P over the vertices d of the box and headings psi (the position part
    of a NED vector seen in the nominal body frame), refined by a local search in psi."""
    V = np.array(list(itertools.product(*[(-b, b) for b in box])))
    psi = np.linspace(-np.pi, np.pi, n_psi, endpoint=False)
    T = frame_rotation(psi)
    vals = np.einsum("pij,vj->pvi", T, V)
    q = np.sqrt(np.einsum("pvi,ij,pvj->pv", vals, P, vals))
    best = float(q.max())
    p_i, v_i = np.unravel_index(np.argmax(q), q.shape)

    def neg(ps):
        z = frame_rotation(ps[0])[0] @ V[v_i]
        return -float(np.sqrt(z @ P @ z))

    res = minimize(neg, [psi[p_i]], method="Nelder-Mead", options={"xatol": 1e-8})
    return max(best, -float(res.fun))


def model_mismatch(model: VesselModel, em: ErrorModel, s: DesignSettings,
                   n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """What the nominal step leaves out, sampled over the region, times a safety factor 2:

    - ``substep``: per state, the plant's finer RK4 (``plant_substeps``) against the
      nominal's; added to D;
    - ``curvature``: per state, per unit of ||(theta - theta_bar) o f||_2^2 (N^2), the
      curvature of the RK4 step in theta, F(x, f, theta) - F(x, f, theta_bar)
      - G(x, f, theta_bar) (theta - theta_bar), with theta a single fault (6.4) and
      theta_bar anywhere in [0, 1]^3. theta acts only through the effective forces
      theta_i f_(i), so this is second order in their change; it enters w as
      curv_bar sum_i eta_i^2 ||f_(i)||^2 (TubeDesign.w_coefficients), not as a
      constant in D."""
    rng = np.random.default_rng(s.seed + 7)
    x = np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(-np.pi, np.pi, n),
                         _velocity_samples(s, n, rng)])
    f = _force_samples(model, s, n, rng)
    th = np.ones((n, NTHETA))
    th[np.arange(n), rng.integers(0, NTHETA, n)] = rng.uniform(0, 1, n)
    tb = rng.uniform(0, 1, (n, NTHETA))
    Gb = em.G_many(x, f, tb)
    curv = em.steps(x, f, th) - em.steps(x, f, tb) - np.einsum("nij,nj->ni", Gb, th - tb)
    # theta acts through theta_i f_(i) only, so the remainder is second order in the change
    # of the effective force (theta - theta_bar) o f
    dfe2 = np.maximum(np.sum(((th - tb)[:, list(FORCE_THRUSTER)] * f) ** 2, axis=1), 1e-4)
    fine = error_model(model, s.dt_s, s.plant_substeps) if s.plant_substeps != s.substeps \
        else em
    sub = fine.steps(x, f, th) - em.steps(x, f, th)
    return (2.0 * np.abs(sub).max(axis=0),
            2.0 * (np.abs(curv) / dfe2[:, None]).max(axis=0))


def fault_vertices(em: ErrorModel, s: DesignSettings) -> np.ndarray:
    """The one-step effect of losing ``fault_force_N`` of one force component at cruise
    (surge 0.8 m/s), one row per component: column theta_i of dF/dtheta for
    f = fault_force_N e_j. The SDP's scale condition ||v||_P <= 1 is imposed on these as
    on the disturbance vertices, so that P is shaped for the contingency plan's
    parametric uncertainty as well as for D (docs/rampc.md)."""
    if s.fault_force_N <= 0:
        return np.zeros((0, NX))
    x = np.array([[0.0, 0.0, 0.0, 0.8, 0.0, 0.0]])
    out = []
    for j in range(NF):
        f = np.zeros((1, NF))
        f[0, j] = s.fault_force_N
        out.append(em.G_many(x, f, np.ones((1, NTHETA)))[0][:, FORCE_THRUSTER[j]])
    return np.array(out)


def _frame_G(em: ErrorModel, nu: np.ndarray, e: np.ndarray, f: np.ndarray,
             theta: np.ndarray) -> np.ndarray:
    """Rot(-phi) G(x~, f, theta) with x~ = (0, 0, 0, nu) + e seen from the nominal's frame
    (phi the nominal's heading increment), for (n, .) arrays."""
    n = len(nu)
    xb = np.column_stack([np.zeros((n, 3)), nu])
    phi = em.steps(xb, f, theta)[:, 2]
    G = em.G_many(xb + e, f, theta)
    return np.einsum("nij,njk->nik", frame_rotation(phi), G)


def lipschitz_B(em: ErrorModel, model: VesselModel, s: DesignSettings, P: np.ndarray,
                K: np.ndarray, delta_bar: float, thetas: np.ndarray) -> tuple[float, dict]:
    """L_B of (6.26) (without c_B): max ||G~(x~, f_bar + K e) - G~(x~_bar, f_bar)||_P / ||e||_P
    over nominal velocities and forces in the region, errors with ||e||_P <= delta_bar and
    the theta vertices; sampled, then the 5 best samples refined by Nelder-Mead."""
    rng = np.random.default_rng(s.seed + 11)
    n = s.lipschitz_samples
    Lc = np.linalg.cholesky(P)
    Linv_T = np.linalg.inv(Lc).T

    def ratio(nu, fb, z, th):
        e = z @ Linv_T.T                     # ||e||_P = ||z||
        Gk = _frame_G(em, nu, e, fb + e @ K.T, th)
        G0 = _frame_G(em, nu, np.zeros_like(e), fb, th)
        num = np.linalg.norm(np.einsum("ji,njk->nik", Lc, Gk - G0), ord=2, axis=(1, 2))
        return num / np.linalg.norm(z, axis=1)

    nu = _velocity_samples(s, n, rng)
    fb = _force_samples(model, s, n, rng)
    z = rng.normal(size=(n, NX))
    z *= (delta_bar * rng.uniform(0.01, 1.0, n) / np.linalg.norm(z, axis=1))[:, None]
    th = thetas[rng.integers(0, len(thetas), n)]
    r = ratio(nu, fb, z, th)
    best = float(r.max())
    for i in np.argsort(r)[-5:]:
        def neg(v, i=i):
            zz = v[None, :]
            nz = np.linalg.norm(zz)
            if nz > delta_bar:
                zz = zz * delta_bar / nz
            return -float(ratio(nu[i:i + 1], fb[i:i + 1], zz, th[i:i + 1])[0])
        res = minimize(neg, z[i], method="Nelder-Mead",
                       options={"maxiter": 400, "xatol": 1e-6, "fatol": 1e-9})
        best = max(best, -float(res.fun))
    return best, {"sampled": float(r.max()), "refined": best, "samples": n}


def _G_max(em: ErrorModel, model: VesselModel, s: DesignSettings, P: np.ndarray,
           thetas: np.ndarray, n: int = 4000) -> float:
    rng = np.random.default_rng(s.seed + 13)
    nu = _velocity_samples(s, n, rng)
    fb = _force_samples(model, s, n, rng)
    th = thetas[rng.integers(0, len(thetas), n)]
    G = _frame_G(em, nu, np.zeros((n, NX)), fb, th)
    Lc = np.linalg.cholesky(P)
    return float(np.linalg.norm(np.einsum("ji,njk->nik", Lc, G), ord=2, axis=(1, 2)).max())


def input_gains(em: ErrorModel, model: VesselModel, s: DesignSettings, P: np.ndarray,
                n: int = 4000, safety: float = 1.1) -> tuple[np.ndarray, float]:
    """c_i with ||G~_i(x, f, theta)||_P <= c_i ||f_(i)||_2 over the region (returned with
    ``safety`` applied, and the sampled maximum's ratio to the sampled median).

    Column i of dF/dtheta is linear in thruster i's own force components f_(i): theta_i
    scales them in the body force, and every RK4 stage's derivative in theta_i is a
    matrix times f_(i). So the parametric part of the mixed uncertainty (6.23) is bounded
    by a convex function of the forces alone, sum_i eta_i c_i ||f_(i)||, independent of
    the state; c_i is the largest ratio over sampled velocities, forces and theta in
    [0, 1]^3 (vertices of the fault set included), times ``safety``."""
    rng = np.random.default_rng(s.seed + 17)
    nu = _velocity_samples(s, n, rng)
    fb = _force_samples(model, s, n, rng)
    th = rng.uniform(0, 1, (n, NTHETA))
    th[: n // 4] = np.asarray(s.theta_vertices)[rng.integers(0, len(s.theta_vertices), n // 4)]
    G = _frame_G(em, nu, np.zeros((n, NX)), fb, th)
    Lc = np.linalg.cholesky(P)
    cols = np.linalg.norm(np.einsum("ji,njk->nik", Lc, G), axis=1)        # (n, 3)
    idx = np.asarray(FORCE_THRUSTER)
    fi = np.column_stack([np.linalg.norm(fb[:, idx == i], axis=1) for i in range(NTHETA)])
    ratio = cols / np.maximum(fi, 1e-9)
    ratio[fi < 1e-3] = 0.0
    c = ratio.max(axis=0)
    return safety * c, float((c / np.median(ratio, axis=0)).max())


# -- the design -------------------------------------------------------------------------

def design_tube(model: VesselModel, s: DesignSettings | None = None,
                progress: bool = False) -> TubeDesign:
    """Algorithm 6 (module docstring). Raises RuntimeError if no rho < 1 is feasible."""
    s = s or DesignSettings()
    em = error_model(model, s.dt_s, s.substeps)
    thetas = np.array(s.theta_vertices, dtype=float)
    g = grid(model, s, s.grid_points, s.seed)
    A, B = jacobian_samples(em, g, thetas)
    L_s, l_s, names = operating_polytope(model, s)
    # Z's rows act on (x, f) with l_s on the right; (6.8d) needs L_j [X; Y] for the error
    # (the constant part is the nominal's), and the weights c_j = 1 (rows scaled to range 1)
    mism, curv_box = model_mismatch(model, em, s)
    d_box = np.asarray(s.disturbance, float) + mism
    dv = np.array(list(itertools.product(*[(-b, b) for b in np.maximum(d_box, 1e-9)])))
    fv = fault_vertices(em, s)
    noise = np.asarray(s.noise, float)
    if len(fv):
        dv = np.vstack([dv, fv, -fv])
    p = model.params
    idle = tuple(j for j in range(NF) if FORCE_THRUSTER[j] == s.idle_thruster)
    data = SdpData(A=A, B=B, L_s=L_s, c_s=np.ones(len(l_s)), C=np.eye(NX)[:2], c_o=s.c_o,
                   c_psi=s.c_psi, d_vertices=dv, x_scale=np.maximum(d_box, 1e-6),
                   u_scale=np.array([p.tau_lr_max_N] * 4 + [p.tau_b_max_N]),
                   idle_inputs=idle)
    sdp = TubeSdp(data)
    bar = tqdm(total=8 + len(s.rho_candidates), desc="tube SDP", unit="solve",
               disable=not progress)
    lo, hi, sol_hi = 0.3, 0.999, None
    if (sol_hi := sdp.solve(hi)) is None:
        bar.close()
        raise RuntimeError(f"SDP (6.8) infeasible for every rho < 1 ({len(A)} samples)")
    bar.update()
    for _ in range(7):
        mid = 0.5 * (lo + hi)
        sol = sdp.solve(mid)
        bar.update()
        if sol is None:
            lo = mid
        else:
            hi, sol_hi = mid, sol
    rho_min = hi
    candidates: list[tuple[float, SdpSolution]] = [(rho_min, sol_hi)]
    for rho in s.rho_candidates:
        if rho > rho_min:
            sol = sdp.solve(rho)
            if sol is not None:
                candidates.append((rho, sol))
        bar.update()
    bar.close()

    def score(sol: SdpSolution) -> tuple[float, float, np.ndarray, np.ndarray]:
        P = sol.P
        d_bar = rotated_box_norm(P, d_box)
        eps = _row_eps(L_s, sol.X, sol.K)
        delta_N = tube_end(sol.rho, s.horizon, d_bar, rotated_box_norm(P, noise),
                           _P_norms(P, fv).max(initial=0.0))
        return float(eps.max() * delta_N), d_bar, eps, P

    scored = [(score(sol), rho, sol) for rho, sol in candidates]
    (merit, d_bar, eps, P), rho, sol = min(scored, key=lambda t: t[0][0])
    # cutting planes: check the contraction on fresh samples; add the worst violators to
    # the grid and solve again at this rho (the next larger candidate if it turns infeasible)
    rounds = []
    vg = grid(model, s, s.validation_points, s.seed + 101)
    VA, VB = jacobian_samples(em, vg, thetas)
    for _ in range(s.cutting_rounds):
        cf = contraction_factors(sol.P, sol.K, VA, VB)
        rounds.append({"rho": rho, "samples": int(len(A)), "validation": float(cf.max())})
        if cf.max() <= rho * (1 + 1e-3):
            break
        worst = np.argsort(cf)[-s.cutting_points:]
        A, B = np.concatenate([A, VA[worst]]), np.concatenate([B, VB[worst]])
        sdp = TubeSdp(dataclasses.replace(data, A=A, B=B))
        new_sol = None
        for r in [rho] + [c for c in s.rho_candidates if c > rho]:
            new_sol = sdp.solve(r)
            if new_sol is not None:
                rho = r
                break
        if new_sol is None:
            raise RuntimeError("SDP (6.8) infeasible after adding the validation violators")
        sol = new_sol
        (merit, d_bar, eps, P) = score(sol)
    data = dataclasses.replace(data, A=A, B=B)
    K = sol.K
    X = sol.X
    eps_o = float(np.sqrt(np.linalg.eigvalsh(X[:2, :2]).max()))
    eps_psi = float(np.sqrt(X[2, 2]))
    delta_bar = s.psi_rel_max / eps_psi
    nb = rotated_box_norm(P, np.asarray(s.noise, float))
    gc = float(contraction_factors(P, K, A, B).max())
    gv = float(contraction_factors(P, K, VA, VB).max())
    L_B, linfo = lipschitz_B(em, model, s, P, K, delta_bar, thetas)
    c_B = float(np.sqrt(NTHETA))
    c_G, c_G_spread = input_gains(em, model, s, P)
    lmin = float(lmi_min_eigenvalues(sol, A, B, data.x_scale).min())
    info = {"samples": int(len(A)), "grid_points": int(len(g)), "solver": sol.solver,
            "status": sol.status, "candidates": [
                {"rho": r, "merit": sc[0], "d_bar": sc[1]} for sc, r, _ in scored],
            "lipschitz": linfo, "cutting_planes": rounds, "model_mismatch": mism.tolist(),
            "curvature_box": curv_box.tolist(), "c_G_max_over_median": c_G_spread,
            }
    return TubeDesign(settings=s, rho=float(rho), rho_min=float(rho_min), P=P, K=K, L_s=L_s,
                      l_s=l_s, row_names=names, eps_s=eps, eps_o=eps_o, eps_psi=eps_psi,
                      d_box=d_box, d_bar=float(d_bar),
                      curv_bar=float(rotated_box_norm(P, curv_box)),
                      n_bar=float(nb),
                      c_B=c_B, eta_0=0.5,
                      L_B=float(c_B * L_B), L_B_rho=0.0,
                      G_max=_G_max(em, model, s, P, thetas), c_G=c_G,
                      delta_bar=float(delta_bar),
                      grid_contraction=gc, validation_contraction=gv, lmi_min_eig=lmin,
                      merit=float(merit), info=info)


def tube_end(rho: float, N: int, d_bar: float, n_bar: float, w_first: float = 0.0) -> float:
    """delta_N of (6.7d) with w = d_bar at every step, delta_0 = n_bar and w_first more in
    the first step (the shared first input's exposure to a fault, when P is shaped for one):
    n_bar rho^N + w_first rho^(N-1) + d_bar (1 - rho^N) / (1 - rho)."""
    return float(n_bar * rho ** N + w_first * rho ** (N - 1)
                 + d_bar * (1 - rho ** N) / (1 - rho))


def _P_norms(P: np.ndarray, V: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ni,ij,nj->n", V, P, V)) if len(V) else np.zeros(0)


def _row_eps(L_s: np.ndarray, X: np.ndarray, K: np.ndarray) -> np.ndarray:
    """eps_j = max_{||e||_P <= 1} L_j [e; K e] = sqrt(L_j [I; K] X [I; K]' L_j')."""
    IK = np.vstack([np.eye(NX), K])
    M = L_s @ IK
    return np.sqrt(np.einsum("ji,ik,jk->j", M, X, M))


def design_path(model: VesselModel, s: DesignSettings) -> Path:
    return cache_dir() / "rampc" / f"design-{s.key(model)}.json"


def fault_settings(s: DesignSettings, i: int) -> DesignSettings:
    """The design of thruster i's contingency plan: the feedback K leaves thruster i idle
    (its rows of Y are zero), certified at the healthy vertex and at thruster i's total
    loss, hence on the whole edge theta_i in [0, 1] (the LMI is affine in theta)."""
    return dataclasses.replace(s, idle_thruster=i,
                               theta_vertices=(SINGLE_FAULT_VERTICES[0],
                                               SINGLE_FAULT_VERTICES[1 + i]))


def load_designs(model: VesselModel, s: DesignSettings | None = None, force: bool = False,
                 progress: bool = False) -> dict[str, TubeDesign]:
    """The designs of all four plans of (6.7): "primary" (settings ``s``) and one per
    thruster name (:func:`fault_settings`), each cached as by :func:`load_or_design`."""
    s = s or DesignSettings()
    out = {"primary": load_or_design(model, s, force, progress)}
    for i, name in enumerate(THRUSTER_NAMES):
        out[name] = load_or_design(model, fault_settings(s, i), force, progress)
    return out


def load_or_design(model: VesselModel, s: DesignSettings | None = None, force: bool = False,
                   progress: bool = False) -> TubeDesign:
    """The cached design for these settings and this vessel, computed if missing."""
    s = s or DesignSettings()
    path = design_path(model, s)
    if path.exists() and not force:
        try:
            return TubeDesign.from_json(json.loads(path.read_text()))
        except (ValueError, KeyError, TypeError) as exc:
            log.warning("ignoring unreadable tube design %s (%s)", path, exc)
    d = design_tube(model, s, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(d.to_json(), indent=1))
    tmp.replace(path)
    return d


__all__ = ["DesignSettings", "TubeDesign", "design_tube", "load_or_design", "load_designs",
           "fault_settings", "design_path",
           "operating_polytope", "GRID_NAMES"]
