"""Interval inclusion functions replayed from the CasADi model (seaway.vessel.intervals)."""

import itertools

import casadi as ca
import numpy as np
import pytest

from seaway.vessel.intervals import IntervalFunction
from seaway.vessel.model import VesselModel


def _fun():
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[0] ** 2 - x[1], ca.sin(x[0]) * u,
                                                ca.fabs(x[1]) * x[0])])


def test_natural_extension_by_hand():
    F = IntervalFunction(_fun())
    (lo, hi), = F.natural((np.array([-1.0, 0.5]), np.array([2.0, 1.0])), np.array([2.0]))
    # x0^2 on [-1, 2] is [0, 4] (square, not x*x); minus [0.5, 1] -> [-1, 3.5]
    assert lo[0] == pytest.approx(-1.0) and hi[0] == pytest.approx(3.5)
    # sin on [-1, 2] is [sin(-1), 1]; times the point 2
    assert lo[1] == pytest.approx(2 * np.sin(-1.0)) and hi[1] == pytest.approx(2.0)
    # |x1| x0 with |x1| in [0.5, 1], x0 in [-1, 2] -> [-1, 2]
    assert lo[2] == pytest.approx(-1.0) and hi[2] == pytest.approx(2.0)


def test_point_box_gives_the_numeric_value_within_rounding():
    F = IntervalFunction(_fun())
    x = np.array([0.3, -0.7])
    (lo, hi), = F.tight((x, x), np.array([1.5]))
    val = np.asarray(_fun()(x, 1.5)).ravel()
    assert np.all(lo <= val) and np.all(val <= hi)
    assert np.all(hi - lo < 1e-12)


@pytest.mark.parametrize("dt", [0.1, 0.25])
def test_discrete_drift_enclosure_contains_samples_and_centred_is_tighter(dt):
    """The chapter-5 use: f_d over y +- n_bar encloses every sampled f_d(x)."""
    model = VesselModel()
    f = model.split(dt, 1).f
    F = IntervalFunction(f)
    y = np.array([3.0, -2.0, 0.4, 0.9, 0.05, 0.12])
    nbar = np.array([0.01, 0.01, 0.001, 0.007, 0.005, 0.012])
    box = (y - nbar, y + nbar)
    (nlo, nhi), = F.natural(box)
    (clo, chi), = F.centered(box)
    (tlo, thi), = F.tight(box)
    rng = np.random.default_rng(0)
    X = y + rng.uniform(-1, 1, (3000, 6)) * nbar
    X[:64] = y + nbar * np.array(list(itertools.product([-1.0, 1.0], repeat=6)))  # corners
    fx = np.asarray(f.map(len(X))(X.T)).T
    assert np.all(fx >= tlo) and np.all(fx <= thi)
    # centred form: tighter in total on this small box (natural overestimates yaw a lot)
    assert np.sum(chi - clo) < np.sum(nhi - nlo)
    # and not absurdly loose: within 2.5x the sampled hull per state
    hull = fx.max(0) - fx.min(0)
    assert np.all(thi - tlo <= 2.5 * hull + 1e-9)


def test_bad_box_is_refused():
    F = IntervalFunction(_fun())
    with pytest.raises(ValueError, match="lo > hi"):
        F.natural((np.array([1.0, 0.0]), np.array([0.0, 1.0])), np.array([1.0]))
    with pytest.raises(ValueError, match="expected 2"):
        F.natural((np.zeros(3), np.ones(3)), np.array([1.0]))


def test_rounding_mode_is_left_at_nearest():
    """codac switches the processor to round-upward; seaway puts it back."""
    F = IntervalFunction(_fun())
    F.tight((np.array([-1.0, 0.5]), np.array([2.0, 1.0])), np.array([2.0]))
    assert repr(float("0.29")) == "0.29"
    assert 0.1 + 0.2 == 0.30000000000000004 and 1.0 + 1e-17 == 1.0   # upward: > 1
