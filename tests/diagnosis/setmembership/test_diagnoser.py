"""The diagnoser in the closed loop, built from the shipped scenarios."""

from pathlib import Path

import numpy as np
import pytest

from seaway.diagnosis.setmembership.diagnoser import SetMembershipDiagnoser
from seaway.scenarios.loader import ScenarioError, build_run, load_scenario, validate_mapping
from seaway.sim.faults import theta_at
from seaway.sim.loop import simulate
from seaway.sim.records import summarize

ROOT = Path(__file__).resolve().parents[3]


def _run(name, duration, **update):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    sc = sc.model_copy(update={"duration": duration, **update})
    r = build_run(sc)
    assert isinstance(r.diagnoser, SetMembershipDiagnoser)
    r.diagnoser.truth = lambda t: theta_at(r.config.faults, t)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config,
                   r.diagnoser)
    return r, res


def test_healthy_sinusoid_no_false_alarm_truth_always_inside():
    r, res = _run("sinusoid_healthy", 30.0)
    recs = r.diagnoser.records
    assert not any(rec.empty for rec in recs)
    assert all(rec.truth_in_fps and rec.truth_in_ups for rec in recs)
    s = summarize(res)
    assert s["false_alarms"] == 0 and s["diagnoser"] == "SetMembershipDiagnoser"
    # the FPS shrinks from [0, 1]^3 towards the healthy corner
    assert np.all(recs[-1].lower > 0.2)
    base = r.diagnoser.engines[1]
    assert base.name == "baseline" and len(base.fdi.records) == len(recs)


def test_fault_detected_and_estimate_moves():
    # a strong fault early on: detection and a right-thruster estimate below healthy
    from seaway.scenarios.schema import FaultSpec

    r, res = _run("straight_fault_right", 40.0,
                  faults=[FaultSpec(thruster="right", effectiveness=0.0, time=10.0)])
    s = summarize(res)
    f = s["faults"][0]
    assert f["detected_at"] is not None and f["detected_at"] >= 10.0
    assert s["false_alarms"] == 0
    assert f["estimate"] is not None and f["estimate"][1] < 0.5


def test_shipped_fault_case_detects_isolates_and_keeps_the_truth():
    # scenarios/straight_fault_right.yaml as shipped (MPCC, dt = 0.25 s, seed 1):
    # detection within 1 s of the fault (the dissertation: 0.56 s), phi = 1 no later than
    # phi = 0, isolation to theta_r, and the re-initialized FPS holds theta_r = 0.2
    r, res = _run("straight_fault_right", 36.0)
    s = summarize(res)
    f = s["faults"][0]
    assert s["false_alarms"] == 0 and not s["collided"]
    assert 20.0 < f["detected_at"] <= 21.0
    phi0 = r.diagnoser.engines[1]
    assert phi0.name == "phi0"
    assert phi0.fdi.episode.detected_at is None or phi0.fdi.episode.detected_at >= f["detected_at"]
    assert f["isolated_as"] == "right" and f["isolated_at"] > f["detected_at"]
    recs = [q for q in r.diagnoser.records if q.t > f["detected_at"]]
    assert recs and all(q.truth_in_fps for q in recs)
    assert recs[-1].upper[1] < r.diagnoser.main.fdi.episode.reference[0][1]   # (5.27)


def test_reinitialization_forms_the_slab_over_theta0(model):
    # the remainder is enclosed over the FPS box; at a detection the slab must be formed
    # again over Theta_0 (the fault moved theta out of that box): with a box far from
    # the truth the slab may miss it, with Theta_0 it must not
    from seaway.diagnosis.setmembership.diagnoser import SetMembershipDiagnoser

    d_bar = [0.02, 0.03, 0.003, 0.02, 0.03, 0.01]
    n_bar = [0.01, 0.01, 0.001, 0.007, 0.005, 0.012]
    dg = SetMembershipDiagnoser(model, 0.25, d_bar, n_bar)
    sl = dg.main.slabs
    x = np.array([0.0, 0.0, 0.1, 0.9, 0.02, 0.05])
    u = np.array([8.0, 8.0, 1.0, 0.3, 0.3])
    th = np.array([1.0, 0.2, 1.0])
    x1 = model.step_function(0.25, 4)(x, u, th, np.zeros(3))
    far = (np.array([0.9, 0.9, 0.9]), np.ones(3))
    assert sl.ups(u, x, x1).contains(th, 1e-12)
    lo_far, hi_far = sl.r_box(x, u, far)
    lo0, hi0 = sl.r_box(x, u)
    assert np.all(hi_far - lo_far <= hi0 - lo0 + 1e-12)      # the narrower enclosure
    # the decision logic calls remeasure() at a detection and uses its slab
    from seaway.diagnosis.setmembership.decision import SetMembershipFDI
    from seaway.diagnosis.setmembership.estimate import EstimateSettings
    from seaway.diagnosis.setmembership.fps import Polytope

    fdi = SetMembershipFDI(3, 1, EstimateSettings(window=5), np.ones(6))
    fdi.outer = Polytope.box(np.full(3, 0.9), np.ones(3))
    fdi.interior = np.full(3, 0.95)
    excl = sl.ups(u, x, x1, far)
    excl = type(excl)(A=excl.A, b=excl.b, G=excl.G, lower=excl.lower, upper=excl.upper,
                      inconsistent=True)                       # force a detection
    good = sl.ups(u, x, x1)
    rec = fdi.step(1.0, excl, sl.innovation(x, x1, u), truth=th,
                   remeasure=lambda: (good, sl.innovation(x, x1, u)))
    assert rec.empty and rec.truth_in_fps


def test_scenario_errors_name_the_field():
    sc = load_scenario(ROOT / "scenarios" / "straight_fault_right.yaml").model_dump(mode="json")
    bad = {**sc, "diagnosis": {"type": "set_membership", "phi": 7}}
    with pytest.raises(ScenarioError, match="diagnosis.phi"):
        validate_mapping(bad, "x.yaml")
    bad = {**sc, "diagnosis": {"type": "set_membership", "compare": [{"name": "main"}]}}
    with pytest.raises(ScenarioError, match="diagnosis.compare"):
        validate_mapping(bad, "x.yaml")
    bad = {**sc, "diagnosis": {"type": "magic"}}
    with pytest.raises(ScenarioError, match="diagnosis.type"):
        validate_mapping(bad, "x.yaml")
    force = {**sc, "environment": {"disturbance": {"enters": "force", "bound": [1, 1, 1]}}}
    with pytest.raises(ValueError, match="disturbance_bound"):
        build_run(validate_mapping(force, "x.yaml"))


def test_plots_written(tmp_path):
    from seaway.viz.setmembership import plot_diagnosis

    r, res = _run("straight_fault_right", 3.0)
    names = {p.name for p in plot_diagnosis(r.diagnoser, res, tmp_path)}
    assert {"sm_bounds.png", "sm_fps.png", "setmembership.csv"} <= names
    assert (tmp_path / "setmembership.csv").read_text().count("\n") == 2 * (len(res.t) - 1) + 1
