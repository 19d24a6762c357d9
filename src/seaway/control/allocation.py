"""Thrust allocation: desired body force (X, Y, N) -> u = (tau_l, tau_r, tau_b, alpha_l, alpha_r).

The extended thrust configuration treats each azimuth as two orthogonal force
components and the bow thruster as a lateral force, f = (Fx_l, Fy_l, Fx_r, Fy_r, F_b),
so that tau = B f is linear. B is read off the vessel model's own thrust matrix
(no second copy of the geometry). The weighted minimum-norm solution
f = W^-1 B^T (B W^-1 B^T)^-1 tau (Fossen, Handbook of Marine Craft Hydrodynamics
and Motion Control, sec. 11.2) is turned back into thrust and angle per azimuth,
flipping the thrust sign to keep the angle inside its limits, then saturated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from seaway.vessel.model import VesselModel
from seaway.vessel.params import VesselParams


def extended_thrust_matrix(model: VesselModel) -> np.ndarray:
    """B (3x5): body force per unit (Fx_l, Fy_l, Fx_r, Fy_r, F_b)."""
    T = model.thrust_matrix
    q = math.pi / 2
    fx = np.asarray(T([1.0, 1.0, 0.0, 0.0, 0.0]))
    fy = np.asarray(T([1.0, 1.0, 0.0, q, q]))
    fb = np.asarray(T([0.0, 0.0, 1.0, 0.0, 0.0]))
    return np.column_stack([fx[:, 0], fy[:, 0], fx[:, 1], fy[:, 1], fb[:, 2]])


def inputs_of_forces(f: np.ndarray, params: VesselParams,
                     alpha_prev: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """The inputs u producing the force components f = (Fx_l, Fy_l, Fx_r, Fy_r, F_b):
    thrust |F| at angle atan2(Fy, Fx), reversed (angle + pi) where the angle would leave
    [alpha_min, alpha_max]; at (near) zero force the previous angle is kept. Not saturated."""
    f = np.asarray(f, dtype=float)
    u = np.zeros(5)
    for i, (fx, fy) in enumerate(((f[0], f[1]), (f[2], f[3]))):
        mag = math.hypot(fx, fy)
        if mag < 1e-6:
            thrust, ang = 0.0, float(alpha_prev[i])
        else:
            thrust, ang = mag, math.atan2(fy, fx)
            if ang > params.alpha_max_rad or ang < params.alpha_min_rad:
                thrust, ang = -mag, math.remainder(ang + math.pi, 2 * math.pi)
        u[i], u[3 + i] = thrust, ang
    u[2] = f[4]
    return u


class ThrustAllocator:
    """Weighted pseudo-inverse allocation with saturation (see module docstring)."""

    def __init__(self, model: VesselModel, bow_weight: float = 4.0) -> None:
        self.model = model
        self.B = extended_thrust_matrix(model)
        w_inv = np.diag(1.0 / np.array([1.0, 1.0, 1.0, 1.0, bow_weight]))
        self._pinv = w_inv @ self.B.T @ np.linalg.inv(self.B @ w_inv @ self.B.T)

    def allocate(self, tau: np.ndarray, alpha_prev: tuple[float, float] = (0.0, 0.0)
                 ) -> np.ndarray:
        """Input vector u realizing the body force tau as closely as the limits allow."""
        f = self._pinv @ np.asarray(tau, dtype=float)
        u = inputs_of_forces(f, self.model.params, alpha_prev)
        return self.model.saturate(u)
