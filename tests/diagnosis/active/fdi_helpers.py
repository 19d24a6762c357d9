"""Helpers of the active FDI tests: bounds, worst-case signals, a compliant controller, runs."""

import numpy as np

from seaway.control.los import LOSController
from seaway.diagnosis.active import ActiveDiagnoser
from seaway.paths import sinusoid_path, waypoint_path
from seaway.sim.loop import SimConfig, simulate
from seaway.sim.uncertainty import BoundedSignal
from seaway.types import ControlOutput
from seaway.vessel.model import INPUT_NAMES

NOISE = np.array([0.01, 0.01, 0.001, 0.007, 0.005, 0.012])      # ch. 5 noise bounds
FORCE = np.array([0.2, 0.2, 0.02])                               # body force bound (4.1a)
X0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])


class VertexSignal(BoundedSignal):
    """Worst case for the thresholds: every component at +bound or -bound."""

    def sample(self, rng):
        b = np.asarray(self.bound, dtype=float)
        return rng.choice([-1.0, 1.0], b.shape) * b


class Compliant:
    """The LOS baseline plus the planner's side of Algorithm 2: it sets every azimuth the
    diagnoser asks for (what the MPCC's cost switch (4.22) achieves in the real loop)."""

    def __init__(self, inner):
        self.inner = inner

    def step(self, obs):
        out = self.inner.step(obs)
        u = np.array(out.u, dtype=float)
        for name, value in obs.health.reconfigure.items():
            u[INPUT_NAMES.index(name)] = value
        return ControlOutput(u=u, log=out.log)


def straight():
    return waypoint_path([[0.0, 0.0], [200.0, 0.0]])


def weave():
    return sinusoid_path((0.0, 0.0), 0.0, 200.0, 5.0, 40.0)


def run(model, path, duration, faults=(), seed=0, noise=None, disturbance=None,
        enters="force", compliant=False, settings=None):
    noise = noise if noise is not None else BoundedSignal(NOISE)
    disturbance = disturbance if disturbance is not None else BoundedSignal(FORCE)
    cfg = SimConfig(duration_s=duration, dt_s=0.1, seed=seed, disturbance=disturbance,
                    disturbance_enters=enters, noise=noise, faults=tuple(faults),
                    stop_at_goal=False)
    diag = ActiveDiagnoser.for_run(model, cfg, settings)
    ctl = LOSController(model, path, 1.0)
    res = simulate("fdi", model, X0, path, [], Compliant(ctl) if compliant else ctl, cfg, diag)
    return res, diag

