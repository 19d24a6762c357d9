"""Guarantees on the vessel model: for any input, state, theta, and any disturbance and
noise inside their bounds, the true theta lies in Delta_t and in Theta_t (hypothesis)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seaway.diagnosis.setmembership.decision import SetMembershipFDI
from seaway.diagnosis.setmembership.diagnoser import SetMembershipDiagnoser
from seaway.diagnosis.setmembership.estimate import EstimateSettings
from seaway.vessel.intervals import restore_rounding

D_BAR = np.array([0.02, 0.03, 0.003, 0.02, 0.03, 0.01])
N_BAR = np.array([0.01, 0.01, 0.001, 0.007, 0.005, 0.012])
DT = 0.1


@pytest.fixture(scope="module")
def diag(model):
    return SetMembershipDiagnoser(model, DT, D_BAR, N_BAR, plant_substeps=4,
                                  compare={"baseline": {"ignore_noise": True}})


@pytest.fixture(scope="module")
def plant(model):
    return model.step_function(DT, 4)


def unit(n):
    return st.lists(st.floats(-1, 1), min_size=n, max_size=n).map(np.array)


def states():
    return st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-3.1, 3.1),
                     st.floats(-0.2, 1.3), st.floats(-0.3, 0.3),
                     st.floats(-0.6, 0.6)).map(np.array)


def inputs(model):
    lo, hi = model.input_lower, model.input_upper
    return st.lists(st.floats(0, 1), min_size=5, max_size=5).map(
        lambda s: lo + np.array(s) * (hi - lo))


@pytest.fixture
def codac_reference():
    """codac's IntervalFunction; codac leaves the rounding mode upward, restored after."""
    from seaway.vessel.intervals import IntervalFunction

    yield IntervalFunction
    restore_rounding()


def test_importing_the_diagnoser_leaves_rounding_alone():
    import ctypes

    assert ctypes.CDLL("libm.so.6").fegetround() == 0      # FE_TONEAREST
    assert repr(float("0.29")) == "0.29"


def test_compiled_enclosures_agree_with_codac(diag, codac_reference):
    slabs = diag.main.slabs
    ref = codac_reference(slabs.interval.fun)
    rng = np.random.default_rng(0)
    for _ in range(5):
        y = np.array([3, -2, rng.uniform(-3, 3), rng.uniform(0, 1.2), rng.uniform(-.2, .2),
                      rng.uniform(-.5, .5)])
        box = (y - N_BAR, y + N_BAR)
        for kind in ("natural", "centered"):
            (lo, hi), = getattr(slabs.interval, kind)(box)
            (rlo, rhi), = getattr(ref, kind)(box)
            assert np.allclose(lo, rlo, atol=1e-12) and np.allclose(hi, rhi, atol=1e-12)
            assert np.all(lo <= rlo + 1e-15) or np.allclose(lo, rlo, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(x=states(), u=st.data(), theta=unit(3), d=unit(6), n0=unit(6), n1=unit(6))
def test_true_theta_is_in_every_slab(diag, plant, model, x, u, theta, d, n0, n1):
    uu = u.draw(inputs(model))
    th = 0.5 * (theta + 1.0)                                  # in [0, 1]^3
    x1 = plant(x, uu, th, np.zeros(3)) + d * D_BAR
    y0, y1 = x + n0 * N_BAR, x1 + n1 * N_BAR
    for eng in diag.engines[:1]:
        slab = eng.slabs.ups(uu, y0, y1)
        assert slab.contains(th, 1e-12), (slab.lower, slab.upper, slab.G @ th)
        # the remainder enclosed over any theta box B that holds theta (the FPS box)
        box = (np.clip(th - 0.1 * (1 + d[:3]), 0, 1), np.clip(th + 0.1 * (1 + n0[:3]), 0, 1))
        slab_b = eng.slabs.ups(uu, y0, y1, box)
        assert slab_b.contains(th, 1e-12), (slab_b.lower, slab_b.upper, slab_b.G @ th)
        # the observation xi of (5.22) matches G theta up to the uncertainty
        xi = eng.slabs.innovation(y0, y1, uu, box)
        half = 0.5 * (slab_b.upper - slab_b.lower)
        assert np.all(np.abs(xi - slab_b.G @ th) <= 2 * half + 1e-9)
    # the enclosures used are the intersection of the natural and centred forms
    (lo, hi) = diag.main.slabs.f_box(y0)
    fx = model.fast(diag.main.slabs.interval.fun)(x)
    assert np.all(lo <= fx + 1e-12) and np.all(fx <= hi + 1e-12)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), phi=st.sampled_from([0, 1]))
def test_true_theta_stays_in_the_feasible_set(diag, plant, model, seed, phi):
    rng = np.random.default_rng(seed)
    th = rng.uniform(0, 1, 3)
    fdi = SetMembershipFDI(3, phi, EstimateSettings(window=50), np.ones(6))
    x = np.array([0, 0, 0, 0.8, 0, 0])
    lo, hi = model.input_lower, model.input_upper
    y_prev = x + rng.uniform(-1, 1, 6) * N_BAR
    u = lo + rng.uniform(0, 1, 5) * (hi - lo)
    for k in range(40):
        if k % 5 == 0:                       # piecewise-constant random inputs
            u = lo + rng.uniform(0, 1, 5) * (hi - lo)
            u[:2] = np.abs(u[:2])
        x = plant(x, u, th, np.zeros(3)) + rng.uniform(-1, 1, 6) * D_BAR
        y = x + rng.uniform(-1, 1, 6) * N_BAR
        slab = diag.main.slabs.ups(u, y_prev, y)
        rec = fdi.step(k * DT, slab, diag.main.slabs.innovation(y_prev, y), truth=th)
        assert not rec.empty
        assert rec.truth_in_fps and rec.truth_in_ups
        assert fdi.outer.contains(th, 1e-9)
        y_prev = y
