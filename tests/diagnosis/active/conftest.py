"""Shared closed-loop runs for the active FDI tests (each run once per session)."""

import pytest
from fdi_helpers import run, weave

from seaway.sim.faults import Fault


@pytest.fixture(scope="session")
def right_fault_run(model):
    """theta_r = 0.2 at t = 5 s on a weaving path, planner honouring the request."""
    return run(model, weave(), 12.0, [Fault("right", 0.2, 5.0)], compliant=True)
