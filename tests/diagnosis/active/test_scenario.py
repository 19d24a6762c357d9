"""The shipped section-4.4 scenario: MPCC planner + active FDI, as `seaway run` builds it."""

from pathlib import Path

import pytest

from seaway.diagnosis.active import ActiveDiagnoser
from seaway.scenarios.loader import build_run, load_scenario
from seaway.sim.loop import simulate
from seaway.sim.records import summarize

SCEN = Path(__file__).resolve().parents[3] / "scenarios" / "active_fdi_crossing.yaml"


@pytest.fixture(scope="module")
def summary():
    sc = load_scenario(SCEN)
    sc = sc.model_copy(update={"duration": 25.0})
    run = build_run(sc, base_dir=SCEN.parent)
    assert isinstance(run.diagnoser, ActiveDiagnoser)
    res = simulate(sc.name, run.plant, run.x0, run.path, run.ships, run.controller,
                   run.config, run.diagnoser)
    return summarize(res), res


def test_section_4_4_detects_within_1_s_and_isolates_the_right_thruster(summary):
    s, res = summary
    (f,) = s["faults"]
    assert f["thruster"] == "right" and f["time"] == 7.0
    assert f["detected_at"] is not None and f["detected_at"] - 7.0 <= 1.0
    assert f["isolated_as"] == "right"
    assert s["false_alarms"] == 0
    assert not s["collided"]
    assert s["roles"]["OV1"][:2] == ["SO", "GW"]


def test_planner_held_the_azimuth_while_isolating(summary):
    s, res = summary
    rec = res.logs["reconfigured"] == 1.0
    assert rec.any()
    held = res.u[rec, 4]
    # within the diagnoser's tolerance of alpha_r0 once settled (after the first 0.5 s)
    assert abs(held[5:] - (-0.025822)).max() < 0.02
