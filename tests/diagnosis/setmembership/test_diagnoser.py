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
