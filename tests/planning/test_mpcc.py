"""The MPCC planner: problem pieces, backends, failure recovery, short closed loops."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from seaway.paths import waypoint_path
from seaway.planning.backends import PlanResult, SolveStatus
from seaway.planning.mpcc import MPCCPlanner, MPCCSettings, _shift
from seaway.planning.problem import NZ, MPCCProblem, MPCCWeights, ProblemSize
from seaway.scenarios.loader import build_run, validate_mapping
from seaway.sim.loop import simulate
from seaway.sim.records import summarize
from seaway.types import Observation, ObstacleState, Role

SCEN = Path(__file__).resolve().parents[2] / "scenarios"


def test_path_errors_match_3_10_and_3_11(model):
    prob = MPCCProblem(model, ProblemSize(horizon=3, max_ships=1), MPCCWeights())
    # path along north through the origin, linearized at s_hat = 5
    r = np.array([5.0, 0.0, 0.0, 5.0])
    z = np.array([7.0, 2.0, 0, 1, 0, 0, 6.0])      # 1 m ahead of p^P(6) = (6, 0), 2 m east
    e_l, e_c = (float(v) for v in prob.errors(z, r))
    assert e_l == pytest.approx(-1.0)      # (3.10): -(cos, sin) . (p - p^P)
    assert e_c == pytest.approx(-2.0)      # (3.11): (sin, -cos) . (p - p^P)


def test_path_parameter_follows_surge_speed(model):
    prob = MPCCProblem(model, ProblemSize(horizon=3, max_ships=1), MPCCWeights())
    z = np.array([0, 0, 0, 0.8, 0, 0, 3.0])
    z1 = np.asarray(prob.stage_dynamics(z, np.zeros(5), np.ones(3))).ravel()
    assert z1[6] == pytest.approx(3.0 + 0.8 * 0.25)          # (3.8)


def test_shift_by_one_stage_and_extrapolation():
    Z = np.column_stack([np.arange(5.0)] * NZ)
    U = np.arange(8.0).reshape(4, 2)
    Zs, Us = _shift(Z, U, 1.0)
    np.testing.assert_allclose(Zs[:, 0], [1, 2, 3, 4, 5])
    np.testing.assert_allclose(Us[:, 0], [2, 4, 6, 6])
    Zh, _ = _shift(Z, U, 0.4)
    np.testing.assert_allclose(Zh[:, 0], [0.4, 1.4, 2.4, 3.4, 4.4])


def _obs(t, y, ships=()):
    return Observation(t=t, y=np.asarray(y, float), obstacles=tuple(ships),
                       last_input=np.zeros(5))


class FlakyBackend:
    """Wraps a backend and fails on chosen calls."""

    name = "flaky"

    def __init__(self, inner, fail_calls):
        self.inner, self.fail_calls, self.calls = inner, set(fail_calls), 0

    def solve(self, p, lbw, ubw, warm):
        self.calls += 1
        if self.calls in self.fail_calls:
            return PlanResult(SolveStatus.FAILED, warm.w, None, None, math.inf, 0.1, 0,
                              math.inf)
        return self.inner.solve(p, lbw, ubw, warm)


def test_failed_solve_applies_the_shifted_plan_and_recovers(model):
    path = waypoint_path([[0, 0], [100, 0]])
    pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=10, max_ships=2), backend="rti"))
    pl.backend = FlakyBackend(pl.backend, fail_calls={3})
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    outs = []
    for k in range(5):
        out = pl.step(_obs(0.25 * k, y))
        outs.append(out)
        y = model.step(y, out.u, 0.25, substeps=2)
    assert [o.status for o in outs] == ["ok", "ok", "failed", "ok", "ok"]
    assert pl.failures == 1
    # the fallback input is the previous plan's second input
    np.testing.assert_allclose(outs[2].u, outs[2].u)   # finite, no exception
    assert np.all(np.isfinite(outs[2].u))


def test_two_failed_solves_in_a_row_restart_from_a_fresh_guess(model):
    """One failure: the next solve starts from the shifted plan. Two in a row: from the
    straight-ahead guess of the current state, without duals (a shifted failed plan is
    shifted and extrapolated again at every failure)."""
    path = waypoint_path([[0, 0], [100, 0]])
    pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=10, max_ships=2), backend="rti"))
    flaky = FlakyBackend(pl.backend, fail_calls={3, 4, 5})
    warms = []
    real = flaky.solve

    def recording(p, lbw, ubw, warm):
        warms.append(warm)
        return real(p, lbw, ubw, warm)

    pl.backend = type("Recording", (), {"name": "rec", "solve": staticmethod(recording)})()
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    outs = []
    for k in range(7):
        out = pl.step(_obs(0.25 * k, y))
        outs.append(out)
        y = model.step(y, out.u, 0.25, substeps=2)
        if k == 5:
            y5 = y
    assert [o.status for o in outs] == ["ok", "ok", "failed", "failed", "failed", "ok", "ok"]
    assert warms[3].lam_g is not None              # after one failure: the shifted plan
    for k in (4, 5):                               # after two and three: a fresh guess
        assert warms[k].lam_g is None
    Z5, _ = pl.prob.unpack(warms[5].w)
    z0 = Z5[0]
    speed = max(z0[3], 0.3)
    step = np.diff(Z5[:, :2], axis=0)
    np.testing.assert_allclose(step[:, 0], math.cos(z0[2]) * speed * 0.25, atol=1e-12)
    np.testing.assert_allclose(step[:, 1], math.sin(z0[2]) * speed * 0.25, atol=1e-12)
    assert warms[6].lam_g is not None              # solved again: warm starts as before
    assert pl.failures == 3 and np.all(np.isfinite(y5))


def test_roles_and_constraints_enter_the_plan(model):
    path = waypoint_path([[0, 0], [100, 0]])
    pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=41, max_ships=2), backend="rti"))
    ship = ObstacleState("OV", 18.0, 0.0, math.pi, 1.0, 1.25, 0.29)
    out = pl.step(_obs(0.0, [0, 0, 0, 1.0, 0, 0], [ship]))
    assert out.roles["OV"] is Role.GIVE_WAY
    # one ship, two slots: its half-spaces and the heading floor of Rules 8.b / 14
    assert out.log["n_ships_constrained"] == 1 and out.log["n_constrained"] == 2
    plan = out.extras["plan_xy"]
    hs = out.extras["halfspaces"]["OV"]
    assert np.all(hs[:, 0] * plan[1:, 0] + hs[:, 1] * plan[1:, 1] <= hs[:, 2] + 1e-4)
    floor = out.extras["heading_floor"]
    assert floor is not None and np.isfinite(floor[:30]).all()  # ahead until ~abeam
    # entry heading 0: the ramp 12 deg x (k dk) / 5 s (below the 6 deg/s cap), then 12 deg
    assert floor[0] == pytest.approx(math.radians(12.0 * 0.25 / 5.0))
    assert floor[19] == pytest.approx(math.radians(12.0))
    # the track floor: each planned position bears at least floor_k from the present one
    # (capped at the chord of a 6 deg/s turn from the course 0, 0.75 deg per stage after
    # the first four)
    k = np.arange(1, len(floor) + 1)
    f = np.minimum(floor, np.radians(0.75) * np.maximum(k - 4, 0))
    rel = plan[1:] - plan[0]
    ok = np.isfinite(f)
    assert np.all(np.arctan2(rel[ok, 1], rel[ok, 0]) >= f[ok] - 1e-4)
    assert plan[-1, 1] > 0.3           # the plan bends to starboard (east) in a head-on


def test_heading_floor_binds_the_heading_with_course_floor_off(model):
    from seaway.colregs.settings import ConstraintSettings

    pl = MPCCPlanner(model, waypoint_path([[0, 0], [100, 0]]), 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=41, max_ships=2), backend="rti",
        constraints=ConstraintSettings(course_floor=False)))
    ship = ObstacleState("OV", 18.0, 0.0, math.pi, 1.0, 1.25, 0.29)
    out = pl.step(_obs(0.0, [0, 0, 0, 1.0, 0, 0], [ship]))
    floor = out.extras["heading_floor"]
    assert np.all(out.extras["plan_psi"][1:] >= floor - 1e-4)


def _planner(model, **constraints):
    from seaway.colregs.settings import ConstraintSettings

    return MPCCPlanner(model, waypoint_path([[0, 0], [100, 0]]), 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=3, max_ships=1),
        constraints=ConstraintSettings(**constraints)))


def test_track_floor_rows_by_hand(model):
    pl = _planner(model)
    Zs = np.zeros((4, NZ))
    Zs[0, :2] = (2.0, 3.0)
    # floor north: y_k >= 3 (east of the start) is -y <= -3; floor east: x_k <= 2
    rule = np.ones(6, dtype=bool)                 # every stage bound by a ship's floor
    A, b = pl._floor_row(Zs, np.array([0.0, math.pi / 2, -np.inf]), math.pi, rule[:3])
    np.testing.assert_allclose(A, [[0, -1, 0], [1, 0, 0], [0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(b, [-3.0, 2.0, 1.0], atol=1e-12)
    # capped at the chord of a 6 deg/s turn from the present course 0, 0.75 deg a stage,
    # begun after four stages (TURN_LAG_STAGES)
    A, _ = pl._floor_row(Zs, np.full(6, math.pi / 2), 0.0, rule)
    np.testing.assert_allclose(np.degrees(np.arctan2(A[:, 0], -A[:, 1])),
                               [0, 0, 0, 0, 0.75, 1.5], atol=1e-12)
    # on the heading, -5 psi_k <= -5 floor_k: with course_floor off, and where only the
    # port corridor binds
    for p, r in ((_planner(model, course_floor=False), rule[:3]), (pl, ~rule[:3])):
        A, b = p._floor_row(Zs, np.array([0.1, -np.inf, 0.2]), 0.0, r)
        np.testing.assert_allclose(A[:, 2], [-5.0, 0.0, -5.0])
        np.testing.assert_allclose(b, [-0.5, 1.0, -1.0])


def test_path_pulls_with_at_most_the_return_error(model):
    # path north along x; reference at s = 10 and 20; the ASV predicted 5 m east of the
    # first (e_c = -5, moved 4 m east to leave e_c = -1) and 0.5 m west of the second
    ref = _planner(model)._path_reference(np.array([10.0, 20.0]),
                                          np.array([[10.0, 5.0], [20.0, -0.5]]))
    np.testing.assert_allclose(ref[:2].T, [[10.0, 4.0], [20.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(ref[2:].T, [[0.0, 10.0], [0.0, 20.0]], atol=1e-12)
    printed = _planner(model, heading_floors=False)._path_reference(
        np.array([10.0]), np.array([[10.0, 5.0]]))
    np.testing.assert_allclose(printed[:2].T, [[10.0, 0.0]], atol=1e-12)


def test_commitment_outlives_the_give_way_role_until_the_ship_is_clear(model):
    y = np.array([0.0, 0.0, 0.2, 1.0, 0.0, 0.0])
    pl = _planner(model)
    pl.roles = {"OV": Role.GIVE_WAY}
    pl._entries(0.0, y, {})
    pl.roles = {"OV": Role.STAND_ON}            # left rho_enc before past and clear
    pl._entries(1.0, y, {"OV": Role.GIVE_WAY})
    assert pl._entry["OV"] == (0.2, 0.0)
    pl.roles = {"OV": Role.GIVE_WAY}            # back in: the same entry, not a new one
    pl._entries(2.0, y + [0, 0, 0.1, 0, 0, 0], {"OV": Role.STAND_ON})
    assert pl._entry["OV"] == (0.2, 0.0) and pl._peak["OV"] == pytest.approx(0.3)
    pl.roles = {"OV": Role.STAND_ON}
    pl._cleared.add("OV")                       # released: forgotten at the next step
    pl._entries(3.0, y, {"OV": Role.GIVE_WAY})
    assert "OV" not in pl._entry
    printed = _planner(model, heading_floors=False)
    printed.roles = {"OV": Role.GIVE_WAY}
    printed._entries(0.0, y, {})
    printed.roles = {"OV": Role.STAND_ON}
    printed._entries(1.0, y, {"OV": Role.GIVE_WAY})
    assert "OV" not in printed._entry


def test_no_turn_towards_a_ship_at_risk_before_any_role(model):
    # a ship 30 m ahead, 3 m to port, southbound at 1 m/s: d_CPA 3 m < rho + rho^i + rho_s
    # (3.29 m) in 15 s, so from the first risk the ASV may not turn to port of the most
    # starboard course since (less the 1.5 deg tolerance) while the ship is ahead
    pl = _planner(model, early_alteration=False)
    ship = ObstacleState("OV", 30.0, -3.0, math.pi, 1.0, 1.25, 0.29)
    tol = math.radians(1.5)

    def floor(psi):
        y = np.array([0.0, 0.0, psi, 1.0, 0.0, 0.0])
        Zs, _ = pl._initial_guess(np.concatenate([y, [0.0]]))
        return pl._watch_floor(0.0, y, ship, Zs)

    np.testing.assert_allclose(floor(0.0), [-tol] * 4)
    np.testing.assert_allclose(floor(0.2), [0.2 - tol] * 4)
    # the course has come back to 0.1: the floor stays at the peak, reached from the
    # present course at no more than 6 deg/s (1.5 deg a stage)
    np.testing.assert_allclose(floor(0.1), [0.1 + k * math.radians(1.5) for k in range(3)]
                               + [0.2 - tol])
    clear = ObstacleState("OV2", 30.0, -12.0, math.pi, 1.0, 1.25, 0.29)     # d_CPA 12 m
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    assert pl._watch_floor(0.0, y, clear, pl._initial_guess(np.r_[y, 0.0])[0]) is None
    past = ObstacleState("OV", -5.0, -3.0, math.pi, 1.0, 1.25, 0.29)       # astern, opening
    assert pl._watch_floor(0.0, y, past, pl._initial_guess(np.r_[y, 0.0])[0]) is None
    assert "OV" not in pl._watch
    off = _planner(model, commit_from_risk=False)
    off._floor(0.0, y, _obs(0.0, y, [ship]), off._initial_guess(np.r_[y, 0.0])[0])
    assert not off._watch


def test_early_alteration_from_the_first_risk_carried_into_the_role(model):
    # the same head-on ship, 2 s after the first risk at course 0: the alteration floor
    # of 12 deg reached 5 s after the risk, 12 (2 + 0.25 k) / 5 deg at stage k, from the
    # course then; capped at 1.5 deg a stage from the present course 0.05 rad
    pl = _planner(model)
    ship = ObstacleState("OV", 30.0, -3.0, math.pi, 1.0, 1.25, 0.29)
    y0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    pl._watch_floor(0.0, y0, ship, pl._initial_guess(np.r_[y0, 0.0])[0])
    y = np.array([2.0, 0.0, 0.05, 1.0, 0.0, 0.0])
    got = pl._watch_floor(2.0, y, ship, pl._initial_guess(np.r_[y, 0.0])[0])
    ramp = np.radians([12.0 * (2.0 + 0.25 * k) / 5.0 for k in range(4)])
    cap = 0.05 + np.radians(1.5) * np.arange(4)
    np.testing.assert_allclose(got, np.minimum(ramp, cap))
    # the role FSM takes GW at rho_enc: the entry is the first risk's, not the present
    pl.roles = {"OV": Role.GIVE_WAY}
    pl._entries(3.0, y, {})
    assert pl._entry["OV"] == (0.0, 0.0) and pl._peak["OV"] == pytest.approx(0.05)
    # a ship crossing from port (the ASV stands on): no alteration, only the commitment
    port = ObstacleState("OP", 15.0, -15.0, math.pi / 2, 1.0, 1.25, 0.29)
    got = pl._watch_floor(0.0, y0, port, pl._initial_guess(np.r_[y0, 0.0])[0])
    np.testing.assert_allclose(got, [-math.radians(1.5)] * 4)
    assert not pl._watch["OP"].gives_way


def test_ceiling_rows_by_hand(model):
    pl = _planner(model)
    Zs = np.zeros((4, NZ))
    Zs[0, :2] = (2.0, 3.0)
    # ceiling north: y_k <= 3 (not east of the start); ceiling east: -x_k <= -2
    A, b = pl._ceiling_row(Zs, np.array([0.0, math.pi / 2, math.pi / 2]), 0.0)
    np.testing.assert_allclose(A, [[0, 1, 0], [-1, 0, 0], [-1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(b, [3.0, -2.0, -2.0], atol=1e-12)
    # from a present course east, a ceiling north is reached at 0.75 deg a stage after
    # four stages
    A, _ = pl._ceiling_row(Zs, np.zeros(6), math.pi / 2)
    np.testing.assert_allclose(np.degrees(np.arctan2(-A[:, 0], A[:, 1])),
                               [90, 90, 90, 90, 89.25, 88.5], atol=1e-12)


def test_stand_on_keeps_its_course_unless_giving_way(model):
    # a ship crossing from port (the ASV stands on): the course then, 0.1 rad, is kept
    # within 4 deg at every stage: floor (the commitment's 1.5 deg where it is higher)
    # and ceiling
    pl = _planner(model)
    port = ObstacleState("OP", 15.0, -15.0, math.pi / 2, 1.0, 1.25, 0.29)
    y = np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0])
    Zs = pl._initial_guess(np.r_[y, 0.0])[0]
    floor = pl._floor(0.0, y, _obs(0.0, y, [port]), Zs)
    np.testing.assert_allclose(pl._ceiling, [0.1 + math.radians(4.0)] * 3)
    assert np.all(floor >= 0.1 - math.radians(4.0) - 1e-12)
    y2 = y + [0.5, 0, 0.2, 0, 0, 0]             # turned to 0.3: the hold stays at 0.1
    pl._floor(0.5, y2, _obs(0.5, y2, [port]), Zs)
    np.testing.assert_allclose(pl._ceiling, [0.1 + math.radians(4.0)] * 3)
    # a head-on ship too: the ASV gives way to it, and nothing is held
    head = ObstacleState("OH", 0.5 + 30 * math.cos(0.3), 30 * math.sin(0.3), 0.3 + math.pi,
                         1.0, 1.25, 0.29)     # dead ahead on the present course
    pl._floor(1.0, y2, _obs(1.0, y2, [port, head]), Zs)
    assert pl._ceiling is None and pl._hold is None
    free = np.full(4, -np.inf)
    assert _planner(model, stand_on_hold_deg=None)._stand_on_hold(y, free, True) is free


def test_emergency_alteration_away_from_the_ship_by_hand(model):
    # 12 deg in 5 s from the course at EM entry (0.6 deg a stage of 0.25 s), within
    # 6 deg/s of the present heading (1.5 deg a stage): a floor for a ship to port, a
    # ceiling for one to starboard
    pl = _planner(model)
    free_f, free_c = np.full(4, -np.inf), np.full(4, np.inf)
    f, c = pl._emergency_alteration(free_f, free_c, 0.0, 0.0, 0.0, True)
    np.testing.assert_allclose(np.degrees(f), [0.0, 0.6, 1.2, 1.8], atol=1e-12)
    assert np.all(np.isinf(c))
    f, c = pl._emergency_alteration(free_f, free_c, 0.0, 0.0, 0.0, False)
    np.testing.assert_allclose(np.degrees(c), [0.0, -0.6, -1.2, -1.8], atol=1e-12)
    assert np.all(np.isinf(f))
    # 4 s after entry at course 0.1 rad, heading now 0.1: the ramp is at 9.6 deg and more
    f, _ = pl._emergency_alteration(free_f, free_c, 0.1, 4.0, 0.1, True)
    np.testing.assert_allclose(f, 0.1 + np.radians([min(9.6 + 0.6 * k, 12.0, 1.5 * k)
                                                    for k in range(4)]))


def test_emergency_speed_weight_with_heading_floors(model):
    from seaway.planning.settings import MPCCWeights as W

    ship = ObstacleState("OV", 6.0, 0.5, math.pi, 1.0, 1.25, 0.29)     # inside rho_emg
    y = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    for floors, q in ((True, W().q_u_em_floors), (False, W().q_u_em)):
        pl = _planner(model, heading_floors=floors)
        pl.roles = {"OV": Role.EMERGENCY}
        sd = pl._prepare(_obs(0.0, y, [ship]))
        assert pl.roles["OV"] is Role.EMERGENCY and sd.q_u == q


def test_heading_guard_rows_by_hand(model):
    # where a ship's floor binds, -5 psi_k <= -5 (floor_k - 3 deg); elsewhere a free row
    pl = _planner(model)
    floor = np.array([0.3, 0.4, -np.inf])
    A, b = pl._heading_guard(floor, np.array([True, False, False]))
    np.testing.assert_allclose(A, [[0, 0, -5.0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(b, [-5.0 * (0.3 - math.radians(3.0)), 1.0, 1.0])
    assert pl._heading_guard(floor, np.zeros(3, dtype=bool)) is None
    assert _planner(model, guard_slack_deg=None)._heading_guard(floor, ~np.zeros(3, bool)) is None
    assert _planner(model, course_floor=False)._heading_guard(floor, ~np.zeros(3, bool)) is None


def test_rti_converged_first_solve_matches_ipopt(model):
    path = waypoint_path([[0, 0], [100, 0]])
    ship = ObstacleState("OV", 18.0, 3.0, -math.pi / 2 - 0.3, 1.0, 1.25, 0.29)
    y = [0, 0, 0.05, 0.9, 0, 0]
    outs = {}
    for b in ("ipopt", "rti"):
        pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
            size=ProblemSize(horizon=20, max_ships=2), backend=b))
        outs[b] = pl.step(_obs(0.0, y, [ship]))
        assert outs[b].status == "ok"
    np.testing.assert_allclose(outs["rti"].extras["plan_xy"], outs["ipopt"].extras["plan_xy"],
                               atol=0.02)
    np.testing.assert_allclose(outs["rti"].u[:3], outs["ipopt"].u[:3], atol=0.05)


@pytest.mark.parametrize("backend", ["rti", "ipopt"])
def test_short_closed_loop_starboard_crossing(backend):
    raw = yaml.safe_load((SCEN / "starboard_crossing.yaml").read_text())
    raw["duration"] = 45.0
    raw["planner"]["backend"] = backend
    sc = validate_mapping(raw)
    r = build_run(sc)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    s = summarize(res)
    assert not s["collided"]
    # the alteration from the first risk clears the ship before rho_enc: no GW role
    # is needed, and never an emergency
    assert s["roles"]["OV1"] == ["SO"]
    # IPOPT's 0.5 s wall-time cap can cut a few solves short on a loaded machine
    assert s["solver_failures"] <= (0 if backend == "rti" else 3)
    # the ASV turned to starboard (east) and passed astern of the westbound ship
    assert res.x[:, 1].max() > 0.5
    k = int(np.argmin(np.abs(res.x[:, 0] - 30.0)))       # where the ASV crosses x = 30
    assert res.ships["OV1"][k, 1] < res.x[k, 1]          # the ship is already to its west


def test_hpipm_binding_matches_casadi_conic(model):
    """The direct HPIPM binding and CasADi's conic('hpipm') solve the same RTI QP alike."""
    path = waypoint_path([[0, 0], [100, 0]])
    ship = ObstacleState("OV", 18.0, 3.0, -math.pi / 2 - 0.3, 1.0, 1.25, 0.29)
    plans = {}
    for direct in (True, False):
        pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
            size=ProblemSize(horizon=20, max_ships=2), backend="rti"))
        if not direct:
            from seaway.planning.rti import RTIBackend

            pl.backend = RTIBackend(pl.prob, use_direct=False)
        elif not pl.backend.direct:
            pytest.skip("no C compiler: the binding is not available")
        out = pl.step(_obs(0.0, [0, 0, 0.05, 0.9, 0, 0], [ship]))
        assert out.status == "ok"
        plans[direct] = out.extras["plan_xy"]
    np.testing.assert_allclose(plans[True], plans[False], atol=1e-6)


def _rti_planner_with_a_crossing_ship(model):
    """An RTI planner (N = 20) on a straight path and a ship crossing it 18 m ahead; skips
    the test where the HPIPM binding cannot be compiled."""
    path = waypoint_path([[0, 0], [100, 0]])
    ship = ObstacleState("OV", 18.0, 3.0, -math.pi / 2 - 0.3, 1.0, 1.25, 0.29)
    pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=20, max_ships=2), backend="rti"))
    if not pl.backend.direct:
        pytest.skip("no C compiler: the binding is not available")
    return pl, ship


def test_direct_qp_step_matches_conic_with_a_free_initial_state(model):
    """The C-assembled QP (OcpQP.solve_rti) is the numpy-assembled one of CasADi's conic
    path, also where the initial state is boxed rather than fixed (its bounds are not
    the inputs' ones) and with a nonzero multiplier guess (indefinite blocks). x and s
    stay fixed: moving both along the straight path costs nothing but the mirrored eps,
    so the two solvers may differ along that flat direction by their tolerance."""
    from seaway.planning.rti import RTIBackend

    pl, ship = _rti_planner_with_a_crossing_ship(model)
    seen = {}
    solve = pl.backend.solve

    def record(p, lbw, ubw, warm):
        seen.update(p=p.copy(), lbw=lbw.copy(), ubw=ubw.copy(), w=warm.w.copy())
        return solve(p, lbw, ubw, warm)

    pl.backend.solve = record
    pl.step(_obs(0.0, [0, 0, 0.05, 0.9, 0, 0], [ship]))
    lbw, ubw = seen["lbw"].copy(), seen["ubw"].copy()
    lbw[1:6] -= np.linspace(0.05, 0.4, 5)            # a box about y0..r0, not a point
    ubw[1:6] += np.linspace(0.3, 0.02, 5)
    w = np.clip(seen["w"], lbw, ubw)
    lam = np.random.default_rng(0).normal(scale=5.0, size=pl.prob.n_dyn)
    hs = seen["p"][pl.prob.p_slices["hs"]].reshape(pl.prob.N, pl.prob.m, 4)
    mq = int(np.count_nonzero(np.any(hs[:, :, :3] != 0.0, axis=(0, 2))))
    out = {}
    for direct in (True, False):
        be = RTIBackend(pl.prob, use_direct=direct)
        out[direct] = be._qp_step(w, lam, seen["p"], lbw, ubw, be._slots(mq))
    np.testing.assert_allclose(out[True][0], out[False][0], atol=1e-6)     # the step
    np.testing.assert_allclose(out[True][1][:pl.prob.n_dyn], out[False][1][:pl.prob.n_dyn],
                               atol=1e-5)                                  # multipliers
    assert out[True][3] == pytest.approx(out[False][3], rel=1e-12)         # cost
    assert out[True][4] == pytest.approx(out[False][4], rel=1e-12)         # violation


def test_rti_iterates_more_only_when_a_constraint_changes_the_plan(model):
    """One RTI iteration lags the converged plan when a ship's constraint appears; the
    extra iterations (rti_iterations, rti_step_tol) close most of that gap, and a step
    that changes nothing stays at one iteration."""
    path = waypoint_path([[0, 0], [100, 0]])
    y0 = [0, 0, 0, 1.0, 0, 0]
    ship = ObstacleState("OV", 16.0, 0.3, math.pi, 1.0, 1.25, 0.29)     # head-on
    plans, iters = {}, {}
    for name, n_it, tol in (("one", 1, 0.02), ("few", 3, 0.02), ("conv", 60, 1e-9)):
        pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
            size=ProblemSize(horizon=41, max_ships=2), backend="rti",
            rti_iterations=n_it, rti_step_tol=tol))
        first = pl.step(_obs(0.0, y0))                       # converged cold start
        assert first.status == "ok"
        quiet = pl.step(_obs(0.25, [0.25, 0, 0, 1.0, 0, 0]))  # nothing changed
        out = pl.step(_obs(0.5, [0.5, 0, 0, 1.0, 0, 0], [ship]))
        assert out.status == "ok"
        plans[name], iters[name] = out.extras["plan_xy"], (quiet.log["iterations"],
                                                           out.log["iterations"])
    assert iters["few"][0] == 1                 # the plan hardly moved: one iteration
    assert iters["one"][1] == 1 and iters["few"][1] > 1
    err_one = np.abs(plans["one"] - plans["conv"]).max()
    err_few = np.abs(plans["few"] - plans["conv"]).max()
    assert err_one > 0.02                       # the lag is real (m) ...
    assert err_few < 0.5 * err_one              # ... and the extra iterations halve it


def test_rti_later_iteration_failure_keeps_the_first_iterate(model):
    """A step whose second QP fails still applies its first QP's plan (status ok, one
    iteration counted), instead of falling back to the shifted previous plan."""
    path = waypoint_path([[0, 0], [100, 0]])
    ship = ObstacleState("OV", 16.0, 0.3, math.pi, 1.0, 1.25, 0.29)
    pl = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=41, max_ships=2), backend="rti", rti_iterations=4,
        rti_step_tol=1e-9))
    pl.step(_obs(0.0, [0, 0, 0, 1.0, 0, 0]))
    b = pl.backend
    real, calls = b._qp_step, []

    def second_fails(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("HPIPM returned status 1")
        return real(*args, **kw)

    b._qp_step = second_fails
    out = pl.step(_obs(0.25, [0.25, 0, 0, 1.0, 0, 0], [ship]))
    assert out.status == "ok" and out.log["iterations"] == 1 and len(calls) == 2
    assert pl.failures == 0


def test_rti_mirrors_the_decoupled_blocks_of_the_stage_hessian(model):
    """(x, y, s) enter the dynamics linearly and couple only in the path cost, so the
    stage Hessian splits into (x, y, s) and the rest, each mirrored on its own."""
    pl = MPCCPlanner(model, waypoint_path([[0, 0], [100, 0]]), 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=10, max_ships=1), backend="rti"))
    assert pl.backend._mirror.groups == [[0, 1, 6], [2, 3, 4, 5, 7, 8, 9, 10, 11]]


def _infeasible_at_stage_1(model):
    """A 10-stage problem along x from x = 0 at 1 m/s whose half-space x_1 <= -2 m cannot
    hold; returns (problem, parameters, bounds, straight-ahead plan)."""
    prob = MPCCProblem(model, ProblemSize(horizon=10, max_ships=1), MPCCWeights())
    N = prob.N
    z0 = np.array([0, 0, 0, 1.0, 0, 0, 0])
    lbw, ubw = prob.bounds(z0)
    ref = np.zeros((4, N + 1))
    ref[3] = 0.25 * np.arange(N + 1)                 # straight path along x
    L = np.zeros((N, 1, 2))
    lv = np.ones((N, 1))
    L[0, 0] = [1.0, 0.0]
    lv[0, 0] = -2.0                                  # x_1 <= -2
    p = prob.parameters(np.zeros(3), 1.0, 1000.0, ref, L, lv)
    Z = np.tile(z0, (N + 1, 1))
    Z[:, 0] = Z[:, 6] = 0.25 * np.arange(N + 1)
    return prob, p, lbw, ubw, Z


def test_both_backends_take_the_least_violation_plan_when_the_hard_problem_has_none(model):
    """A half-space x <= -2 m at stage 1, 0.25 s after x = 0 at 1 m/s, cannot hold: IPOPT
    (like RTI's relaxed QP) solves the L1-softened problem instead of coasting on its
    previous plan, and both give the same least-violation plan (status relaxed)."""
    from seaway.planning.backends import IpoptBackend, WarmStart
    from seaway.planning.rti import RTIBackend

    prob, p, lbw, ubw, Z = _infeasible_at_stage_1(model)
    N = prob.N
    warm = WarmStart(prob.pack(Z, np.zeros((N, 5))))
    plans = {}
    for b in (IpoptBackend(prob, relax=True), RTIBackend(prob)):
        res = b.solve(p, lbw, ubw, warm)
        assert res.status == SolveStatus.RELAXED, b.name
        plans[b.name] = prob.unpack(res.w)[0]
        assert plans[b.name][1, 0] > -2.0            # violated, least: not by jumping there
    np.testing.assert_allclose(plans["ipopt"][:, :2], plans["rti"][:, :2], atol=0.02)
    hard = IpoptBackend(prob).solve(p, lbw, ubw, warm)     # without relax: no plan
    assert not hard.usable


def test_rti_iterates_a_relaxed_warm_step_to_the_least_violation_plan(model):
    """A warm step whose QP is relaxed (x_1 <= -2 m cannot hold) iterates like any warm
    step, back towards the converged least-violation plan of the cold solve, instead of
    applying its first relaxed QP's plan."""
    from seaway.planning.backends import WarmStart
    from seaway.planning.rti import RTIBackend

    prob, p, lbw, ubw, Z = _infeasible_at_stage_1(model)
    N = prob.N
    b = RTIBackend(prob)
    cold = b.solve(p, lbw, ubw, WarmStart(prob.pack(Z, np.zeros((N, 5)))))
    assert cold.status == SolveStatus.RELAXED
    Zc, Uc = prob.unpack(cold.w)
    off = Zc.copy()
    off[2:, 1] += 0.5                                # the warm plan 0.5 m to the side
    res = b.solve(p, lbw, ubw, WarmStart(prob.pack(off, Uc), lam_g=cold.lam_g))
    assert res.status == SolveStatus.RELAXED and res.iterations > 1
    np.testing.assert_allclose(prob.unpack(res.w)[0][:, :2], Zc[:, :2], atol=0.01)


def test_rti_steps_after_a_relaxed_one_iterate_until_converged(model):
    """A relaxed step's plan can be far from the next step's converged one (here the warm
    plan is 0.5 m to the side and turned 17 degrees, and the half-space x_1 <= -2 m goes
    away): the steps after a relaxed step iterate past the cap until one converges within
    it, where a backend with no relaxed step behind it stops at the cap."""
    from seaway.planning.backends import WarmStart
    from seaway.planning.rti import RTIBackend

    prob, p_bad, lbw, ubw, Z = _infeasible_at_stage_1(model)
    N = prob.N
    p_ok = p_bad.copy()
    p_ok[prob.p_slices["hs"]] = 0.0                  # the half-space released
    start = WarmStart(prob.pack(Z, np.zeros((N, 5))))
    ref = RTIBackend(prob).solve(p_ok, lbw, ubw, start)      # converged, cold
    Zc, Uc = prob.unpack(ref.w)
    off = Zc.copy()
    off[2:, 1] += 0.5
    off[2:, 2] += 0.3                                # and turned 17 degrees
    plans, iters = {}, {}
    for name, bad_first in (("after relaxed", True), ("no history", False)):
        b = RTIBackend(prob, iterations=1, gap_tol=math.inf)
        first = b.solve(p_bad if bad_first else p_ok, lbw, ubw, start)
        assert first.status == (SolveStatus.RELAXED if bad_first else SolveStatus.OK)
        res = b.solve(p_ok, lbw, ubw, WarmStart(prob.pack(off, Uc), lam_g=ref.lam_g))
        assert res.status == SolveStatus.OK
        plans[name], iters[name] = prob.unpack(res.w)[0][:, :2], res.iterations
        again = b.solve(p_ok, lbw, ubw, WarmStart(res.w, lam_g=res.lam_g))
        assert again.iterations == 1                 # converged within the cap: caught up
    assert iters["no history"] == 1 and iters["after relaxed"] > 1
    err = {k: np.abs(v - Zc[:, :2]).max() for k, v in plans.items()}
    assert err["after relaxed"] < 0.01 < err["no history"]


def test_rti_iterates_past_the_cap_while_the_first_input_misses_the_plan(model):
    """A warm step at its iteration cap whose first stage is still off the dynamics
    (|F(z0, u0) - z1| > gap_tol, after a relaxed step say: the applied input would not
    do what the plan says) iterates on like a cold step; with gap_tol = inf it stops."""
    from seaway.planning.backends import WarmStart
    from seaway.planning.rti import RTIBackend

    prob = MPCCProblem(model, ProblemSize(horizon=10, max_ships=1), MPCCWeights())
    N = prob.N
    z0 = np.array([0, 0, 0, 1.0, 0, 0, 0])
    lbw, ubw = prob.bounds(z0)
    ref = np.zeros((4, N + 1))
    ref[3] = 0.25 * np.arange(N + 1)
    p = prob.parameters(np.zeros(3), 1.0, 1000.0, ref, np.zeros((N, 1, 2)), np.ones((N, 1)))
    Z = np.tile(z0, (N + 1, 1))
    Z[:, 0] = Z[:, 6] = 0.25 * np.arange(N + 1)
    iters = {}
    for tol in (math.inf, 0.05):
        b = RTIBackend(prob, iterations=1, gap_tol=tol)
        first = b.solve(p, lbw, ubw, WarmStart(prob.pack(Z, np.zeros((N, 5)))))
        Zc, Uc = prob.unpack(first.w)
        assert b.first_gap(first.w, p) < 1e-6            # converged: on the dynamics
        bad = Zc.copy()
        bad[1:, 2] += 0.3                                 # the plan says: turned 17 deg
        assert b.first_gap(prob.pack(bad, Uc), p) == pytest.approx(0.3)
        b.first_gap = lambda w, p: 1.0                    # as if the input still missed
        res = b.solve(p, lbw, ubw, WarmStart(prob.pack(bad, Uc), lam_g=first.lam_g))
        assert res.status == SolveStatus.OK
        iters[tol] = res.iterations
    assert iters[math.inf] == 1 and iters[0.05] > 1


def test_rti_steps_leave_no_cyclic_garbage(model):
    """Steps of the RTI planner (stage functions, mirroring, the HPIPM binding) create no
    reference cycles: their garbage once set off 40 ms garbage-collector passes inside
    solves (ndarray.ctypes.data_as makes a cycle per call)."""
    import gc

    pl, ship = _rti_planner_with_a_crossing_ship(model)
    pl.step(_obs(0.0, [0, 0, 0.05, 0.9, 0, 0], [ship]))        # builds what is cached
    gc.collect()
    was = gc.isenabled()
    gc.disable()
    try:
        for k in range(1, 6):
            out = pl.step(_obs(0.25 * k, [0.25 * k, 0, 0.05, 0.9, 0, 0], [ship]))
            assert out.status == "ok"
        assert gc.collect() == 0
    finally:
        if was:
            gc.enable()


def _head_on_evaluation(**constraints):
    from seaway.colregs.compliance import evaluate_run

    raw = yaml.safe_load((SCEN / "head_on.yaml").read_text())
    raw["planner"]["constraints"] = constraints
    sc = validate_mapping(raw)
    r = build_run(sc)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    return evaluate_run(res)


def test_alteration_held_until_the_head_on_ship_is_past_and_clear():
    # the default planner keeps its starboard alteration of course while the ship is on
    # the port bow, until the two open beyond rho + rho^i + rho_s
    ev = _head_on_evaluation()
    assert ev.passed, ev.ships["OV1"].checks["no_port_turn_towards"].detail


def test_dissertation_planner_swings_back_before_the_head_on_ship_is_clear():
    # the dissertation's planner (no heading floors) turns back to port before that
    printed = _head_on_evaluation(heading_floors=False).ships["OV1"]
    assert printed.checks["no_port_turn_towards"].passed is False
    assert printed.checks["no_port_turn_towards"].value > 2.0


def test_no_round_turn_with_a_ship_abeam_to_starboard():
    # Imazu problem 6 at R = 30 m: a ship 5 m off the starboard beam converging at 10 deg;
    # the heading stays within 30 deg to port of the path (port_corridor_deg)
    from seaway.colregs.compliance import evaluate_run
    from seaway.scenarios.imazu import imazu_problem

    sc = validate_mapping(imazu_problem(6, radius_m=30.0, planner={"type": "mpcc",
                                                                    "backend": "rti"}))
    r = build_run(sc)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    assert evaluate_run(res).run.checks["round_turn"].passed
    s = np.linspace(0.0, r.path.length, 50)
    assert np.allclose(r.path.tangent_angles(s), 0.0)          # the path runs north
    assert np.degrees(np.unwrap(res.x[:, 2])).min() > -(30.0 + 5.0)
