"""The role FSM on hand-made geometries for every situation of figure 3.4."""

import math

import numpy as np
import pytest

from seaway.colregs.encounter import (
    Encounter,
    RoleSettings,
    assess,
    encounter,
    next_role,
    terms,
)
from seaway.types import ObstacleState, Role, Rule18Status

PI = math.pi
CFG = RoleSettings()
RHO = math.hypot(1.255 / 2, 0.29 / 2)
EGO = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])     # at the origin, heading north, 1 m/s


def ship(x, y, psi, speed=1.0, status=Rule18Status.POWER_DRIVEN, name="OV"):
    return ObstacleState(name, x, y, psi, speed, 1.25, 0.29, status)


def role_of(sh, prev=Role.STAND_ON, ego=EGO):
    return assess(ego, (sh,), RHO, {sh.name: prev})[sh.name]


def test_geometry_head_on():
    e = encounter(EGO, ship(15, 0, PI))
    assert e.d == pytest.approx(15) and e.t_cpa == pytest.approx(7.5)
    assert e.d_cpa == pytest.approx(0) and e.bearing == pytest.approx(0)
    assert e.course == pytest.approx(PI)


def test_bearing_positive_to_starboard_and_course_wrapped():
    e = encounter(EGO, ship(0, 10, 0.0))          # due east = starboard beam
    assert e.bearing == pytest.approx(PI / 2)
    e = encounter(EGO, ship(0, -10, -PI / 2))     # port beam, heading west
    assert e.bearing == pytest.approx(-PI / 2)
    assert e.course == pytest.approx(3 * PI / 2)   # -pi/2 wrapped to [0, 2 pi)
    # the ASV's own heading enters: heading east, a ship due south is on the starboard beam
    e = encounter(np.array([0, 0, PI / 2, 1, 0, 0]), ship(-10, 0, 0.0))
    assert e.bearing == pytest.approx(PI / 2)


def test_diverging_ship_has_cpa_at_current_distance():
    e = encounter(EGO, ship(-10, 0, PI))           # astern, going away
    assert e.t_cpa < 0 and e.d_cpa == pytest.approx(10)


@pytest.mark.parametrize(("sh", "expected"), [
    (ship(15, 0, PI), Role.GIVE_WAY),                         # head-on (Rule 14)
    (ship(10, 10, -PI / 2), Role.GIVE_WAY),                   # starboard crossing (Rule 15)
    (ship(8, 0, 0.0, speed=0.5), Role.GIVE_WAY),              # overtaking (Rule 13)
    (ship(10, -10, PI / 2), Role.STAND_ON),                   # port crossing: stand on
    (ship(-15, 0, 0.0, speed=1.6), Role.STAND_ON),            # overtaken: stand on
    (ship(15, 0, PI - 0.1, speed=1.0), Role.GIVE_WAY),        # nearly head-on
    (ship(10, 10, PI / 2), Role.STAND_ON),                    # no risk: moving away east
    (ship(30, 0, PI), Role.STAND_ON),                         # outside rho_enc = 21 m
])
def test_situations(sh, expected):
    assert role_of(sh) is expected


def test_starboard_bow_same_course_converging_is_give_way():
    # a ship on the starboard bow on a converging, nearly parallel course: brn and stb
    # it reaches (20, 0) when the ASV does, at t = 20 s
    sh = ship(10, 3, math.atan2(-3, 10), speed=math.hypot(10, 3) / 20)
    e = encounter(EGO, sh)
    t = terms(e, RHO, sh.radius, CFG)
    assert t.brn and t.stb and t.rsk
    assert role_of(sh) is Role.GIVE_WAY


def test_port_crossing_becomes_emergency_inside_rho_emg():
    assert role_of(ship(6, -6, PI / 2)) is Role.EMERGENCY      # d = 8.5 < 10
    assert role_of(ship(6, -6, PI / 2), prev=Role.EMERGENCY) is Role.EMERGENCY
    assert role_of(ship(12, -12, PI / 2), prev=Role.EMERGENCY) is Role.STAND_ON


def test_rule18_status_forces_give_way_when_risk_exists():
    fishing = ship(10, -10, PI / 2, status=Rule18Status.FISHING)   # a port crossing
    assert role_of(fishing) is Role.GIVE_WAY
    far = ship(10, -10, -PI / 2, status=Rule18Status.SAILING)      # going away: no risk
    assert role_of(far) is Role.STAND_ON


def test_give_way_role_held_while_inside_encounter_radius():
    # risk has gone (ship now moving away) but it is still within 21 m: keep GW
    assert role_of(ship(10, 10, PI / 2), prev=Role.GIVE_WAY) is Role.GIVE_WAY
    assert role_of(ship(25, 10, PI / 2), prev=Role.GIVE_WAY) is Role.STAND_ON


def test_emergency_is_entered_only_from_stand_on():
    close = ship(5, 0, PI)                        # head-on and inside rho_emg
    assert role_of(close, prev=Role.GIVE_WAY) is Role.GIVE_WAY
    assert role_of(close, prev=Role.STAND_ON) is Role.GIVE_WAY   # GW entry wins over EM


def _t(course, bearing=0.0, d=15.0, d_cpa=0.0):
    return terms(Encounter(d=d, t_cpa=5.0, d_cpa=d_cpa, bearing=bearing, course=course),
                 RHO, RHO, CFG)


def test_head_on_boundaries_psi_h():
    h = CFG.psi_h_rad
    assert _t(PI - h).hdn and not _t(PI - h - 1e-9).hdn
    assert not _t(PI + h).hdn and _t(PI + h - 1e-9).hdn


def test_starboard_crossing_boundaries():
    h = CFG.psi_h_rad
    assert _t(PI + h).str and not _t(PI + h - 1e-9).str
    assert _t(13 * PI / 8 - 1e-9).str and not _t(13 * PI / 8).str


def test_same_course_sector_boundaries_13pi8_and_3pi8():
    assert _t(13 * PI / 8).brn and not _t(13 * PI / 8 - 1e-9).brn
    assert _t(0.0).brn and _t(3 * PI / 8 - 1e-9).brn and not _t(3 * PI / 8).brn


def test_starboard_sector_boundary_5pi8():
    assert _t(0.0, bearing=0.0).stb and _t(0.0, bearing=5 * PI / 8 - 1e-9).stb
    assert not _t(0.0, bearing=5 * PI / 8).stb and not _t(0.0, bearing=-1e-9).stb


def test_overtaking_sector_boundaries():
    # the ASV's bearing from the ship's bow is pi + psi_beta - psi_c (wrapped)
    assert _t(0.0, bearing=5 * PI / 8 - PI).ovr          # exactly 5 pi / 8 from its bow
    assert not _t(0.0, bearing=5 * PI / 8 - PI - 1e-9).ovr
    assert not _t(0.0, bearing=11 * PI / 8 - PI).ovr     # 11 pi / 8 excluded
    assert _t(0.0, bearing=11 * PI / 8 - PI - 1e-9).ovr


def test_risk_threshold():
    lim = RHO + RHO + CFG.rho_s_m
    assert _t(PI, d_cpa=lim - 1e-9).rsk and not _t(PI, d_cpa=lim).rsk


def test_port_crossing_course_gives_no_give_way_term():
    t = _t(PI / 2, bearing=-PI / 4)
    assert not (t.hdn or t.str or t.brn) and not t.gw_entry


def test_next_role_table():
    def T(**kw):
        base = dict(enc=True, rsk=True, hdn=False, str=False, brn=False, ovr=False,
                    stb=False, emg=False)
        base.update(kw)
        from seaway.colregs.encounter import Terms
        return Terms(**base)
    assert next_role(Role.STAND_ON, T(hdn=True)) is Role.GIVE_WAY
    assert next_role(Role.STAND_ON, T(emg=True)) is Role.EMERGENCY
    assert next_role(Role.GIVE_WAY, T(enc=False)) is Role.STAND_ON
    assert next_role(Role.GIVE_WAY, T(rsk=False)) is Role.GIVE_WAY
    assert next_role(Role.EMERGENCY, T(emg=False)) is Role.STAND_ON
    assert next_role(Role.EMERGENCY, T(emg=True, hdn=True)) is Role.EMERGENCY
    # the risk condition on EM entry (RoleSettings.emergency_needs_risk)
    assert next_role(Role.STAND_ON, T(emg=True, rsk=False)) is Role.EMERGENCY
    assert next_role(Role.STAND_ON, T(emg=True, rsk=False), emergency_needs_risk=True) \
        is Role.STAND_ON
    assert next_role(Role.STAND_ON, T(emg=True), emergency_needs_risk=True) is Role.EMERGENCY
    assert next_role(Role.EMERGENCY, T(emg=True, rsk=False), emergency_needs_risk=True) \
        is Role.EMERGENCY                                # held until it leaves rho_emg


def test_ship_inside_rho_emg_on_a_clearing_course_is_no_emergency():
    # Imazu 13's slow ship: 7 m on the port beam, 0.7 m/s on a course 10 deg to starboard;
    # d_cpa = 6.2 m > rho + rho_i + rho_s = 3.3 m: no risk of collision
    sh = ObstacleState("TS2", 0.6, -6.9, math.radians(10.0), 0.7, 1.25, 0.29)
    x = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    assert assess(x, (sh,), RHO)["TS2"] is Role.STAND_ON
    printed = RoleSettings(emergency_needs_risk=False)
    assert assess(x, (sh,), RHO, cfg=printed)["TS2"] is Role.EMERGENCY
