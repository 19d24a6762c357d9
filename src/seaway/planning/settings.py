"""Settings of the chapter-3 MPCC planner (:mod:`seaway.planning.mpcc`,
:mod:`seaway.planning.problem`), kept free of NumPy and CasADi so that the scenario
schema can read their fields and defaults cheaply; those modules re-export them."""

from __future__ import annotations

from dataclasses import dataclass, field

from seaway.colregs.settings import ConstraintSettings, RoleSettings

# per-step iteration cap and pose tolerance (m, rad) of warm solves of the real-time
# backend (seaway.planning.rti, module docstring)
ITERATIONS, STEP_TOL = 4, 0.005


@dataclass(frozen=True)
class MPCCWeights:
    """Table 3.1 (the thrust weight applies to tau_l, tau_r, tau_b; azimuth to alpha_l, alpha_r)."""

    q_el: float = 1.0
    q_ec: float = 10.0
    q_u_em: float = 10.0
    # q_u,EM with heading floors on: course before speed in an emergency (Rule 8 (b),
    # (e)); table 3.1's q_u_em lets the ASV stop or go astern for a ship at any bearing
    q_u_em_floors: float = 100.0
    q_u_gw: float = 1000.0
    q_u_so: float = 1000.0
    q_v: float = 250.0
    q_thrust: float = 0.1
    q_azimuth: float = 3.0
    q_azimuth_target: float = 1.0e4   # (4.22) q_alpha0 while active isolation asks for an angle


@dataclass(frozen=True)
class ProblemSize:
    horizon: int = 41          # N
    dk_s: float = 0.25         # prediction time step
    max_ships: int = 10        # half-space slots per stage
    substeps: int = 1          # RK4 sub-steps per prediction step


@dataclass(frozen=True)
class MPCCSettings:
    size: ProblemSize = field(default_factory=ProblemSize)
    weights: MPCCWeights = field(default_factory=MPCCWeights)
    roles: RoleSettings = field(default_factory=RoleSettings)
    constraints: ConstraintSettings = field(default_factory=ConstraintSettings)
    backend: str = "ipopt"
    first_solve_iterations: int = 300
    # real-time backend: SQP iterations per step at most, and the pose step (m, rad)
    # below which one iteration is enough (planning/rti.py)
    rti_iterations: int = ITERATIONS
    rti_step_tol: float = STEP_TOL
    # chapter 4, Algorithm 2: steer an azimuth to the angle a diagnoser asks for
    # (Health.reconfigure) by switching the cost (4.22); False ignores such requests
    honour_reconfigure: bool = True
    # plan with a diagnoser's effectiveness estimate (Health.estimate) as theta; False
    # keeps the healthy model, as chapter 5 diagnoses without feeding it back
    adapt_to_estimate: bool = True
