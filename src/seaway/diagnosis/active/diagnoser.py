"""The active FDI diagnoser of chapter 4: observer residuals, adaptive thresholds,
ARRs and Algorithm 2, behind the :class:`seaway.types.Diagnoser` protocol.

Per sample k (the simulator calls ``update(t_k, u_{k-1}, y_{k-1}, y_k)``):

1. the observer of (4.7) advances from k-1 to k on the applied u_{k-1} and corrects
   with y_{k-1}; eps_k = y_k - x_hat_k (4.8);
2. the threshold eps_bar_k (4.14)-(4.15) follows from the interval bound of the
   increment over y_{k-1} +- n_bar (see :mod:`~seaway.diagnosis.active.observer`);
3. the ARRs (4.17) give the violations, the latches t_Di, D_i (4.18), (4.24) and the
   detection flag (4.19);
4. Algorithm 2 (:mod:`~seaway.diagnosis.active.isolation`) turns them into a fault ID
   and, while isolating, the request ``Health.reconfigure = {"alpha_r": alpha_r^0}``
   that the planner must honour through its cost (4.22).

``Health.flags`` carries, per ARR i in (x, y, psi, u, v, r): ``eps_i`` = |eps_i|,
``epsbar_i``, ``D_i`` (latched decision (4.24)); and ``phase`` (Algorithm 2's stage, see
:class:`~seaway.diagnosis.active.isolation.Phase`), ``alpha_request`` (nan if none),
``alpha_applied`` (the pinned azimuth's applied angle). The simulator does not keep
flags in the run result today, so the diagnoser also keeps its own per-sample record
(:attr:`ActiveDiagnoser.history`), which the figures of
:mod:`seaway.viz.active_fdi` read.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np

from seaway.diagnosis.active.isolation import Algorithm2, Phase
from seaway.diagnosis.active.observer import ResidualGenerator
from seaway.diagnosis.active.settings import ActiveFDISettings
from seaway.diagnosis.active.signatures import AZIMUTH_OF, Signatures, signatures
from seaway.types import Health
from seaway.vessel.model import INPUT_NAMES, STATE_NAMES, VesselModel

log = logging.getLogger(__name__)


class ActiveDiagnoser:
    """Chapter 4's active fault detection and isolation (see module docstring).

    ``noise_bound`` (6) and ``disturbance_bound`` (6 on the state or 3 as a body force,
    per ``disturbance_enters``) are the bounds the thresholds assume -- normally the
    scenario's environment. ``plant_substeps`` is the simulator's RK4 sub-stepping, so
    that a different observer step can be accounted for.
    """

    def __init__(self, model: VesselModel, dt_s: float, noise_bound: np.ndarray,
                 disturbance_bound: np.ndarray, disturbance_enters: str = "state",
                 plant_substeps: int = 4, settings: ActiveFDISettings | None = None) -> None:
        self.settings = settings or ActiveFDISettings()
        self.model = model
        self.dt_s = dt_s
        self.residuals = ResidualGenerator(model, dt_s, noise_bound, disturbance_bound,
                                           disturbance_enters, plant_substeps, self.settings)
        self.signatures: Signatures = signatures(model)
        self.logic = Algorithm2(self.signatures, self.settings, dt_s)
        self._alpha_index = INPUT_NAMES.index(AZIMUTH_OF[self.settings.null_azimuth])
        self._hist: dict[str, list[Any]] = {k: [] for k in (
            "t", "eps", "epsbar", "x_hat", "violated", "phase", "alpha_request", "ms")}
        self._warned = False

    @classmethod
    def for_run(cls, model: VesselModel, config: Any,
                settings: ActiveFDISettings | None = None) -> ActiveDiagnoser:
        """Built from a :class:`seaway.sim.loop.SimConfig`: the run's own bounds and dt."""
        return cls(model, config.dt_s, np.asarray(config.noise.bound),
                   np.asarray(config.disturbance.bound), config.disturbance_enters,
                   config.plant_substeps, settings)

    # -- the protocol --------------------------------------------------------
    def update(self, t: float, u_prev: np.ndarray, y_prev: np.ndarray,
               y: np.ndarray) -> Health:
        t0 = time.perf_counter()
        if self.residuals.x_hat is None:
            self.residuals.start(y_prev)
        eps, epsbar = self.residuals.step(u_prev, y_prev, y)
        violated = np.abs(eps) > epsbar                                  # (4.17)
        given = {j: (eps < lo) | (eps > hi)
                 for j, (lo, hi) in self.residuals.hypothesis_bounds().items()}
        before = self.logic.phase
        self.logic.update(t, violated, np.asarray(u_prev, dtype=float), given)
        if self.logic.phase is Phase.EVALUATE and before is not Phase.EVALUATE:
            for j in ("left", "right"):
                self.residuals.start_hypothesis(j, eps)
        elif self.logic.phase is not Phase.EVALUATE and before is Phase.EVALUATE:
            self.residuals.stop_hypotheses()
        if self.logic.phase is Phase.FAILED and not self._warned:
            log.warning("active FDI: the applied %s did not reach alpha^0 = %.4f rad within "
                        "%.1f s of the request; the controller ignores it, isolation given up",
                        AZIMUTH_OF[self.settings.null_azimuth], self.logic.alpha0,
                        self.settings.reconfigure_timeout_s)
            self._warned = True
        request = self.logic.request
        flags: dict[str, float] = {}
        latched = self.logic.latched()
        for i, name in enumerate(STATE_NAMES):
            flags[f"eps_{name}"] = float(abs(eps[i]))
            flags[f"epsbar_{name}"] = float(epsbar[i])
            flags[f"D_{name}"] = float(latched[i])
        flags["phase"] = float(int(self.logic.phase))
        key = AZIMUTH_OF[self.settings.null_azimuth]
        flags["alpha_request"] = float(request.get(key, math.nan))
        flags["alpha_applied"] = float(u_prev[self._alpha_index])
        ms = (time.perf_counter() - t0) * 1e3
        h = self._hist
        h["t"].append(t)
        h["eps"].append(eps.copy())
        h["epsbar"].append(epsbar.copy())
        h["x_hat"].append(self.residuals.x_hat.copy())
        h["violated"].append(violated.copy())
        h["phase"].append(int(self.logic.phase))
        h["alpha_request"].append(flags["alpha_request"])
        h["ms"].append(ms)
        return Health(detected=self.logic.detected, isolated_as=self.logic.isolated_as,
                      flags=flags, reconfigure=request)

    # -- records -------------------------------------------------------------
    @property
    def history(self) -> dict[str, np.ndarray]:
        """Per-sample record (rows = calls of ``update``, i.e. t_1, t_2, ...):
        ``t``, ``eps`` (signed, n x 6), ``epsbar`` (n x 6), ``x_hat`` (n x 6),
        ``violated`` (n x 6 bool), ``phase``, ``alpha_request`` (nan if none), ``ms``
        (wall time of the update)."""
        return {k: np.asarray(v) for k, v in self._hist.items()}

    @property
    def events(self) -> dict[str, Any]:
        """t_D (4.19), t_Di per ARR (4.18), request and isolation times, verdict."""
        lg = self.logic
        return {
            "detected_at": lg.t_detect,
            "first_violation": {n: (float(v) if np.isfinite(v) else None)
                                for n, v in zip(STATE_NAMES, lg.t_first, strict=True)},
            "decision_before": None if lg.D_pre is None else lg.D_pre.tolist(),
            "reconfigure_requested_at": lg.t_request,
            "decision_reconfigured": lg.D_recon.tolist(),
            "isolated_as": lg.isolated_as,
            "isolated_at": lg.t_isolated,
            "confirmed": lg.confirmed,
            "phase": lg.phase.name.lower(),
        }
