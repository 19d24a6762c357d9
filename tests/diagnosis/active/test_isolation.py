"""Detection (4.17)-(4.19), Algorithm 2 and the reconfiguration request, closed loop and
on hand-made violation sequences."""

import math

import numpy as np
import pytest
from fdi_helpers import run, straight

from seaway.diagnosis.active import ActiveDiagnoser, ActiveFDISettings, Phase, signatures
from seaway.diagnosis.active.isolation import Algorithm2, nearest_column
from seaway.sim.faults import Fault
from seaway.types import Diagnoser

DT = 0.1
U_CRUISE = np.array([4.0, 4.0, 0.0, 0.0, 0.0])


def _viol(*names):
    order = ("x", "y", "psi", "u", "v", "r")
    return np.array([n in names for n in order])


def test_detects_a_right_thruster_fault_within_one_second(model):
    """theta_r = 0.2 at t = 5 s, straight LOS run, force disturbance and noise on."""
    res, diag = run(model, straight(), 7.0, [Fault("right", 0.2, 5.0)])
    assert isinstance(diag, Diagnoser)
    ev = diag.events
    assert ev["detected_at"] is not None
    assert 5.0 < ev["detected_at"] <= 6.0
    assert not res.detected[res.t < 5.0].any()                      # (4.19): D = 0 before
    assert res.detected[res.t >= ev["detected_at"] - 1e-9].all()    # ... and 1 from t_D on
    # the surge ARR sees a stern-azimuth loss first (table 4.1: E_u has 1 for l and r)
    assert ev["first_violation"]["u"] == pytest.approx(ev["detected_at"])


def test_right_fault_isolated_through_the_reconfiguration(model, right_fault_run):
    res, diag = right_fault_run
    ev = diag.events
    a0 = signatures(model).nulling_angle["right"]
    assert ev["isolated_as"] == "right"
    assert ev["confirmed"]
    # the request went out after the decision window and asked for alpha_r^0
    h = diag.history
    asked = ~np.isnan(h["alpha_request"])
    assert asked.any()
    np.testing.assert_allclose(h["alpha_request"][asked], a0)
    t_req = h["t"][asked][0]
    assert t_req == pytest.approx(ev["reconfigure_requested_at"])
    # the request is withdrawn once isolated
    assert np.all(np.isnan(h["alpha_request"][h["t"] > ev["isolated_at"] + 1e-9]))
    assert res.isolated_as[-1] == "right"
    # E_v^R stayed quiet with the right azimuth at alpha_r^0
    assert ev["decision_reconfigured"][1] == 0


def test_left_fault_isolated_as_left(model):
    res, diag = run(model, straight(), 9.0, [Fault("left", 0.2, 4.0)], compliant=True)
    ev = diag.events
    assert ev["detected_at"] <= 5.0
    assert ev["isolated_as"] == "left"
    assert ev["decision_reconfigured"][1] == 1          # E_v^R fired: not the pinned right


def test_controller_ignoring_the_request_leaves_the_fault_unisolated(model):
    """The plain LOS controller never steers alpha_r to alpha_r^0 and hold it: after the
    timeout the request is withdrawn and the verdict stays open (no guess)."""
    s = ActiveFDISettings(reconfigure_timeout_s=2.0)
    res, diag = run(model, straight(), 9.0, [Fault("right", 0.2, 5.0)], settings=s)
    ev = diag.events
    assert ev["detected_at"] is not None
    assert ev["phase"] == "failed"
    assert ev["isolated_as"] is None
    h = diag.history
    assert np.all(np.isnan(h["alpha_request"][h["phase"] == int(Phase.FAILED)]))
    assert res.detected[-1]


# ---------------------------------------------------------------- Algorithm 2 by hand

def _logic(**kw):
    return Algorithm2(signatures_for_tests(), ActiveFDISettings(**kw), DT)


_SIG = {}


def signatures_for_tests():
    from seaway.vessel.model import VesselModel

    if "s" not in _SIG:
        _SIG["s"] = signatures(VesselModel())
    return _SIG["s"]


def _pinned_input(a0):
    u = U_CRUISE.copy()
    u[4] = a0
    return u


def test_nearest_column_reads_the_tables():
    sig = signatures_for_tests()
    F, FR = sig.F, sig.reconfigured["right"]
    assert nearest_column(np.array([0, 1, 1]), F, ("left", "bow")) == "bow"
    assert nearest_column(np.array([1, 0, 1]), F, ("left", "bow")) == "left"
    assert nearest_column(np.array([1, 0, 1]), FR, ("left", "right")) == "right"
    assert nearest_column(np.array([1, 0, 0]), FR, ("left", "right")) == "right"
    assert nearest_column(np.array([1, 1, 0]), FR, ("left", "right")) == "left"
    with pytest.raises(ValueError):
        nearest_column(np.array([1, 0, 1]), F, ("left", "right"))     # identical columns


def test_bow_fault_decided_without_reconfiguration():
    lg = _logic(decision_window_s=0.3)
    lg.update(1.0, _viol(), U_CRUISE)
    assert lg.phase is Phase.MONITOR and not lg.detected
    lg.update(1.1, _viol("r"), U_CRUISE)                # t_D = 1.1 (4.18), (4.19)
    assert lg.detected and lg.t_detect == pytest.approx(1.1)
    lg.update(1.2, _viol("v"), U_CRUISE)
    lg.update(1.3, _viol(), U_CRUISE)
    lg.update(1.4, _viol(), U_CRUISE)                   # window over: D = (0, 1, 1)
    assert lg.isolated_as == "bow" and lg.request == {}
    assert lg.D_pre.tolist() == [0, 1, 1]
    np.testing.assert_array_equal(lg.latched(), [0, 0, 0, 0, 1, 1])


def test_right_verdict_needs_nulled_sway_and_a_refuted_left():
    lg = _logic(decision_window_s=0.1, settle_s=0.2, isolation_window_s=0.3)
    a0 = lg.alpha0
    lg.update(1.0, _viol("u"), U_CRUISE)
    lg.update(1.1, _viol("u", "r"), U_CRUISE)
    assert lg.phase is Phase.RECONFIGURE
    assert lg.request == {"alpha_r": a0}
    # the applied azimuth is not there yet: nothing is evaluated
    lg.update(1.2, _viol("u", "v"), U_CRUISE)
    assert lg.phase is Phase.RECONFIGURE
    for t in (1.3, 1.4):
        lg.update(t, _viol("u"), _pinned_input(a0 + 0.01))
    assert lg.phase is Phase.EVALUATE
    hyp_quiet = {"right": _viol(), "left": _viol()}
    lg.update(1.5, _viol("u"), _pinned_input(a0), hyp_quiet)
    # a sample with the azimuth off alpha^0 pauses the window (E_v there does not count)
    lg.update(1.6, _viol("u", "v"), _pinned_input(0.3), {"right": _viol("v"), "left": _viol()})
    lg.update(1.7, _viol("r"), _pinned_input(a0), hyp_quiet)
    lg.update(1.8, _viol("u"), _pinned_input(a0), hyp_quiet)
    assert lg.phase is Phase.EVALUATE                    # window full, left not refuted
    lg.update(1.9, _viol("u"), _pinned_input(a0), {"right": _viol(), "left": _viol("psi")})
    assert lg.isolated_as == "right" and lg.confirmed
    assert lg.D_recon.tolist() == [1, 0, 1]             # = F_r^R(:, r), table 4.2b
    assert lg.request == {}


def test_left_verdict_when_sway_fires_with_the_right_azimuth_nulled():
    lg = _logic(decision_window_s=0.1, settle_s=0.1)
    a0 = lg.alpha0
    lg.update(1.0, _viol("u"), U_CRUISE)
    lg.update(1.1, _viol("u"), U_CRUISE)
    lg.update(1.2, _viol("u"), _pinned_input(a0))
    assert lg.phase is Phase.EVALUATE
    # E_v over the healthy threshold but inside the any-theta_r enclosure: no verdict
    lg.update(1.3, _viol("u", "v"), _pinned_input(a0), {"right": _viol(), "left": _viol()})
    assert lg.phase is Phase.EVALUATE
    lg.update(1.4, _viol("u", "v"), _pinned_input(a0), {"right": _viol("v"), "left": _viol()})
    assert lg.isolated_as == "left"


def test_unconfirmed_right_verdict_after_the_confirmation_timeout():
    lg = _logic(decision_window_s=0.1, settle_s=0.1, isolation_window_s=0.2,
                confirm_timeout_s=0.5)
    a0 = lg.alpha0
    lg.update(1.0, _viol("u"), U_CRUISE)
    lg.update(1.1, _viol("u"), U_CRUISE)
    lg.update(1.2, _viol("u"), _pinned_input(a0))
    t = 1.3
    while lg.phase is Phase.EVALUATE and t < 3:
        lg.update(t, _viol("u"), _pinned_input(a0), {"right": _viol(), "left": _viol()})
        t += DT
    assert lg.isolated_as == "right" and not lg.confirmed
    assert t == pytest.approx(1.8, abs=1e-9)


def test_reconfiguration_times_out_when_ignored():
    lg = _logic(decision_window_s=0.1, reconfigure_timeout_s=0.5)
    lg.update(1.0, _viol("u"), U_CRUISE)
    lg.update(1.1, _viol("u"), U_CRUISE)
    assert lg.t_request == pytest.approx(1.1)
    for k in range(1, 6):
        lg.update(1.1 + k * DT, _viol("u"), U_CRUISE)
    assert lg.phase is Phase.FAILED and lg.request == {} and lg.isolated_as is None
    assert lg.detected


def test_flags_and_settings(model):
    diag = ActiveDiagnoser(model, 0.1, np.full(6, 0.01), np.zeros(6))
    y0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    h = diag.update(0.1, U_CRUISE, y0, model.step(y0, U_CRUISE, 0.1))
    for name in ("x", "y", "psi", "u", "v", "r"):
        assert {f"eps_{name}", f"epsbar_{name}", f"D_{name}"} <= set(h.flags)
        assert h.flags[f"eps_{name}"] <= h.flags[f"epsbar_{name}"]
    assert h.flags["phase"] == 0 and math.isnan(h.flags["alpha_request"])
    assert h.reconfigure == {} and not h.detected
    with pytest.raises(ValueError):
        ActiveDiagnoser(model, 0.1, np.full(6, 0.01), np.zeros(3), "state")
    with pytest.raises(ValueError):
        ActiveFDISettings(null_azimuth="bow")
