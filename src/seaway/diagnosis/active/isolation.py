"""Detection (4.17)-(4.19), decision vectors (4.23)-(4.24) and Algorithm 2.

ARRs (4.17): E_i : |eps_i| - eps_bar_i <= 0, i in {x, y, psi, u, v, r}. The first
violation time t_Di (4.18) latches D_i (4.24); t_D = min_i t_Di sets the detection
flag D (4.19).

Algorithm 2 as a state machine, one transition check per sample:

``monitor``      no ARR violated yet.
``decide``       from t_D, violations of E_u, E_v, E_r are latched into D for
                 ``decision_window_s`` (a single sample rarely shows every ARR a fault
                 excites). D is then compared with the columns of F (table 4.1): the
                 bow column (0, 1, 1) is the only one with a 0 on E_u, so D_u = 0 means
                 bow (lines 7-8). If none of E_u, E_v, E_r has fired yet (detection
                 from a position ARR), the window is extended.
``reconfigure``  otherwise the diagnoser asks the planner for alpha = alpha^0 through
                 ``Health.reconfigure`` (lines 10-11: the cost switch of (4.22) is the
                 planner's) and waits until the *applied* azimuth (from u[k-1], not the
                 request) has stayed within ``alpha_tolerance_rad`` of alpha^0 for
                 ``settle_s``.
``evaluate``     latches are restarted and the decision vector D^R is collected on the
                 samples whose applied azimuth is at alpha^0 (others are skipped, so a
                 planner that lets go for a moment pauses the window). D^R is compared
                 with the azimuth columns of F^R (table 4.2), the Hamming-nearest wins.
                 With the right azimuth pinned, F_r^R(:, r) = (1, 0, 1) and
                 F_r^R(:, l) = (1, 1, 1) differ only on E_v: the verdict is left exactly
                 when E_v fires (lines 13-16). Two refinements make that 0 and that 1
                 mean what the table says (see below): E_v^R is tested against the
                 threshold that holds for *any* effectiveness of the pinned thruster,
                 and the verdict "pinned thruster" waits, after ``isolation_window_s``,
                 until the other azimuth's own any-effectiveness enclosure has been
                 left by some residual (x, y, psi, u, v or r: the other azimuth cannot explain
                 the data either way) -- or until ``confirm_timeout_s``, after which the
                 chapter's comparison alone decides (``confirmed`` = False).
``isolated``     verdict reached; the request is withdrawn (``release_after_isolation``).
``failed``       the applied azimuth never reached alpha^0 within
                 ``reconfigure_timeout_s`` of the request: the controller ignores it. The
                 request is withdrawn; the fault stays detected, unisolated.

Why E_v^R needs its own threshold. In continuous time (4.20) the pinned azimuth
at alpha^0 has no direct effect on v, and its indirect effect (through u and r)
is absorbed by the threshold's |f(x) - f(x_hat)| term. Sampled at dt, a loss on
the pinned thruster changes u and r *within* the step and, through the
Coriolis and damping coupling, v by O(dt^2) -- measured: enough to fire E_v on a
right fault at alpha_r^0 with small noise. The threshold "whatever theta_j"
(:meth:`~seaway.diagnosis.active.observer.ResidualGenerator.start_hypothesis`)
encloses that effect rigorously, so a violation of it is proof against j.
Why the confirmation: with alpha_l near alpha_l^0 too (straight running, both
azimuths near 0), a left fault does not show in v either; without it, "E_v did
not fire" would convict the right thruster by default.

Why a window and nearest-column matching rather than D(t) = F(:, j) at one instant:
a 1 in F means a fault *can* excite the ARR (structural sensitivity); whether the
residual crosses its threshold depends on the input and the fault size. Exact
equality at an instant would misclassify a right fault whose E_r never fires as
left (Algorithm 2's ``else``). The Hamming-nearest column keeps the chapter's
logic where D matches a column and degrades gracefully where it does not.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from seaway.diagnosis.active.settings import ActiveFDISettings
from seaway.diagnosis.active.signatures import ARR_ROWS, AZIMUTH_OF, Signatures
from seaway.vessel.model import INPUT_NAMES, STATE_NAMES, THRUSTER_NAMES

ARR_INDEX = tuple(STATE_NAMES.index(r) for r in ARR_ROWS)     # u, v, r in the state


class Phase(IntEnum):
    """Algorithm 2's stage; the integer is what ``Health.flags['phase']`` reports."""

    MONITOR = 0
    DECIDE = 1
    RECONFIGURE = 2
    EVALUATE = 3
    ISOLATED = 4
    FAILED = 5


def nearest_column(D: np.ndarray, F: np.ndarray, candidates: tuple[str, ...]) -> str:
    """The thruster among ``candidates`` whose signature column is Hamming-nearest to D."""
    dist = {c: int(np.sum(np.abs(D - F[:, THRUSTER_NAMES.index(c)]))) for c in candidates}
    best = min(dist.values())
    winners = [c for c in candidates if dist[c] == best]
    if len(winners) != 1:
        raise ValueError(f"decision {D.tolist()} is equally near to {winners}")
    return winners[0]


@dataclass
class Algorithm2:
    """Detection latches and the isolation logic of Algorithm 2 (see module docstring)."""

    signatures: Signatures
    settings: ActiveFDISettings
    dt_s: float
    phase: Phase = Phase.MONITOR
    t_first: np.ndarray = field(default_factory=lambda: np.full(len(STATE_NAMES), np.inf))
    t_detect: float | None = None
    t_request: float | None = None
    t_isolated: float | None = None
    isolated_as: str | None = None
    D_pre: np.ndarray | None = None                    # D at the end of ``decide``
    D_recon: np.ndarray = field(default_factory=lambda: np.zeros(len(ARR_ROWS), dtype=int))
    _decide_until: float = np.inf
    _window: np.ndarray = field(default_factory=lambda: np.zeros(len(ARR_ROWS), dtype=int))
    refuted_other: bool = False      # the other azimuth's hypothesis violated (evaluate)
    confirmed: bool = False          # verdict backed by a refuted hypothesis
    _settled_s: float = 0.0
    _counted_s: float = 0.0

    @property
    def pinned(self) -> str:
        return self.settings.null_azimuth

    @property
    def other(self) -> str:
        return "left" if self.pinned == "right" else "right"

    @property
    def alpha0(self) -> float:
        return self.signatures.nulling_angle[self.pinned]

    @property
    def request(self) -> dict[str, float]:
        """The reconfiguration the planner is asked for now (empty: none)."""
        keep = (self.phase is Phase.ISOLATED and self.isolated_as != "bow"
                and not self.settings.release_after_isolation)
        if self.phase in (Phase.RECONFIGURE, Phase.EVALUATE) or keep:
            return {AZIMUTH_OF[self.pinned]: self.alpha0}
        return {}

    @property
    def detected(self) -> bool:
        return self.t_detect is not None

    def latched(self) -> np.ndarray:
        """D_i(t) of (4.24) for all six ARRs since the start (1 from t_Di on)."""
        return np.isfinite(self.t_first).astype(int)

    def _at_alpha0(self, u_applied: np.ndarray) -> bool:
        a = float(u_applied[INPUT_NAMES.index(AZIMUTH_OF[self.pinned])])
        return abs(a - self.alpha0) <= self.settings.alpha_tolerance_rad

    def update(self, t: float, violated: np.ndarray, u_applied: np.ndarray,
               violated_given: dict[str, np.ndarray] | None = None) -> None:
        """One sample: ``violated`` = |eps| > eps_bar per ARR (4.17); ``u_applied`` = u[k-1];
        ``violated_given[j]`` = eps outside the enclosure that holds whatever theta_j is
        (running during ``evaluate`` only)."""
        s, dt = self.settings, self.dt_s
        new = violated & ~np.isfinite(self.t_first)
        self.t_first[new] = t                                              # (4.18)
        if self.phase is Phase.MONITOR and violated.any():
            self.t_detect = t                                              # (4.19)
            self.phase = Phase.DECIDE
            self._decide_until = t + s.decision_window_s
            self._window = np.zeros(len(ARR_ROWS), dtype=int)
        if self.phase is Phase.DECIDE:
            self._window |= violated[list(ARR_INDEX)].astype(int)
            if t >= self._decide_until - 1e-9 and self._window.any():
                self.D_pre = self._window.copy()
                # F(:, l) = F(:, r), so only "bow or not" can be read off D here
                if nearest_column(self.D_pre, self.signatures.F, ("left", "bow")) == "bow":
                    self._conclude(t, "bow")
                else:
                    self.phase, self.t_request, self._settled_s = Phase.RECONFIGURE, t, 0.0
            return
        if self.phase is Phase.RECONFIGURE:
            # u_applied is the input of the period that just ended
            self._settled_s = self._settled_s + dt if self._at_alpha0(u_applied) else 0.0
            if self._settled_s >= s.settle_s - 1e-9:
                self.phase, self._counted_s = Phase.EVALUATE, 0.0
                self.D_recon = np.zeros(len(ARR_ROWS), dtype=int)
            elif t - self.t_request >= s.reconfigure_timeout_s - 1e-9:
                self.phase = Phase.FAILED
            return
        if self.phase is Phase.EVALUATE:
            if not self._at_alpha0(u_applied):
                return                                           # paused: F^R does not apply
            given = violated_given or {}
            rows = list(ARR_INDEX)
            # E_u, E_r as in (4.17); E_v^R made invariant to the pinned thruster (table 4.2:
            # its 0), so that only another thruster can make it fire
            pinned_v = given.get(self.pinned, violated)[ARR_INDEX[1]]
            now = violated[rows].astype(int)
            now[1] = int(pinned_v)
            self.D_recon |= now
            if self.other in given:
                self.refuted_other |= bool(given[self.other].any())     # any of the six
            self._counted_s += dt
            F_R = self.signatures.reconfigured[self.pinned]
            if self.D_recon[1]:
                self.confirmed = True            # the pinned thruster cannot explain E_v
                self._conclude(t, nearest_column(self.D_recon, F_R, ("left", "right")))
            elif self._counted_s >= s.isolation_window_s - 1e-9 and self.D_recon.any() and (
                    self.refuted_other or self._counted_s >= s.confirm_timeout_s - 1e-9):
                self.confirmed = self.refuted_other
                self._conclude(t, nearest_column(self.D_recon, F_R, ("left", "right")))

    def _conclude(self, t: float, thruster: str) -> None:
        self.phase, self.isolated_as, self.t_isolated = Phase.ISOLATED, thruster, t
