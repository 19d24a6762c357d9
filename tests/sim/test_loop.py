import json
from pathlib import Path

import numpy as np
import pytest

from seaway.cli import main
from seaway.paths import waypoint_path
from seaway.scenarios.loader import build_run, load_scenario
from seaway.sim.faults import Fault
from seaway.sim.loop import SimConfig, simulate
from seaway.sim.records import summarize, write_trajectory
from seaway.sim.uncertainty import BoundedSignal
from seaway.traffic.vessels import Behaviour, make_ship
from seaway.types import ControlOutput, Rule18Status

SCEN = Path(__file__).resolve().parents[2] / "scenarios"


class Constant:
    def __init__(self, u):
        self.u = np.asarray(u, float)
        self.seen = []

    def step(self, obs):
        self.seen.append(obs)
        return ControlOutput(u=self.u)


def _cfg(**kw):
    base = dict(duration_s=5.0, dt_s=0.1, stop_at_goal=False)
    base.update(kw)
    return SimConfig(**base)


def test_noise_is_measurement_only_and_bounded(model):
    nb = np.array([0.01, 0.01, 0.001, 0.007, 0.005, 0.012])
    c = Constant([4, 4, 0, 0, 0])
    res = simulate("n", model, np.zeros(6), waypoint_path([[0, 0], [100, 0]]), [], c,
                   _cfg(noise=BoundedSignal(nb)))
    assert np.all(np.abs(res.y - res.x) <= nb)
    assert np.any(np.abs(res.y - res.x) > 0.5 * nb)
    # the noiseless plant goes straight: noise never reached the true state
    assert np.all(res.x[:, 1] == 0.0)


def test_state_disturbance_enters_per_step_within_bounds(model):
    db = np.array([0.02, 0.03, 0.003, 0.02, 0.03, 0.01])
    u = np.array([4, 4, 0, 0, 0.0])
    res = simulate("d", model, np.zeros(6), waypoint_path([[0, 0], [100, 0]]), [], Constant(u),
                   _cfg(disturbance=BoundedSignal(db)))
    for k in range(len(res.t) - 1):
        nominal = model.step(res.x[k], u, 0.1, substeps=4)
        d = res.x[k + 1] - nominal
        d[2] = np.remainder(d[2] + np.pi, 2 * np.pi) - np.pi
        assert np.all(np.abs(d) <= db + 1e-12)


def test_fault_reduces_right_thruster_from_its_time(model):
    cfg = _cfg(duration_s=4.0, faults=(Fault("right", 0.2, 2.0),))
    res = simulate("f", model, np.zeros(6), waypoint_path([[0, 0], [100, 0]]), [],
                   Constant([4, 4, 0, 0, 0]), cfg)
    k = int(np.argmax(res.t >= 2.0))
    assert np.all(res.theta[:k, 1] == 1.0) and np.all(res.theta[k:, 1] == 0.2)
    assert np.all(res.x[:k + 1, 5] == 0.0)
    assert res.x[-1, 5] > 0.0     # left thruster now dominates: bow to starboard


def test_collision_is_detected_with_hull_rectangles(model):
    ship = make_ship("OV1", 6.0, 0.0, np.pi, 1.0, 1.25, 0.29, Rule18Status.POWER_DRIVEN,
                     Behaviour())
    res = simulate("c", model, np.array([0, 0, 0, 1.0, 0, 0]), waypoint_path([[0, 0], [100, 0]]),
                   [ship], Constant([3.958, 3.958, 0, 0, 0]), _cfg(duration_s=6.0))
    assert res.collisions and res.collisions[0][0] == "OV1"
    # hulls touch when the centre distance drops below l = 1.25 (bow to bow): t ~ 2.4 s
    assert res.collisions[0][1] == pytest.approx(2.4, abs=0.15)
    s = summarize(res)
    assert s["collided"] and s["min_clearance"]["OV1"] < 0


def test_observation_carries_last_input_and_time(model):
    c = Constant([1, 2, 0.5, 0.1, -0.1])
    simulate("o", model, np.zeros(6), waypoint_path([[0, 0], [100, 0]]), [], c,
             _cfg(duration_s=0.3))
    assert [o.t for o in c.seen] == pytest.approx([0.0, 0.1, 0.2])
    np.testing.assert_allclose(c.seen[0].last_input, 0)
    np.testing.assert_allclose(c.seen[1].last_input, [1, 2, 0.5, 0.1, -0.1])


def _run_file(tmp_path, name, seed=None):
    # the LOS baseline: the shipped MPCC logs its wall-clock solve times as columns
    from seaway.scenarios.schema import LOSPlanner

    sc = load_scenario(SCEN / "straight_fault_right.yaml")
    update = {"duration": 30.0, "planner": LOSPlanner(type="los")}
    if seed is not None:
        update["seed"] = seed
    sc = sc.model_copy(update=update)
    r = build_run(sc)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    out = tmp_path / name
    write_trajectory(res, out)
    return out.read_bytes()


def test_same_seed_gives_byte_identical_trajectory(tmp_path):
    a = _run_file(tmp_path, "a.csv")
    b = _run_file(tmp_path, "b.csv")
    c = _run_file(tmp_path, "c.csv", seed=2)
    assert a == b
    assert a != c


def test_cli_run_writes_the_contract_files(tmp_path):
    out = tmp_path / "run"
    rc = main(["run", str(SCEN / "straight_fault_right.yaml"), "--out", str(out), "--quiet"])
    assert rc == 0
    for f in ("summary.json", "trajectory.csv", "trajectory.png", "distances.png",
              "states.png", "inputs.png"):
        assert (out / f).is_file(), f
    s = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "collided", "min_distance", "min_clearance", "roles", "reached_goal",
                "cross_track_error", "solve_time_ms", "faults", "false_alarms"):
        assert key in s
    assert set(s["cross_track_error"]) == {"mean", "max"}
    assert set(s["solve_time_ms"]) == {"median", "p95", "max"}
    assert set(s["min_distance"]) == {"OV1", "OV2"}
    f = s["faults"][0]
    assert (f["thruster"], f["time"], f["effectiveness"]) == ("right", 20.0, 0.2)
    for key in ("detected_at", "isolated_as", "isolated_at", "estimate"):
        assert key in f                # the scenario names the set-membership diagnoser
    assert s["diagnoser"] == "SetMembershipDiagnoser"
    assert f["detected_at"] is None or f["detected_at"] >= 20.0
    assert s["false_alarms"] == 0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "x", "y", "psi", "u", "v", "r", "tau_l", "tau_r", "tau_b", "alpha_l",
                "alpha_r", "OV1_x", "OV1_y", "OV1_psi", "OV1_speed", "OV1_role", "detected"):
        assert col in header


@pytest.mark.parametrize("name", sorted(p.stem for p in SCEN.glob("*.yaml")))
def test_every_shipped_scenario_runs_with_the_baseline(tmp_path, name):
    out = tmp_path / name
    rc = main(["run", str(SCEN / f"{name}.yaml"), "--out", str(out), "--quiet", "--no-plots",
               "--planner", "los"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == name and s["steps"] > 0
    assert (out / "trajectory.csv").stat().st_size > 0
