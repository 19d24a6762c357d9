"""Frozen values that cross between seaway's parts, and the protocols they plug into.

Frames and units: NED earth frame (x north, y east, metres), headings clockwise
from north (radians), body velocities (u forward, v starboard, r clockwise).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np


class Rule18Status(StrEnum):
    """Status of another vessel in the sense of COLREGs Rule 18 (a)."""

    POWER_DRIVEN = "power_driven"
    NOT_UNDER_COMMAND = "not_under_command"
    RESTRICTED_MANEUVERABILITY = "restricted_maneuverability"
    FISHING = "fishing"
    SAILING = "sailing"

    @property
    def forces_give_way(self) -> bool:
        """Rule 18 (a): a power-driven vessel keeps out of the way of all the others."""
        return self is not Rule18Status.POWER_DRIVEN


class Role(StrEnum):
    """The ASV's traffic role towards one other ship (section 3.5)."""

    STAND_ON = "SO"
    GIVE_WAY = "GW"
    EMERGENCY = "EM"


@dataclass(frozen=True)
class ObstacleState:
    """What the ASV perceives of one other ship at one instant."""

    name: str
    x: float
    y: float
    psi: float
    speed: float
    length: float
    width: float
    status: Rule18Status = Rule18Status.POWER_DRIVEN

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def velocity(self) -> np.ndarray:
        """NED velocity; other ships are taken to move along their heading."""
        return self.speed * np.array([math.cos(self.psi), math.sin(self.psi)])

    @property
    def radius(self) -> float:
        """Circular footprint radius rho^i = sqrt((l/2)^2 + (w/2)^2) (section 3.5)."""
        return math.hypot(self.length / 2, self.width / 2)


@dataclass(frozen=True)
class Health:
    """A diagnoser's report for one step (chapters 4-5). All fields optional."""

    detected: bool = False
    isolated_as: str | None = None          # "left", "right" or "bow"
    estimate: tuple[float, float, float] | None = None
    flags: Mapping[str, float] = field(default_factory=dict)
    # Active isolation (chapter 4, Algorithm 2): azimuth angles the planner is asked to
    # steer to through its cost (4.22), e.g. {"alpha_r": alpha_r0}; empty = no request
    reconfigure: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Observation:
    """The controller's input at time t: measured ego state y = x + n, other ships,
    the input applied during the previous period, and the diagnoser's report."""

    t: float
    y: np.ndarray
    obstacles: tuple[ObstacleState, ...]
    last_input: np.ndarray
    health: Health = field(default_factory=Health)


@dataclass(frozen=True)
class ControlOutput:
    """A controller's command and what it wants logged.

    ``u`` is (tau_l, tau_r, tau_b, alpha_l, alpha_r); the simulator saturates it.
    ``roles`` maps obstacle names to the role the controller assigned (may be empty).
    ``log`` holds scalar diagnostics, written as extra trajectory columns.
    ``extras`` holds anything else worth keeping per step (the predicted plan and the
    half-spaces, for animations); it is kept in the run result, not in the CSV.
    """

    u: np.ndarray
    roles: Mapping[str, Role] = field(default_factory=dict)
    log: Mapping[str, float] = field(default_factory=dict)
    status: str = "ok"
    extras: Mapping[str, Any] = field(default_factory=dict)   # e.g. the plan, for pictures


@runtime_checkable
class Controller(Protocol):
    """Anything that maps an observation to a command."""

    def step(self, obs: Observation) -> ControlOutput: ...


@runtime_checkable
class Diagnoser(Protocol):
    """Fault diagnosis: consumes (u_{t-1}, y_{t-1}, y_t), reports a Health."""

    def update(self, t: float, u_prev: np.ndarray, y_prev: np.ndarray,
               y: np.ndarray) -> Health: ...


class NoDiagnosis:
    """The diagnoser used when a scenario names none: reports nothing, ever."""

    def update(self, t: float, u_prev: np.ndarray, y_prev: np.ndarray,
               y: np.ndarray) -> Health:
        return Health()
