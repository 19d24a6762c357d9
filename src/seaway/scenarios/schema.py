"""The scenario file schema (version 1), documented in docs/scenarios.md.

Units: metres, seconds, m/s; angles in degrees where the name ends in ``_deg``.
Frames: NED (x north, y east), headings clockwise from north.
"""

from __future__ import annotations

from dataclasses import fields as dataclass_fields
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, create_model, model_validator

# the settings dataclasses, from modules that need only the standard library (no NumPy,
# CasADi or SciPy), so that validating a scenario file starts quickly
from seaway.colregs.settings import ConstraintSettings, RoleSettings
from seaway.control.settings import LOSSettings
from seaway.diagnosis.active_settings import ActiveFDISettings
from seaway.diagnosis.setmembership.settings import SetMembershipSettings
from seaway.planning.rampc.settings import RAMPCWeights
from seaway.planning.settings import MPCCSettings, MPCCWeights, ProblemSize

SCHEMA_VERSION = 1

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Coord = Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]   # metres
Point = Annotated[list[Coord], Field(min_length=2, max_length=2)]


class _Strict(BaseModel):
    # strict: YAML's true is not a number and "100" is not a duration
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class Pose(_Strict):
    """A start pose: NED position and heading."""

    x: Coord = 0.0
    y: Coord = 0.0
    psi_deg: Annotated[float, Field(ge=-720, le=720, allow_inf_nan=False)] = 0.0


class EgoStart(Pose):
    speed: Annotated[float, Field(ge=-1, le=5, allow_inf_nan=False)] = 0.0  # surge u


class WaypointPathSpec(_Strict):
    type: Literal["waypoints"]
    points: Annotated[list[Point], Field(min_length=2)]
    turn_radius: Annotated[float, Field(gt=0, le=10_000, allow_inf_nan=False)] = 5.0

    @model_validator(mode="after")
    def _distinct(self) -> WaypointPathSpec:
        for a, b in zip(self.points, self.points[1:], strict=False):
            if a == b:
                raise ValueError("@points: consecutive waypoints must differ")
        return self


class SinusoidPathSpec(_Strict):
    type: Literal["sinusoid"]
    start: Point = [0.0, 0.0]
    heading_deg: Annotated[float, Field(ge=-720, le=720, allow_inf_nan=False)] = 0.0
    length: PositiveFloat
    amplitude: Coord
    wavelength: PositiveFloat


PathSpec = Annotated[WaypointPathSpec | SinusoidPathSpec, Field(discriminator="type")]


class Ego(_Strict):
    start: EgoStart
    path: PathSpec
    reference_speed: Annotated[float, Field(gt=0, le=3, allow_inf_nan=False)] = 1.0
    vessel: str = "cybership2"
    goal_radius: PositiveFloat = 2.0


class Behaviour(_Strict):
    type: Literal["constant_velocity", "non_compliant", "waypoints", "give_way"]
    waypoints: list[Point] = []
    acceptance_radius: PositiveFloat = 2.0
    turn_deg: Annotated[float, Field(gt=0, lt=90, allow_inf_nan=False)] = 35.0
    max_turn_rate_deg_s: PositiveFloat = 8.6
    action_distance: PositiveFloat = 25.0

    @model_validator(mode="after")
    def _needs_waypoints(self) -> Behaviour:
        if self.type == "waypoints" and not self.waypoints:
            raise ValueError("@waypoints: behaviour 'waypoints' needs a non-empty list")
        if self.waypoints and self.type not in ("waypoints", "give_way"):
            raise ValueError(f"@waypoints: behaviour '{self.type}' does not follow waypoints")
        return self


class Obstacle(_Strict):
    name: Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", max_length=32)]
    start: Pose
    speed: Annotated[float, Field(ge=0, le=20, allow_inf_nan=False)]
    length: PositiveFloat = 1.25
    width: PositiveFloat = 0.29
    status: Literal["power_driven", "not_under_command", "restricted_maneuverability",
                    "fishing", "sailing"] = "power_driven"
    behaviour: Behaviour = Behaviour(type="constant_velocity")


class FaultSpec(_Strict):
    thruster: Literal["left", "right", "bow"]
    effectiveness: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
    time: NonNegFloat


Bound6 = Annotated[list[NonNegFloat], Field(min_length=6, max_length=6)]
Bound3or6 = Annotated[list[NonNegFloat], Field(min_length=3, max_length=6)]


class Disturbance(_Strict):
    distribution: Literal["uniform", "truncated_gaussian"] = "uniform"
    enters: Literal["state", "force"] = "state"
    bound: Bound3or6 = [0.0] * 6

    @model_validator(mode="after")
    def _size(self) -> Disturbance:
        want = 6 if self.enters == "state" else 3
        if len(self.bound) != want:
            raise ValueError(f"@bound: a disturbance entering the {self.enters} needs {want} "
                             f"bounds, got {len(self.bound)}")
        return self


class Noise(_Strict):
    distribution: Literal["uniform", "truncated_gaussian"] = "uniform"
    bound: Bound6 = [0.0] * 6


class Environment(_Strict):
    disturbance: Disturbance = Disturbance()
    noise: Noise = Noise()
    plant_substeps: Annotated[int, Field(ge=1, le=100)] = 4


def _spec(name: str, settings: type, doc: str, types: dict[str, Any] | None = None,
          **extra: Any) -> type[BaseModel]:
    """A schema section whose fields and defaults are those of a settings dataclass
    (one definition of each parameter set); ``types`` tightens individual fields."""
    types = types or {}
    fields = {f.name: (types.get(f.name, StrictBool if f.type in (bool, "bool")
                                 else NonNegFloat), f.default)
              for f in dataclass_fields(settings)}
    return create_model(name, __base__=_Strict, __doc__=doc, **extra, **fields)


LOSPlanner = _spec(
    "LOSPlanner", LOSSettings, "The line-of-sight baseline (no collision avoidance).",
    {"lookahead_m": PositiveFloat, "heading_bandwidth_rad_s": PositiveFloat,
     "heading_damping": PositiveFloat, "surge_gain_1_s": PositiveFloat},
    type=(Literal["los"], ...))
MPCCWeightsSpec = _spec("MPCCWeightsSpec", MPCCWeights, "Table 3.1.")
RolesSpec = _spec(
    "RolesSpec", RoleSettings, "Table 3.2, decision part.",
    {"rho_enc_m": PositiveFloat, "rho_emg_m": PositiveFloat,
     "psi_h_rad": Annotated[float, Field(gt=0, lt=1.5, allow_inf_nan=False)]})
_UNIT = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
ConstraintsSpec = _spec(
    "ConstraintsSpec", ConstraintSettings,
    "Table 3.2, geometry part: margins as multiples of the other ship's size.",
    {"alpha_give_way": _UNIT, "alpha_emergency": _UNIT,
     "port_corridor_deg": NonNegFloat | None, "return_error_m": PositiveFloat | None,
     "guard_slack_deg": NonNegFloat | None, "stand_on_hold_deg": PositiveFloat | None})


class MPCCPlannerSpec(_Strict):
    """The chapter-3 COLREGs MPCC planner."""

    type: Literal["mpcc"]
    backend: Literal["ipopt", "rti"] = "ipopt"
    horizon: Annotated[int, Field(ge=2, le=200)] = ProblemSize.horizon
    dk_s: Annotated[float, Field(gt=0, le=2, allow_inf_nan=False)] = ProblemSize.dk_s
    max_ships: Annotated[int, Field(ge=1, le=50)] = ProblemSize.max_ships
    weights: MPCCWeightsSpec = MPCCWeightsSpec()          # type: ignore[valid-type]
    roles: RolesSpec = RolesSpec()                        # type: ignore[valid-type]
    constraints: ConstraintsSpec = ConstraintsSpec()      # type: ignore[valid-type]
    # chapter 4: follow a diagnoser's azimuth requests through the cost (4.22)
    honour_reconfigure: bool = True
    # plan with the diagnoser's effectiveness estimate; false keeps the healthy model
    adapt_to_estimate: bool = MPCCSettings.adapt_to_estimate
    # real-time backend: at most this many SQP iterations per step, more than one only
    # while an iteration moves the planned poses by more than rti_step_tol (m, rad)
    rti_iterations: Annotated[int, Field(ge=1, le=50)] = MPCCSettings.rti_iterations
    rti_step_tol: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = (
        MPCCSettings.rti_step_tol)


class RAMPCPlannerSpec(_Strict):
    """The chapter-6 contingency RAMPC (docs/rampc.md): chapter 3's rules and cost, a
    primary plan on the set-membership estimate and one contingency plan per thruster,
    robust to that thruster's fault, all sharing their first input. The tube design is computed from
    the scenario's disturbance and noise bounds at first use (about a minute) and cached."""

    type: Literal["rampc"]
    #: ipopt: the converged reference; rti: SQP real-time iteration on HPIPM's tree QP
    backend: Literal["ipopt", "rti"] = "ipopt"
    horizon: Annotated[int, Field(ge=2, le=200)] = ProblemSize.horizon
    dk_s: Annotated[float, Field(gt=0, le=2, allow_inf_nan=False)] = ProblemSize.dk_s
    max_ships: Annotated[int, Field(ge=1, le=50)] = ProblemSize.max_ships
    weights: MPCCWeightsSpec = MPCCWeightsSpec()          # type: ignore[valid-type]
    roles: RolesSpec = RolesSpec()                        # type: ignore[valid-type]
    constraints: ConstraintsSpec = ConstraintsSpec()      # type: ignore[valid-type]
    contingency_weight: NonNegFloat = RAMPCWeights.contingency_weight  # section 6.4: small
    # terminal cost: the contouring cost of this many seconds past the horizon (0: none)
    terminal_lookahead_s: NonNegFloat = RAMPCWeights.terminal_lookahead_s
    # the tube metric is shaped for losing this much force of one thruster component (N)
    fault_force_N: NonNegFloat = 2.0
    design_grid_points: Annotated[int, Field(ge=1, le=2000)] = 40
    # IPOPT's iteration cap per solve (deterministic); the wall-time cap is a safety net
    max_iter: Annotated[int, Field(ge=1, le=100_000)] = 300
    max_wall_time_s: PositiveFloat = 30.0
    contingency_floors: bool = False     # heading floors in the contingency plans too
    # rule half-spaces per plan, about its own prediction (off: all share the primary's)
    plan_halfspaces: bool = False


PlannerSpec = Annotated[LOSPlanner | MPCCPlannerSpec | RAMPCPlannerSpec,  # type: ignore
                        Field(discriminator="type")]


class NoDiagnosisSpec(_Strict):
    type: Literal["none"]


SMVariantName = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", max_length=32)]


class SetMembershipVariant(_Strict):
    """A further configuration run on the same measurements, for comparison figures."""

    name: SMVariantName
    phi: Annotated[int, Field(ge=0, le=2)] | None = None
    ignore_noise: bool | None = None
    enclosure: Literal["natural", "centered", "tight"] | None = None
    model_error: Literal["interval", "sampled", "none"] | None = None


class SetMembershipSpec(_Strict):
    """Chapter 5: set-membership fault detection, isolation and estimation."""

    type: Literal["set_membership"]
    phi: Annotated[int, Field(ge=0, le=2)] = SetMembershipSettings.phi
    enclosure: Literal["natural", "centered", "tight"] = SetMembershipSettings.enclosure
    ignore_noise: bool = SetMembershipSettings.ignore_noise
    model_error: Literal["interval", "sampled", "none"] = SetMembershipSettings.model_error
    substeps: Annotated[int, Field(ge=1, le=8)] = SetMembershipSettings.substeps
    window: Annotated[int, Field(ge=1, le=100_000)] = SetMembershipSettings.window
    lambda_max: NonNegFloat = SetMembershipSettings.lambda_max
    alpha: NonNegFloat = SetMembershipSettings.alpha
    whiten: bool = SetMembershipSettings.whiten
    regularize_to: Literal["centroid", "previous"] = SetMembershipSettings.regularize_to
    disturbance_bound: Bound6 | None = None       # default: environment.disturbance.bound
    noise_bound: Bound6 | None = None             # default: environment.noise.bound
    compare: list[SetMembershipVariant] = []

    @model_validator(mode="after")
    def _unique(self) -> SetMembershipSpec:
        names = [v.name for v in self.compare]
        if "main" in names or len(set(names)) != len(names):
            raise ValueError("@compare: variant names must be unique and not 'main'")
        return self


ActiveDiagnosisSpec = _spec(
    "ActiveDiagnosisSpec", ActiveFDISettings,
    "Chapter 4: active fault detection and isolation (observer residuals, adaptive "
    "thresholds, isolation by steering an azimuth to its nulling angle). The noise and "
    "disturbance bounds are the environment's.",
    {"gain_margin": Annotated[float, Field(gt=1.0, allow_inf_nan=False)],
     "observer_step": Literal["rk4", "split"],
     "substeps": Annotated[int, Field(ge=1, le=8)],
     "sampled_bound_safety": Annotated[float, Field(ge=1.0, allow_inf_nan=False)],
     "envelope_surge_min_m_s": Annotated[float, Field(allow_inf_nan=False)],
     "lipschitz_splits": Annotated[int, Field(ge=1, le=16)],
     "null_azimuth": Literal["left", "right"],
     "decision_window_s": PositiveFloat, "alpha_tolerance_rad": PositiveFloat,
     "settle_s": PositiveFloat, "isolation_window_s": PositiveFloat,
     "confirm_timeout_s": PositiveFloat, "reconfigure_timeout_s": PositiveFloat,
     "envelope_surge_max_m_s": PositiveFloat, "envelope_sway_max_m_s": PositiveFloat,
     "envelope_yaw_rate_max_rad_s": PositiveFloat},
    type=(Literal["active"], ...))

DiagnosisSpec = Annotated[NoDiagnosisSpec | SetMembershipSpec | ActiveDiagnosisSpec,
                          Field(discriminator="type")]


class Scenario(_Strict):
    """A whole scenario file."""

    schema_version: Literal[1] = 1
    name: Annotated[str, Field(min_length=1, max_length=80, pattern=r"^[^\x00-\x1f]+$")]
    description: str = ""
    duration: PositiveFloat
    dt: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]
    seed: Annotated[int, Field(ge=0, lt=2**63)]
    stop_at_goal: bool = True
    ego: Ego
    obstacles: list[Obstacle]
    faults: list[FaultSpec]
    environment: Environment
    planner: PlannerSpec
    diagnosis: DiagnosisSpec

    @model_validator(mode="after")
    def _checks(self) -> Scenario:
        names = [o.name for o in self.obstacles]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"@obstacles: names must be unique, repeated: {', '.join(dup)}")
        if self.duration < self.dt:
            raise ValueError("@duration: must be at least one control period dt")
        if self.duration / self.dt > 1_000_000:
            raise ValueError("@duration: duration / dt exceeds one million steps")
        if self.planner.type == "rampc":
            if self.environment.disturbance.enters != "state":
                raise ValueError("@environment.disturbance.enters: the rampc planner's tube "
                                 "needs the disturbance on the state ('state')")
            if abs(self.planner.dk_s - self.dt) > 1e-12:
                raise ValueError("@planner.dk_s: the rampc planner needs dk_s = dt (its tube "
                                 "is designed for one sampling period)")
        return self
