import json
import math

import pyarrow.parquet as pq
import pytest

from seaway.campaign import parse_spec, run_campaign
from seaway.campaign.report import load_results, write_report
from seaway.campaign.scoring import score_run, transit_scores
from seaway.scenarios.loader import build_run, validate_mapping
from seaway.scenarios.random_encounters import RandomEncounterSettings, generate
from seaway.sim.loop import simulate
from seaway.sim.records import summarize


def _los_run(seed: int, **opts):
    st = RandomEncounterSettings.from_mapping({
        "ships": [2, 2], "path_length_m": 36.0, "meet_time_s": [10.0, 20.0],
        "min_start_distance_m": 12.0, "duration_factor": 1.3, "planner": {"type": "los"},
        **opts})
    g = generate(seed, st)
    sc = validate_mapping(g.mapping)
    run = build_run(sc)
    res = simulate(sc.name, run.plant, run.x0, run.path, run.ships, run.controller,
                   run.config, run.diagnoser)
    return g, res, summarize(res)


def test_transit_and_time_lost():
    s = transit_scores({"goal_time": 40.0}, 36.0, 1.0, 2.0)
    assert s == {"transit_time_s": 34.0, "time_lost_s": 6.0}
    assert transit_scores({"goal_time": None}, 36.0, 0.5, 2.0)["time_lost_s"] is None


def test_ship_scores_and_collision_causes():
    g, res, summary = _los_run(3, non_compliant_share=0.0)
    run, ships = score_run(res, summary, [vars(p) for p in g.ships])
    assert run["n_ships"] == 2 and len(ships) == 2
    for s, plan in zip(ships, g.ships, strict=True):
        assert s["planned_situation"] == plan.situation
        assert s["cpa_distance_m"] == summary["min_distance"][s["ship"]]
        # straight-line CPA at the start is the drawn miss distance
        assert s["initial_cpa_distance_m"] == pytest.approx(abs(plan.miss_m), abs=0.02)
        assert s["collided"] == (s["clearance"] is False)
        if s["collided"]:
            assert s["collision_cause"] == "no_avoidance"     # LOS does not avoid
            assert "ASV role none" in s["collision_detail"]
    assert run["collided_complying"] == any(s["collided"] for s in ships)
    assert run["collided_non_compliant"] is False


def test_diagnosis_delays_from_the_fault_record():
    g, res, summary = _los_run(4)
    summary = {**summary, "faults": [{"thruster": "right", "time": 10.0, "effectiveness": 0.2,
                                      "detected_at": 11.5, "isolated_as": "right",
                                      "isolated_at": 14.25, "estimate": None}]}
    run, _ = score_run(res, summary)
    assert run["detection_delay_s"] == 1.5 and run["isolation_delay_s"] == 4.25
    assert run["isolated_correctly"] is True and run["fault_thruster"] == "right"
    summary["faults"][0].update(detected_at=None, isolated_as=None, isolated_at=None)
    run, _ = score_run(res, summary)
    assert run["detection_delay_s"] is None and run["isolated_correctly"] is None


def test_report_tables_figures_and_html(tmp_path, spec_factory, fake_imazu):
    raw = spec_factory(count=3)
    raw["scenarios"].append({"name": "imazu", "imazu": {"cases": [1, 2], "radius_m": 15.0}})
    run_campaign(parse_spec(raw), tmp_path, jobs=1)
    md, page = write_report(tmp_path)
    text = md.read_text()
    runs, ships = load_results(tmp_path)
    n_coll = sum(1 for r in runs if r["collided"])
    assert f"{100 * n_coll / len(runs):.1f} % ({n_coll}/{len(runs)})" in text
    for head in ("## Per planner", "## Compliance per rule", "## Imazu problems",
                 "## Figures"):
        assert head in text
    # the fake Imazu head-on at LOS is a collision, listed with its cause
    assert "| 1 | COLLISION" in text and "no_avoidance" in text
    assert f"## Collisions ({sum(1 for s in ships if s['collided'])})" in text
    for fig in ("clearance.png", "imazu_compliance.png", "solve_time_vs_ships.png"):
        assert (tmp_path / "figures" / fig).stat().st_size > 1000
        assert f"figures/{fig}" in text
    html = page.read_text()
    assert html.startswith("<!DOCTYPE html>") and html.count("<table>") == sum(
        1 for line in text.splitlines() if line.startswith("|---"))
    assert "<img src=\"figures/clearance.png\"" in html
    # clearance percentiles in the table are those of the ship rows
    hull = sorted(s["hull_clearance_m"] for s in ships)
    p50 = hull[len(hull) // 2] if len(hull) % 2 else (hull[len(hull) // 2 - 1]
                                                       + hull[len(hull) // 2]) / 2
    assert f"/ {p50:.2f} /" in text
    meta = json.loads((tmp_path / "campaign.json").read_text())
    assert meta["runs"] == 5 and math.isfinite(len(pq.read_table(tmp_path / "runs.parquet")))
