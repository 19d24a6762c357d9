"""Observer residuals and adaptive thresholds, discretized exactly (4.7)-(4.16).

Continuous design (chapter 4): x_hat' = f(x_hat) + g^H(u) + Lambda (y - x_hat)
(4.7), residual eps = y - y_hat (4.8), and |x~| <= alpha + beta with
alpha = e^{-Lambda t} |x~(0)|, beta' = -Lambda beta + xi,
xi = |f(x) - f(x_hat)| + Lambda n_bar + d_bar (4.14), threshold
eps_bar = alpha + beta + n_bar (4.15), so that |eps| <= eps_bar (4.16).

Discrete version used here, at the measurement rate dt (k counts samples). The
observer predicts with the healthy model step P and corrects with the gain
K = I - Phi, Phi = exp(-Lambda dt) (diagonal, 0 < K < 1):

    x_hat[k+1] = P(x_hat[k], u[k]) + K (y[k] - x_hat[k])                (4.7 discrete)

with P(x, u) = F(x, u, theta = 1, tau_d = 0) the model's RK4 step
(``observer_step = "rk4"``) or f(x) + G(u) 1, the theta-linear split (``"split"``).
The plant is x[k+1] = F_plant(x[k], u[k], theta, tau_d[k]) + d[k]. Write
h(x, u, tau) = P(x, u; tau) - x (the step's increment; P with the disturbance
force as an extra input). In healthy conditions the error x~ = x - x_hat obeys
exactly

    x~[k+1] = Phi x~[k] + [h(x[k], u[k], tau_d[k]) - h(x_hat[k], u[k], 0)]
              - K n[k] + d[k] + e[k]                                    (4.10-4.11 discrete)

where e[k] = F_plant - P is the model-discretization error (zero when the
observer's step is the plant's). Phi >= 0 element-wise, so taking absolute values
gives the recursion of (4.14) with nothing dropped:

    alpha[k+1] = Phi alpha[k],                 alpha[0] = |x~[0]| bound
    beta[k+1]  = Phi beta[k] + xi[k],          beta[0] = 0
    xi[k]      = sup |h(x, u[k], tau) - h(x_hat[k], u[k], 0)| + K n_bar + d_bar + e_bar
                 over x in [y[k] - n_bar, y[k] + n_bar], |tau| <= tau_bar

and |x~[k]| <= alpha[k] + beta[k] for every k, so |eps[k]| <= alpha[k] + beta[k] +
n_bar = eps_bar[k] (4.16) holds by construction whenever the noise, the
disturbance and e stay within their bounds. The supremum is enclosed with
interval arithmetic (:class:`seaway.vessel.intervals.IntervalFunction`, tight =
natural and centred forms intersected, outward rounding) over the box
x in [y - n_bar, y + n_bar] (x = y - n), with the force disturbance, when it
enters as a force, a further box input -- so |f(x) - f(x_hat)| and the
disturbance's effect are enclosed, not tuned. As dt -> 0, K -> Lambda dt and the
recursion becomes the continuous beta' = -Lambda beta + xi of (4.14).

Bounds obtained by sampling rather than intervals -- the splitting error of
``"split"`` (``VesselModel.split_error_bound``) and the difference between the
observer's and the plant's RK4 sub-steps -- enter d_bar multiplied by
``sampled_bound_safety``; they are the only non-rigorous pieces, and with
``observer_step = "rk4"`` and the plant's sub-steps they are zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from seaway.diagnosis.active.gain import Envelope, LipschitzBound, lipschitz_bound, observer_gain
from seaway.diagnosis.active.settings import ActiveFDISettings
from seaway.vessel.intervals import IntervalFunction
from seaway.vessel.model import NTAU, NTHETA, NU, NX, THRUSTER_NAMES, VesselModel

PSI = 2                        # heading index: residuals and innovations are wrapped
_FLOAT_PAD = 1e-12             # widening of float point values used against intervals


def _wrap(a: float) -> float:
    return math.remainder(a, 2 * math.pi)


def _force_effect_bound(model: VesselModel, dt_s: float, tau_bar: np.ndarray) -> np.ndarray:
    """|G_tau tau| for |tau| <= tau_bar: the split's linear share of a body force (6,)."""
    a = np.abs(model.M_inv) @ tau_bar
    return np.array([dt_s ** 2 / 2 * (a[0] + a[1])] * 2 + [dt_s ** 2 / 2 * a[2]]
                    + list(dt_s * a))


def sampled_step_error(model: VesselModel, dt_s: float, step: str, substeps: int,
                       plant_substeps: int, tau_bar: np.ndarray, envelope: Envelope,
                       n_samples: int = 20000, seed: int = 1) -> np.ndarray:
    """max |F_plant(x, u, 1, tau) - P(x, u; tau)| per state over sampled healthy points.

    ``P`` is the observer's prediction including the disturbance force the way the
    threshold accounts for it (inside the interval function for ``"rk4"``, as the linear
    share G_tau tau for ``"split"``). Samples: any heading, velocities in the envelope,
    inputs within limits, tau within +- tau_bar.
    """
    if step == "rk4" and substeps == plant_substeps:
        return np.zeros(NX)
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(b) for b in model.params.input_bounds())
    elo, ehi = envelope.box()
    xs = rng.uniform(elo, ehi, (n_samples, NX))
    us = rng.uniform(lo, hi, (n_samples, NU))
    ts = rng.uniform(-1.0, 1.0, (n_samples, NTAU)) * tau_bar
    ones = np.ones((NTHETA, n_samples))
    plant = np.asarray(model.rk4(dt_s, plant_substeps).map(n_samples)(xs.T, us.T, ones, ts.T))
    if step == "rk4":
        pred = np.asarray(model.rk4(dt_s, substeps).map(n_samples)(xs.T, us.T, ones, ts.T))
    else:
        sp = model.split(dt_s, substeps)
        lin = np.vstack([np.zeros((2, n_samples)),
                         dt_s ** 2 / 2 * (model.M_inv @ ts.T)[2:3], dt_s * model.M_inv @ ts.T])
        pred = (np.asarray(sp.f.map(n_samples)(xs.T))
                + np.asarray(sp.G.map(n_samples)(us.T)).reshape(NX, NTHETA, n_samples,
                                                               order="F").sum(axis=1) + lin)
    return np.abs(plant - pred).max(axis=1)


@dataclass(frozen=True)
class ObserverDesign:
    """Everything fixed offline: gains, bounds and how they were obtained."""

    dt_s: float
    lam: np.ndarray            # diag(Lambda), 1/s
    phi: np.ndarray            # exp(-Lambda dt)
    gain: np.ndarray           # K = 1 - phi
    noise_bound: np.ndarray    # n_bar (6,)
    state_disturbance: np.ndarray   # d_bar on the discrete state (6,), zero if a force
    force_disturbance: np.ndarray   # tau_bar (3,), zero if on the state
    model_error: np.ndarray    # e_bar: sampled discretization error * safety (6,)
    force_share: np.ndarray    # split only: |G_tau tau_d| bound (6,); rk4 boxes tau_d instead
    lipschitz: LipschitzBound
    step: str
    substeps: int

    @property
    def additive(self) -> np.ndarray:
        """The part of xi that does not depend on the data: K n_bar + d_bar + e_bar."""
        return (self.gain * self.noise_bound + self.state_disturbance + self.model_error
                + self.force_share)


class ResidualGenerator:
    """The discrete observer (4.7), residuals (4.8) and thresholds (4.14)-(4.15).

    Call :meth:`start` with the first measurement, then :meth:`step` once per sample
    with the input applied over the last period and the previous and new measurements.
    """

    def __init__(self, model: VesselModel, dt_s: float, noise_bound: np.ndarray,
                 disturbance_bound: np.ndarray, disturbance_enters: str = "state",
                 plant_substeps: int = 4, settings: ActiveFDISettings | None = None,
                 initial_error_bound: np.ndarray | None = None) -> None:
        s = settings or ActiveFDISettings()
        if dt_s <= 0:
            raise ValueError("dt_s must be positive")
        nb = np.asarray(noise_bound, dtype=float).ravel()
        db = np.asarray(disturbance_bound, dtype=float).ravel()
        if nb.shape != (NX,) or np.any(nb < 0):
            raise ValueError(f"noise bound needs {NX} non-negative entries")
        if disturbance_enters not in ("state", "force"):
            raise ValueError("disturbance_enters must be 'state' or 'force'")
        want = NX if disturbance_enters == "state" else NTAU
        if db.shape != (want,) or np.any(db < 0):
            raise ValueError(f"a disturbance entering the {disturbance_enters} needs {want} "
                             f"non-negative bounds")
        self.model, self.settings = model, s
        env = Envelope(s.envelope_surge_min_m_s, s.envelope_surge_max_m_s,
                       s.envelope_sway_max_m_s, s.envelope_yaw_rate_max_rad_s)
        lip = lipschitz_bound(model, env, s.lipschitz_splits)
        lam = observer_gain(lip, s.gain_margin)
        phi = np.exp(-lam * dt_s)
        tau_bar = db if disturbance_enters == "force" else np.zeros(NTAU)
        d_state = db if disturbance_enters == "state" else np.zeros(NX)
        err = sampled_step_error(model, dt_s, s.observer_step, s.substeps, plant_substeps,
                                 tau_bar, env)
        if s.observer_step == "split":
            err = np.maximum(err, model.split_error_bound(dt_s, s.substeps))
        self.design = ObserverDesign(
            dt_s=dt_s, lam=lam, phi=phi, gain=1.0 - phi, noise_bound=nb,
            state_disturbance=d_state, force_disturbance=tau_bar,
            model_error=s.sampled_bound_safety * err,
            force_share=(_force_effect_bound(model, dt_s, tau_bar) if s.observer_step == "split"
                         else np.zeros(NX)),
            lipschitz=lip, step=s.observer_step, substeps=s.substeps)
        self._additive = self.design.additive
        self._alpha0 = nb.copy() if initial_error_bound is None else (
            nb + np.asarray(initial_error_bound, dtype=float))
        self._build(model, dt_s, s)
        self.x_hat: np.ndarray | None = None
        self.alpha = np.zeros(NX)
        self.beta = np.zeros(NX)
        self._hyp: dict[str, list[np.ndarray]] = {}

    def _build(self, model: VesselModel, dt_s: float, s: ActiveFDISettings) -> None:
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        td = ca.SX.sym("tau_d", NTAU)
        th = ca.SX.sym("theta", NTHETA)
        if s.observer_step == "rk4":
            pred = model.rk4(dt_s, s.substeps)(x, u, th, td)
        else:
            sp = model.split(dt_s, s.substeps)
            pred = sp.f(x) + sp.G(u) @ th        # tau_d: through force_share, not here
        # h(x, u, tau, theta) = P(x, u; tau, theta) - x; the observer uses theta = 1, tau = 0
        inc = ca.Function("increment", [x, u, td, th], [pred - x])
        ones, zeros = ca.DM.ones(NTHETA), ca.DM.zeros(NTAU)
        self._predict = model.fast(ca.Function("predict", [x, u],
                                               [ca.substitute(pred, ca.vertcat(th, td),
                                                              ca.vertcat(ones, zeros))]))
        self._inc_fun = model.fast(ca.Function("increment0", [x, u], [inc(x, u, zeros, ones)]))
        self._inc = IntervalFunction(inc)
        tb = self.design.force_disturbance if s.observer_step == "rk4" else np.zeros(NTAU)
        self._tau_box = (-tb, tb)

    # -- the recursion -------------------------------------------------------
    def start(self, y0: np.ndarray, x_hat0: np.ndarray | None = None) -> None:
        """x_hat[0] = y[0] (or ``x_hat0``); alpha[0] bounds |x~[0]|; beta[0] = 0."""
        y0 = np.asarray(y0, dtype=float)
        self.x_hat = y0.copy() if x_hat0 is None else np.asarray(x_hat0, dtype=float).copy()
        a0 = self._alpha0.copy()
        if x_hat0 is not None:
            a0 = a0 + np.abs(y0 - self.x_hat)
        self.alpha, self.beta = a0, np.zeros(NX)

    def _increment_box(self, u: np.ndarray, y: np.ndarray, x_hat: np.ndarray,
                       free: str | None) -> tuple[np.ndarray, np.ndarray]:
        """Enclosure of h(x, u, tau, theta) - h(x_hat, u, 0, 1) over x in y -+ n_bar,
        |tau| <= tau_bar and theta_free in [0, 1] (others 1)."""
        nb = self.design.noise_bound
        th_lo = np.ones(NTHETA)
        if free is not None:
            th_lo[THRUSTER_NAMES.index(free)] = 0.0
        (lo, hi), = self._inc.tight((y - nb, y + nb), u, self._tau_box, (th_lo, np.ones(NTHETA)))
        h_hat = self._inc_fun(x_hat, u)
        pad = _FLOAT_PAD * (1.0 + np.abs(h_hat))
        return lo - (h_hat + pad), hi - (h_hat - pad)

    def xi(self, u: np.ndarray, y: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
        """xi[k] of the discrete (4.14): interval sup of |h(x) - h(x_hat)| + additive terms."""
        lo, hi = self._increment_box(u, y, x_hat, None)
        return np.maximum(hi, -lo) + self._additive

    def start_hypothesis(self, thruster: str, eps: np.ndarray) -> None:
        """Start an error enclosure that holds whatever ``thruster``'s effectiveness is.

        With theta_j free in [0, 1] and the others healthy, the error recursion is
        propagated as a *signed* interval, x~[k+1] in Phi [x~[k]] + [h(x) - h(x_hat)]
        + [-1, 1] (K n_bar + d_bar + e_bar), the increment enclosed over theta_j in [0, 1]
        too. It starts from the measured x~[k] in eps[k] -+ n_bar, so it needs no
        knowledge of the past. A residual outside it refutes "the fault is on
        ``thruster``" (used for the reconfigured ARRs of table 4.2). Keeping the sign
        (unlike alpha + beta of (4.14)) is what lets the yaw residual tell the two stern
        azimuths apart: their losses turn the hull opposite ways.
        """
        nb = self.design.noise_bound
        self._hyp[thruster] = [np.asarray(eps) - nb, np.asarray(eps) + nb]

    def stop_hypotheses(self) -> None:
        self._hyp.clear()

    def hypothesis_bounds(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Residual enclosure (lo, hi) under each running hypothesis: x~ -+ n_bar."""
        nb = self.design.noise_bound
        return {j: (lo - nb, hi + nb) for j, (lo, hi) in self._hyp.items()}

    def step(self, u: np.ndarray, y_prev: np.ndarray, y: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance one sample; returns (eps[k+1], eps_bar[k+1]) of (4.8), (4.15)."""
        if self.x_hat is None:
            raise RuntimeError("call start(y0) first")
        u = np.asarray(u, dtype=float)
        y_prev = np.asarray(y_prev, dtype=float)
        x_hat = self.x_hat
        innov = y_prev - x_hat
        innov[PSI] = _wrap(innov[PSI])
        xi = self.xi(u, y_prev, x_hat)
        for j, box in self._hyp.items():
            dlo, dhi = self._increment_box(u, y_prev, x_hat, j)
            box[0] = self.design.phi * box[0] + dlo - self._additive
            box[1] = self.design.phi * box[1] + dhi + self._additive
        x_next = np.asarray(self._predict(x_hat, u), dtype=float).ravel() + self.design.gain * innov
        x_next[PSI] = _wrap(x_next[PSI])
        self.x_hat = x_next
        self.alpha = self.design.phi * self.alpha
        self.beta = self.design.phi * self.beta + xi
        eps = np.asarray(y, dtype=float) - x_next
        eps[PSI] = _wrap(eps[PSI])
        return eps, self.threshold

    @property
    def state_error_bound(self) -> np.ndarray:
        """alpha + beta >= |x~| (4.14)."""
        return self.alpha + self.beta

    @property
    def threshold(self) -> np.ndarray:
        """eps_bar = alpha + beta + n_bar (4.15)."""
        return self.alpha + self.beta + self.design.noise_bound
