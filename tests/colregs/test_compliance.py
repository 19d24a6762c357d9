"""Tests of the compliance checks (seaway.colregs.compliance) on hand-built runs, and one
real closed-loop head-on run."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from synthetic_runs import (
    DT,
    ROOT,
    W,
    fsm_roles,
    make_run,
    profile,
    ramp,
    straight_ship,
    track,
)

from seaway.colregs.compliance import (
    CHECKS,
    ComplianceSettings,
    check_run,
    hull_distance,
    hull_distances,
    summary_dict,
    verdict_table,
)
from seaway.geometry import rectangle_corners
from seaway.sim.loop import RunResult


def applicable(v) -> dict[str, bool]:
    return {k: c.passed for k, c in v.checks.items() if c.passed is not None}


# ------------------------------------------------------------------ hull distance


def test_hull_distance_separated_overlapping_and_rotated():
    a = rectangle_corners(0.0, 0.0, 0.0, 2.0, 1.0)
    assert hull_distance(a, rectangle_corners(0.0, 3.0, 0.0, 2.0, 1.0)) == pytest.approx(2.0)
    assert hull_distance(a, rectangle_corners(5.0, 0.0, 0.0, 2.0, 1.0)) == pytest.approx(3.0)
    assert hull_distance(a, rectangle_corners(0.5, 0.2, 0.3, 2.0, 1.0)) == 0.0
    # a square rotated 45 deg, its corner pointing at a's side: gap = 3 - 0.5 - sqrt(2)/2
    b = rectangle_corners(0.0, 3.0, math.pi / 4, 1.0, 1.0)
    assert hull_distance(a, b) == pytest.approx(3.0 - 0.5 - math.sqrt(0.5))
    # corner to corner
    c = rectangle_corners(4.0, 3.0, 0.0, 2.0, 2.0)
    assert hull_distance(a, c) == pytest.approx(math.hypot(2.0, 1.5))
    many = hull_distances(np.array([a, a, a]), np.array([b, c, a]))
    assert many == pytest.approx([hull_distance(a, b), hull_distance(a, c), 0.0])


# ------------------------------------------------------------------ head-on (Rule 14)

N_HO = 160          # 40 s; the other ship starts 40 m ahead, both at 1 m/s


def head_on(psi_deg: np.ndarray) -> RunResult:
    x = track(psi_deg, np.ones(N_HO))
    return make_run(x, {"OV": straight_ship(N_HO, 40.0, 0.0, 180.0, 1.0)})


def test_head_on_starboard_alteration_passes():
    # role at d < 21 m (t = 9.75 s); 20 deg to starboard by t = 13 s, held past the CPA
    v = check_run(head_on(profile(N_HO, (10, 13, 20), (24, 30, 20), (30, 35, 0))))["OV"]
    assert v.situation == "head_on"
    assert [e.role for e in v.episodes] == ["GW"]
    assert applicable(v) == {"clearance": True, "head_on_starboard": True,
                             "head_on_no_port": True, "head_on_port_to_port": True,
                             "rule_8b_apparent": True}
    assert v.passed
    assert v.checks["head_on_starboard"].value == pytest.approx(20.0, abs=0.01)
    assert v.checks["head_on_port_to_port"].value < -45.0
    assert v.checks["crossing_astern"].passed is None        # not applicable


def test_head_on_turn_to_port_fails():
    v = check_run(head_on(profile(N_HO, (10, 13, -20), (24, 30, -20), (30, 35, 0))))["OV"]
    assert v.situation == "head_on"
    assert not v.passed
    assert v.checks["head_on_starboard"].passed is False
    assert v.checks["head_on_no_port"].passed is False
    assert v.checks["head_on_no_port"].value == pytest.approx(20.0, abs=0.01)
    assert v.checks["head_on_port_to_port"].passed is False  # starboard to starboard
    assert v.checks["rule_8b_apparent"].passed is True        # apparent, but the wrong way
    assert v.checks["clearance"].passed is True


def test_head_on_swinging_back_to_port_before_abeam_fails():
    # 20 deg to starboard, then back to 10 deg port of the old course while still closing
    v = check_run(head_on(profile(N_HO, (10, 12, 20), (14, 17, -10), (22, 26, 0))))["OV"]
    assert v.checks["head_on_starboard"].passed is True
    assert v.checks["head_on_no_port"].passed is False
    assert v.checks["head_on_no_port"].value == pytest.approx(10.0, abs=0.01)
    assert "abeam" in v.checks["head_on_no_port"].detail


def test_head_on_turning_back_after_abeam_is_fine():
    # the CPA is at t ~ 20 s: turning back to port after it is not judged
    v = check_run(head_on(profile(N_HO, (10, 13, 20), (21, 22, 20), (22, 28, -10),
                                  (28, 34, 0))))["OV"]
    assert v.checks["head_on_no_port"].passed is True
    assert v.checks["head_on_port_to_port"].passed is True


def test_no_alteration_collides_and_fails_clearance_and_8b():
    v = check_run(head_on(np.zeros(N_HO)))["OV"]
    assert v.checks["clearance"].passed is False
    assert v.checks["clearance"].value == 0.0
    assert v.checks["rule_8b_apparent"].passed is False
    assert v.checks["head_on_starboard"].passed is False


def test_slow_alteration_fails_8b():
    # the same final 20 deg, but reached only 25 s after the role was taken
    slow = profile(N_HO, (10, 35, 20))
    v = check_run(head_on(slow))["OV"]
    assert v.checks["rule_8b_apparent"].passed is False
    assert v.checks["rule_8b_apparent"].value == pytest.approx(0.78, abs=0.02)
    # a speed change of 0.3 m/s inside the window makes it apparent
    x = track(slow, 1.0 - profile(N_HO, (10, 12, 0.3)))
    v = check_run(make_run(x, {"OV": straight_ship(N_HO, 40.0, 0.0, 180.0, 1.0)}))["OV"]
    assert v.checks["rule_8b_apparent"].passed is True
    assert v.checks["rule_8b_apparent"].value == pytest.approx(1.5, abs=0.02)


# ------------------------------------------------------------------ crossing (Rule 15)

N_CR = 240          # 60 s; the other ship from (30, 30) heading west at 1 m/s


def crossing(psi_deg: np.ndarray, speed: np.ndarray) -> RunResult:
    x = track(psi_deg, speed)
    return make_run(x, {"OV": straight_ship(N_CR, 30.0, 30.0, 270.0, 1.0)})


def test_crossing_astern_passes():
    # role at t ~ 15 s; slow to 0.5 m/s and 15 deg to starboard, then back
    v = check_run(crossing(profile(N_CR, (16, 19, 15), (40, 45, 0)),
                           1.0 - profile(N_CR, (16, 19, 0.5), (40, 45, 0.0))))["OV"]
    assert v.situation == "crossing_give_way"
    assert applicable(v) == {"clearance": True, "crossing_astern": True,
                             "rule_8b_apparent": True}
    assert v.checks["crossing_astern"].value < -2.0         # metres astern of its centre


def test_crossing_ahead_fails():
    # speeding up to 2 m/s to cross ahead of the other ship's bow
    v = check_run(crossing(np.zeros(N_CR), 1.0 + profile(N_CR, (16, 18, 1.0))))["OV"]
    assert v.situation == "crossing_give_way"
    assert v.checks["crossing_astern"].passed is False
    assert v.checks["crossing_astern"].value > 5.0
    assert "AHEAD" in v.checks["crossing_astern"].detail
    assert v.checks["clearance"].passed is True              # no contact, still wrong
    assert v.checks["rule_8b_apparent"].passed is True
    assert not v.passed


# ------------------------------------------------------------------ overtaking (Rule 13)

N_OT = 200          # 50 s; the other ship 12 m ahead at 0.5 m/s, same course


def overtaking(psi_deg: np.ndarray) -> RunResult:
    x = track(psi_deg, np.ones(N_OT))
    return make_run(x, {"OV": straight_ship(N_OT, 12.0, 0.0, 0.0, 0.5)})


def test_overtaking_keeping_clear_passes():
    v = check_run(overtaking(profile(N_OT, (1, 4, 20), (12, 16, 0), (30, 34, -20),
                                     (42, 46, 0))))["OV"]
    assert v.situation == "overtaking"
    assert applicable(v) == {"clearance": True, "overtaking_passing_distance": True,
                             "rule_8b_apparent": True}
    assert v.checks["overtaking_passing_distance"].threshold == W


def test_overtaking_too_close_fails_passing_distance():
    # a small side-step (4 deg for ~7 s): centre lines ~0.5 m apart, hulls ~0.2 m
    v = check_run(overtaking(profile(N_OT, (1, 2, 4), (8, 9, 0))))["OV"]
    c = v.checks["overtaking_passing_distance"]
    assert v.checks["clearance"].passed is True
    assert c.passed is False and 0.0 < c.value < W
    assert v.checks["rule_8b_apparent"].passed is False


def test_overtaking_late_alteration_fails_8b():
    # keeping clear, but the alteration starts 12 s after the role was taken
    v = check_run(overtaking(profile(N_OT, (12, 15, 20), (20, 24, 0), (34, 38, -20),
                                     (46, 49, 0))))["OV"]
    assert v.checks["overtaking_passing_distance"].passed is True
    assert v.checks["rule_8b_apparent"].passed is False


# ------------------------------------------------------------------ emergency (Rule 17)

N_PC = 200          # 50 s; a non-compliant ship from (30, -30) heading east at 1 m/s


def port_crossing(psi_deg: np.ndarray, speed: np.ndarray) -> RunResult:
    x = track(psi_deg, speed)
    return make_run(x, {"OV": straight_ship(N_PC, 30.0, -30.0, 90.0, 1.0)})


def test_emergency_slowing_down_passes():
    # EM at d < 10 m (t ~ 23 s): slow to 0.4 m/s, keep the heading
    v = check_run(port_crossing(np.zeros(N_PC), 1.0 - profile(N_PC, (23.5, 26, 0.6))))["OV"]
    assert v.situation == "emergency"
    assert v.situations == ("stand_on", "emergency")
    assert applicable(v) == {"clearance": True, "emergency_no_port_turn": True,
                             "stand_on_course": True, "stand_on_speed": True,
                             "rule_8b_apparent": True}


def test_emergency_turning_to_port_fails():
    v = check_run(port_crossing(-profile(N_PC, (23.5, 26, 25), (40, 45, 0)),
                                np.ones(N_PC)))["OV"]
    assert v.situation == "emergency"
    c = v.checks["emergency_no_port_turn"]
    assert c.passed is False and c.value > 20.0
    assert not v.passed


def test_stand_on_altering_before_the_emergency_fails():
    # a 15 deg starboard turn while still SO (risk from t ~ 15 s, EM from t ~ 23 s)
    v = check_run(port_crossing(profile(N_PC, (17, 19, 15)),
                                1.0 - profile(N_PC, (23.5, 26, 0.6))))["OV"]
    assert v.checks["stand_on_course"].passed is False
    assert v.checks["stand_on_course"].value == pytest.approx(15.0, abs=0.01)
    assert v.checks["stand_on_speed"].passed is True


# ------------------------------------------------------------------ stand-on (Rule 17 a)


def giving_way_ship(n: int) -> np.ndarray:
    """From (30, -30) heading east at 1 m/s; from t = 16 s it turns to starboard
    (to south within 3 s) and passes astern of the ASV, 13 m off."""
    t = np.arange(n) * DT
    psi = np.radians(ramp(t, 16.0, 19.0, 90.0, 180.0))
    rec = np.zeros((n, 4))
    rec[0, :2] = (30.0, -30.0)
    for k in range(1, n):
        rec[k, 0] = rec[k - 1, 0] + DT * math.cos(psi[k - 1])
        rec[k, 1] = rec[k - 1, 1] + DT * math.sin(psi[k - 1])
    rec[:, 2], rec[:, 3] = psi, 1.0
    return rec


def test_stand_on_keeping_course_and_speed_passes():
    x = track(np.zeros(N_PC), np.ones(N_PC))
    v = check_run(make_run(x, {"OV": giving_way_ship(N_PC)}))["OV"]
    assert v.situation == "stand_on"
    assert applicable(v) == {"clearance": True, "stand_on_course": True,
                             "stand_on_speed": True}
    assert v.checks["rule_8b_apparent"].passed is None


def test_stand_on_slowing_down_fails():
    x = track(np.zeros(N_PC), 1.0 - profile(N_PC, (16, 17, 0.4)))
    v = check_run(make_run(x, {"OV": giving_way_ship(N_PC)}))["OV"]
    assert v.situation == "stand_on"
    assert v.checks["stand_on_speed"].passed is False
    assert v.checks["stand_on_speed"].value == pytest.approx(0.4, abs=0.01)
    assert v.checks["stand_on_course"].passed is True


def test_stand_on_leaves_out_rows_spent_giving_way_to_another_ship():
    # the ASV slows down while GW towards "B" (roles given by hand)
    x = track(np.zeros(N_PC), 1.0 - profile(N_PC, (16, 17, 0.4)))
    ships = {"OV": giving_way_ship(N_PC), "B": straight_ship(N_PC, 500.0, 500.0, 0.0, 0.0)}
    roles = fsm_roles(x, {"OV": ships["OV"]})
    roles["B"] = ["GW" if 16.0 <= k * DT <= 30.0 else "SO" for k in range(N_PC)]
    v = check_run(make_run(x, ships, roles))["OV"]
    assert v.checks["stand_on_speed"].passed is True
    assert "left out" in v.checks["stand_on_speed"].detail


# ------------------------------------------------------------------ clearance, no roles


def test_clearance_sees_hulls_passing_through_between_samples():
    # head-on on one line, dt = 1.3 s: the centres jump from 1.3 m apart to -1.3 m
    dt, n = 1.3, 3
    x = np.zeros((n, 6))
    x[:, 0] = [-1.95, -0.65, 0.65]           # ASV northbound at 1 m/s
    x[:, 3] = 1.0
    ov = np.column_stack([[1.95, 0.65, -0.65], np.zeros(n), np.full(n, math.pi), np.ones(n)])
    res = make_run(x, {"OV": ov}, roles={"OV": [""] * n}, dt=dt)
    coarse = check_run(res, ComplianceSettings(clearance_substeps=1))["OV"]
    assert coarse.checks["clearance"].passed is True
    fine = check_run(res)["OV"]
    assert fine.checks["clearance"].passed is False


def test_controller_without_roles_gets_only_clearance():
    x = track(np.zeros(N_HO), np.ones(N_HO))
    ov = straight_ship(N_HO, 40.0, 0.0, 180.0, 1.0)
    v = check_run(make_run(x, {"OV": ov}, roles={"OV": [""] * N_HO}))["OV"]
    assert v.situation == "none"
    assert applicable(v) == {"clearance": False}
    assert set(v.checks) == set(CHECKS)


def test_far_ship_is_none_and_summary_is_json():
    x = track(profile(N_HO, (10, 13, 20), (24, 30, 20), (30, 35, 0)), np.ones(N_HO))
    ships = {"OV": straight_ship(N_HO, 40.0, 0.0, 180.0, 1.0),
             "FAR": straight_ship(N_HO, 0.0, 200.0, 0.0, 1.0)}
    verdicts = check_run(make_run(x, ships))
    assert verdicts["FAR"].situation == "none" and verdicts["FAR"].passed
    s = summary_dict(verdicts)
    text = json.dumps(s)                      # plain JSON: no NaN, no numpy types
    assert "NaN" not in text
    assert s["passed"] is True
    assert s["ships"]["OV"]["situation"] == "head_on"
    assert s["ships"]["OV"]["checks"]["crossing_astern"] == {
        "passed": None, "value": None, "threshold": 0.0, "op": "<", "detail": "not applicable"}
    assert s["ships"]["OV"]["episodes"][0]["role"] == "GW"
    assert "head_on_starboard" in verdict_table(verdicts)


# ------------------------------------------------------------------ one real closed loop


@pytest.fixture(scope="module")
def real_head_on():
    import yaml

    from seaway.scenarios.loader import build_run, validate_mapping
    from seaway.sim.loop import simulate

    # the role windows of these checks need the GW role: without early alteration (which
    # clears the ship before rho_enc, so that the FSM never takes GW)
    raw = yaml.safe_load((ROOT / "scenarios" / "head_on.yaml").read_text())
    raw["planner"].setdefault("constraints", {})["early_alteration"] = False
    sc = validate_mapping(raw)
    r = build_run(sc)
    # 44 s covers the whole encounter (role 19.75-41 s, closest approach at 30 s)
    cfg = dataclasses.replace(r.config, duration_s=44.0)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, cfg)
    return check_run(res)["OV1"]


def test_real_head_on_run(real_head_on):
    """The shipped head-on scenario passes every head-on check (the heading floor of
    Rules 8.b / 14 keeps the bow from swinging to port before the ships are abeam)."""
    v = real_head_on
    assert v.situation == "head_on"
    for key in ("clearance", "head_on_starboard", "head_on_no_port", "head_on_port_to_port",
                "rule_8b_apparent"):
        assert v.checks[key].passed is True, (key, v.checks[key].detail)
