"""The whole-encounter and whole-run checks on hand-built runs, with values derived by
hand from the profiles (docs/colregs.md, "Whole encounters")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic_runs import DT, RHO, make_run, profile, straight_ship, track

from seaway.colregs.compliance import (
    ComplianceSettings,
    check_run,
    evaluate_run,
    evaluation_dict,
    windows,
)
from seaway.colregs.compliance.common import course_over_ground
from seaway.colregs.compliance.manoeuvres import least_variation, most_in_window, reversals

N = 400                     # 100 s at DT
T = np.arange(N) * DT
R_RISK = 2 * RHO + ComplianceSettings().roles.rho_s_m      # rho + rho^i + rho_s


def run_of(psi_deg: np.ndarray, speed: np.ndarray | float = 1.0,
           ships: dict[str, np.ndarray] | None = None, goal: float | None = 99.0):
    speed = np.full(len(psi_deg), speed) if np.isscalar(speed) else speed
    return make_run(track(psi_deg, speed), ships or {}, reached_goal_at=goal)


def head_on_ship(offset_m: float = 0.0) -> dict[str, np.ndarray]:
    """A ship 60 m ahead on a reciprocal course, ``offset_m`` to starboard of the track."""
    return {"OV1": straight_ship(N, 60.0, offset_m, 180.0, 1.0)}


# ------------------------------------------------------------------ windows


def test_window_opens_at_first_risk_and_closes_past_and_clear():
    # straight reciprocal courses 2 m apart: d_CPA = 2 m < R at t_CPA = 30 s <= 60 s, so
    # the risk exists from t = 0; past and clear once opening with d >= R:
    # sqrt((2 (t - 30))^2 + 2^2) >= R  <=>  t >= 30 + sqrt(R^2 - 4) / 2
    res = run_of(np.zeros(N), ships=head_on_ship(2.0))
    (w,) = windows(res, "OV1")
    t_clear = 30.0 + math.sqrt(R_RISK**2 - 4.0) / 2.0
    assert w.situation == "head_on"
    assert w.t_start == 0.0
    assert w.stop == math.ceil(t_clear / DT)           # first row past and clear
    assert T[w.cpa] == pytest.approx(30.0)
    # the FSM takes its role only inside rho_enc = 21 m, at 2 m/s closing 19.5 s later
    (ep,) = check_run(res)["OV1"].episodes
    assert ep.t_start == pytest.approx((60.0 - 21.0) / 2.0, abs=DT)


@pytest.mark.parametrize(("stop_at", "spans"), [(47.0, 1), (60.0, 2)])
def test_a_risk_that_returns_soon_after_clear_continues_the_window(stop_at, spans):
    # the ASV (1 m/s) overtakes a ship 20 m ahead, 2 m to starboard, at 0.5 m/s: CPA at
    # 40 s, clear once 2.6 m ahead (R^2 = 2^2 + 2.6^2), 45.2 s. It then stops: the ship
    # closes again with d_CPA = 2 m. Stopped at 47 s, within 10 s of clear: one window;
    # at 60 s: a second one
    ship = {"OV1": straight_ship(N, 20.0, 2.0, 0.0, 0.5)}
    speed = 1.0 + profile(N, (stop_at, stop_at + DT, -1.0))
    ws = windows(run_of(np.zeros(N), speed, ships=ship), "OV1")
    assert len(ws) == spans
    assert ws[0].situation == "overtaking"
    assert ws[0].t_start == 0.0


def test_no_window_beyond_the_risk_horizon_or_without_risk():
    far = {"OV1": straight_ship(N, 200.0, 0.0, 180.0, 1.0)}        # t_CPA = 100 s at t = 0
    (w,) = windows(run_of(np.zeros(N), ships=far), "OV1")
    assert w.t_start == pytest.approx(100.0 - 60.0, abs=DT)
    wide = {"OV1": straight_ship(N, 60.0, 10.0, 180.0, 1.0)}        # d_CPA = 10 m > R
    assert windows(run_of(np.zeros(N), ships=wide), "OV1") == ()


# ------------------------------------------------------------------ port swing and a clean pass


def _head_on_psi(back_at: float) -> np.ndarray:
    """20 deg to starboard over 5-10 s; back to +5 deg over ``back_at`` + 3 s."""
    return profile(N, (5.0, 10.0, 20.0), (back_at, back_at + 3.0, 5.0))


def test_port_swing_towards_a_head_on_ship_fails_with_its_size():
    # back to +5 deg at 18-21 s, while the ship is still on the port bow (about -27 deg
    # bearing): the heading falls 15 deg from its maximum of 20 deg
    ev = evaluate_run(run_of(_head_on_psi(18.0), ships=head_on_ship()), 1.0)
    c = ev.ships["OV1"].checks
    assert c["no_port_turn_towards"].passed is False
    assert c["no_port_turn_towards"].value == pytest.approx(15.0, abs=1e-6)
    assert c["head_on_starboard"].value == pytest.approx(20.0, abs=1e-6)
    assert c["head_on_port_to_port"].passed is True
    assert not ev.passed


def test_clean_head_on_pass_passes_every_check():
    # the same alteration held until the ship is past and clear (the return at 60 s)
    ev = evaluate_run(run_of(_head_on_psi(60.0), ships=head_on_ship()), 1.0)
    v = ev.ships["OV1"]
    assert v.situation == "head_on"
    assert {k: c.passed for k, c in v.checks.items() if c.passed is not None} == {
        "clearance": True, "head_on_starboard": True, "head_on_port_to_port": True,
        "no_port_turn_towards": True, "rule_8b_apparent": True}
    assert v.checks["no_port_turn_towards"].value == 0.0
    assert v.checks["rule_8b_apparent"].value == pytest.approx(2.0)     # 20 deg / 10 deg
    assert ev.run.passed and ev.passed
    # the dissertation's window ends at abeam: the same run passes there too
    assert check_run(run_of(_head_on_psi(60.0), ships=head_on_ship()))["OV1"].passed


def test_stand_on_judged_from_the_first_risk():
    # a ship from port (heading east at 1 m/s) meets the ASV at (30, 0) at t = 30 s; it
    # starts at (30, -30). The ASV alters 8 deg to starboard at 8-10 s, while
    # the ships are 34 m apart: outside rho_enc, so no FSM role yet, but a stand-on duty
    ship = {"OV1": straight_ship(N, 30.0, -30.0, 90.0, 1.0)}
    psi = profile(N, (8.0, 10.0, 8.0))
    ev = evaluate_run(run_of(psi, ships=ship), 1.0)
    v = ev.ships["OV1"]
    assert v.situation == "crossing_stand_on"
    assert v.checks["stand_on_course"].passed is False
    assert v.checks["stand_on_course"].value == pytest.approx(8.0)
    kept = evaluate_run(run_of(np.zeros(N), ships=ship), 1.0).ships["OV1"]
    assert kept.checks["stand_on_course"].passed is True
    assert kept.checks["stand_on_course"].value == 0.0
    # straight on, the two collide: the emergency starts inside rho_emg = 10 m
    w = kept.windows[0]
    assert w.t_emergency == pytest.approx(30.0 - 10.0 / math.sqrt(2.0), abs=DT)


def test_a_turned_bow_without_a_course_change_is_no_alteration():
    # the clean head-on pass, but the hull crabs: the bow turns 20 deg to starboard while
    # the sway v = -u tan(20 deg) keeps the track, and so the course, on 0 deg
    psi = _head_on_psi(60.0)
    res = run_of(psi, ships=head_on_ship())
    res.x[:, 4] = -res.x[:, 3] * np.tan(np.radians(psi))
    res.x[:, :2] = track(np.zeros(N), np.ones(N))[:, :2]
    assert course_over_ground(res.x) == pytest.approx(np.zeros(N), abs=1e-9)
    c = evaluate_run(res, 1.0).ships["OV1"].checks
    assert c["head_on_starboard"].passed is False
    assert c["head_on_starboard"].value == pytest.approx(0.0, abs=1e-9)
    assert c["rule_8b_apparent"].passed is False


def test_course_over_ground_adds_the_drift_angle_only_when_going_ahead():
    x = np.zeros((4, 6))
    x[:, 2] = np.radians([10.0, 179.0, -179.0, -179.0])
    x[:, 3] = [1.0, 1.0, 0.01, -0.5]
    x[:, 4] = [1.0, 0.0, 0.05, 0.0]     # 45 deg of drift; none; too slow; astern
    assert course_over_ground(x) == pytest.approx([55.0, 179.0, 181.0, 181.0])


# ------------------------------------------------------------------ the run as a whole


def test_round_turn_to_port():
    # a full turn to port over 20-60 s: the heading leaves the path tangent by 360 deg
    psi = profile(N, (20.0, 60.0, -360.0))
    ev = evaluate_run(run_of(psi), 1.0)
    c = ev.run.checks["round_turn"]
    assert c.passed is False
    assert c.value == pytest.approx(360.0, abs=1.0)
    straight = evaluate_run(run_of(np.zeros(N)), 1.0).run.checks["round_turn"]
    assert straight.passed is True and straight.value == 0.0


def test_heading_chatter_counts_reversals_per_minute():
    # +-6 deg triangle, legs of 5 s: turning points at 5, 10, ..., 55 s, all 11 within
    # one minute; swings of 12 deg >= 4 deg
    legs = [(5.0 * i, 5.0 * (i + 1), 6.0 if i % 2 == 0 else -6.0) for i in range(12)]
    psi = profile(N, *legs)
    c = evaluate_run(run_of(psi), 1.0).run.checks["heading_chatter"]
    assert c.value == 11 and c.passed is False
    # +-1.5 deg: swings of 3 deg < 4 deg, no reversal counted
    small = profile(N, *[(a, b, v / 4) for a, b, v in legs])
    assert evaluate_run(run_of(small), 1.0).run.checks["heading_chatter"].value == 0


def test_speed_chatter():
    # speed 1 +- 0.08 m/s, legs of 5 s: swings of 0.16 m/s >= 0.1 of the reference speed,
    # but the first leg rises only 0.08: the turn at 5 s follows no full swing, and the
    # reversals are those at 10, 15, ..., 55 s
    legs = [(5.0 * i, 5.0 * (i + 1), 0.08 if i % 2 == 0 else -0.08) for i in range(12)]
    speed = 1.0 + profile(N, *legs)
    c = evaluate_run(run_of(np.zeros(N), speed), 1.0).run.checks["speed_chatter"]
    assert c.value == 10 and c.passed is False


def test_stall_behind_a_ship_and_goal_not_reached():
    # 0.6 m/s for 100 s on a straight path: mean progress 0.6 of the reference in every
    # minute, 60 m of the 100 m path
    ev = evaluate_run(run_of(np.zeros(N), 0.6, goal=None), 1.0)
    assert ev.run.checks["progress"].value == pytest.approx(0.6, abs=1e-6)
    assert ev.run.checks["progress"].passed is False
    assert ev.run.checks["goal_reached"].passed is False
    clean = evaluate_run(run_of(np.zeros(N), 1.0), 1.0)
    assert clean.run.checks["progress"].value == pytest.approx(1.0, abs=1e-6)
    assert clean.run.metrics["time_lost_s"] == pytest.approx(99.0 - 98.0)   # (100 - 2) / 1


def test_json_form_is_complete():
    ev = evaluate_run(run_of(_head_on_psi(18.0), ships=head_on_ship()), 1.0)
    d = evaluation_dict(ev)
    assert d["passed"] is False
    assert d["ships"]["OV1"]["checks"]["no_port_turn_towards"]["value"] == pytest.approx(15.0)
    assert d["ships"]["OV1"]["windows"][0]["situation"] == "head_on"
    assert set(d["run"]["checks"]) == {"round_turn", "heading_chatter", "speed_chatter",
                                       "progress", "goal_reached"}


# ------------------------------------------------------------------ helpers


def test_reversals_zigzag_and_window_count():
    v = np.array([0, 5, 1, 6, 0, 3, -2.0])
    # turning points with swings >= 4 on both sides: 5 (up 5, down 4), 1 (down 4, up 5),
    # 6 (up 5, down 6), 0 at index 4 (down 6, then up only 3 before -2: not a turn)
    assert list(reversals(v, 4.0)) == [1, 2, 3]
    assert most_in_window(np.array([0.0, 10, 59.9, 60, 61]), 60.0) == (4, 10.0)
    assert least_variation(np.array([0.0, 20, 5, 20, 0])) == pytest.approx(40.0)
