"""The rampc planner type in scenario files: validation and a short closed loop."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from seaway.planning.rampc.problem import PLANS
from seaway.planning.rampc.validation import tube_checks
from seaway.scenarios.loader import ScenarioError, build_run, validate_mapping
from seaway.sim.loop import simulate

HEAD_ON = Path(__file__).resolve().parents[3] / "scenarios" / "head_on.yaml"
BOUND = [0.0004, 0.0006, 0.00006, 0.0004, 0.0006, 0.0002]      # 2 % of chapter 5's d_bar
NOISE = [0.0002, 0.0002, 0.00002, 0.00014, 0.0001, 0.00024]


def _doc(**planner):
    doc = yaml.safe_load(HEAD_ON.read_text(encoding="utf-8"))
    doc["environment"] = {"disturbance": {"distribution": "uniform", "enters": "state",
                                          "bound": BOUND},
                          "noise": {"distribution": "uniform", "bound": NOISE}}
    doc["planner"] = {"type": "rampc", **planner}
    return doc


def test_rampc_needs_a_state_disturbance_and_dk_equal_dt():
    doc = _doc()
    doc["environment"]["disturbance"].update(enters="force", bound=[0.1, 0.1, 0.01])
    with pytest.raises(ScenarioError, match="environment.disturbance.enters"):
        validate_mapping(doc, "x.yaml")
    with pytest.raises(ScenarioError, match="planner.dk_s"):
        validate_mapping(_doc(dk_s=0.5), "x.yaml")
    with pytest.raises(ScenarioError, match="planner.backend"):
        validate_mapping(_doc(backend="acados"), "x.yaml")


@pytest.fixture(scope="module")
def design_cache(tmp_path_factory):
    """A design cache for both backends."""
    return tmp_path_factory.mktemp("rampc_cache")


def _seed_cache(model, settings, designs):
    """Store the session's small designs (conftest SMALL_QUIET: the same bounds and fault
    force as this scenario, a coarser grid) under the keys this scenario's settings give,
    so the run loads them instead of spending minutes on four designs of its own (the
    computation and the cache round trip are tested in test_design.py)."""
    import json

    from seaway.planning.rampc.design import design_path, fault_settings

    keys = {"primary": settings} | {name: fault_settings(settings, i)
                                    for i, name in enumerate(("left", "right", "bow"))}
    for name, s in keys.items():
        path = design_path(model, s)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(designs[name].to_json()))


@pytest.mark.parametrize("backend", ["ipopt", "rti"])
def test_rampc_scenario_runs_a_few_steps(design_cache, tmp_path, monkeypatch, backend, model,
                                         quiet_designs):
    monkeypatch.setenv("SEAWAY_CACHE", str(design_cache))
    doc = _doc(horizon=4, design_grid_points=2, max_wall_time_s=20.0, backend=backend)
    doc["duration"] = 0.5
    sc = validate_mapping(doc, "x.yaml")
    r = build_run(sc)
    from seaway.planning.rampc.planner import RAMPCPlanner

    assert isinstance(r.controller, RAMPCPlanner)
    source = r.controller._design_source           # load_designs(model, settings, ...)
    settings = source.args[1]
    assert (settings.grid_points, settings.fault_force_N) == (2, 2.0)
    assert settings.disturbance == tuple(BOUND) and settings.noise == tuple(NOISE)
    _seed_cache(model, settings, quiet_designs)
    # the design waits for the first step
    assert not r.controller.built
    prob = r.controller.prob
    solve, solves = r.controller.backend.solve, []

    def shared_first_input(*args):
        out = solve(*args)
        assert out.usable, out.status
        f0 = prob.unpack(out.w, "primary")["f"][0]
        for plan in PLANS[1:]:                                   # (6.7j) in every solve
            np.testing.assert_array_equal(prob.unpack(out.w, plan)["f"][0], f0)
        solves.append(out.status)
        return out

    monkeypatch.setattr(r.controller.backend, "solve", shared_first_input)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config, None)
    assert len(solves) == len(res.t)
    for name, d in quiet_designs.items():                      # read from the cache
        np.testing.assert_array_equal(r.controller.designs[name].P, d.P)
    assert r.controller.backend.name == backend
    assert len(res.t) >= 2 and not res.collisions
    assert set(res.status) == {"ok"}, res.status
    from seaway.viz.rampc import plot_rampc

    figs = plot_rampc(r.controller, res, tmp_path)        # figure 6.2 and the tube check
    assert sorted(p.name for p in figs) == ["rampc_tube_check.png", "rampc_tubes.png"]
    assert all(p.stat().st_size > 10_000 for p in figs)
    # the one-step tube guarantee holds (healthy run: every plan's box contains theta)
    checks = tube_checks(res, r.controller.designs)
    assert set(checks) == set(PLANS)
    for plan in PLANS:
        assert checks[plan].steps == len(res.t) - 1, plan
        assert not checks[plan].violations and 0 < checks[plan].max_ratio <= 1, checks[plan]
    # ... and the check sees a prediction moved out of its tube (by 3 delta_1 in surge;
    # the error is e = x_true - x_bar, so the ratio is at least 3 - 1)
    d = r.controller.designs["left"]
    k = 0
    res.logs["tube_l_x3"][k] -= 3.0 * res.logs["tube_l_delta1"][k] / np.sqrt(d.P[3, 3])
    bad = tube_checks(res, r.controller.designs)["left"]
    assert bad.violations == [res.t[k]] and bad.max_ratio >= 2.0


def test_each_plan_gets_rule_half_spaces_about_its_own_prediction(design_cache, monkeypatch,
                                                                   model, quiet_designs):
    """Algorithm 1 per plan (``plan_halfspaces``): every plan's warm start (its shifted
    previous plan) satisfies its own rule half-spaces tightened by its own eps_o delta (the
    rotation margin) from stage 2 on (stage 1 keeps the primary's: the shared first input
    fixes it), and the contingency plans' half-spaces are not the primary's once their
    plans differ. And every solve's plans share their first input (6.7j)."""
    from seaway.planning.problem import HS, NA
    from seaway.planning.rampc.problem import CONTINGENCY

    monkeypatch.setenv("SEAWAY_CACHE", str(design_cache))
    # Rule 8.b off: its constraint is built at stage 1 and held at every stage, so the
    # later stages of a prediction need not satisfy it (constraints.generate)
    doc = _doc(horizon=6, design_grid_points=2, backend="rti", plan_halfspaces=True,
               constraints={"apparent_distance_m": 0.0})
    doc["obstacles"][0]["start"]["x"] = 14.0          # head-on, inside rho_enc: give way
    doc["duration"] = 2.0
    sc = validate_mapping(doc, "x.yaml")
    r = build_run(sc)
    _seed_cache(model, r.controller._design_source.args[1], quiet_designs)
    planner = r.controller
    prob = planner.prob
    seen = {"rows": 0, "differ": 0, "solves": 0}
    solve = planner.backend.solve

    def checked(p, lbw, ubw, warm):
        hs = p[prob.p_slices["hs"]].reshape(len(PLANS), prob.N, prob.m, HS)
        for b, plan in enumerate(PLANS):
            z = prob.unpack(warm.w, plan)["z"]
            margin = planner._rotation_margin(plan)
            if b:        # stage 1 follows from the shared first input: the primary's rows
                np.testing.assert_array_equal(hs[b, 0], hs[0, 0])
            for k in range(1 if b == 0 else 2, prob.N + 1):
                a, lv = hs[b, k - 1, 0, :NA], hs[b, k - 1, 0, NA]
                if not np.any(a[:2]):
                    continue
                seen["rows"] += 1
                assert a[:2] @ z[k, :2] <= lv - margin[k] + 1e-9, (plan, k)
            if plan in CONTINGENCY and not np.allclose(hs[b], hs[0]):
                seen["differ"] += 1
        res = solve(p, lbw, ubw, warm)
        if res.usable:                                   # (6.7j) in every solve
            f0 = prob.unpack(res.w, "primary")["f"][0]
            for plan in CONTINGENCY:
                np.testing.assert_array_equal(prob.unpack(res.w, plan)["f"][0], f0)
            seen["solves"] += 1
        return res

    monkeypatch.setattr(planner.backend, "solve", checked)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, planner, r.config, None)
    assert planner.roles["OV1"].name == "GIVE_WAY"
    assert not res.collisions
    assert seen["rows"] > 100 and seen["differ"] > 0 and seen["solves"] == len(res.t), seen
