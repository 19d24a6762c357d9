import pytest

from seaway.planning.rampc import design as tube

#: the tests' coarse design (the shipped one has 40 grid points and 2000 checks): a
#: fiftieth of the chapter-5 bounds and P shaped for losing 2 N of one force component,
#: small enough for the online problem at a short horizon
SMALL_QUIET = tube.DesignSettings(
    grid_points=6, validation_points=300, lipschitz_samples=300,
    rho_candidates=(0.97, 0.99, 0.995), cutting_rounds=3, fault_force_N=2.0,
    disturbance=tuple(0.02 * d for d in tube.CH5_DISTURBANCE),
    noise=tuple(0.02 * d for d in tube.CH5_NOISE))


@pytest.fixture(scope="session")
def quiet_design(model):
    return tube.design_tube(model, SMALL_QUIET)


@pytest.fixture(scope="session")
def design(quiet_design):
    """The primary design the design tests check (each design takes half a minute, so
    the tests share one)."""
    return quiet_design


@pytest.fixture(scope="session")
def quiet_designs(model, quiet_design):
    """The four plans' designs of (6.7) at SMALL_QUIET (the fault plans' K idle one thruster)."""
    out = {"primary": quiet_design}
    for i, name in enumerate(("left", "right", "bow")):
        out[name] = tube.design_tube(model, tube.fault_settings(SMALL_QUIET, i))
    return out
