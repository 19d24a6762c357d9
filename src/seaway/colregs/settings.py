"""Settings of the COLREGs decision (table 3.2): the role FSM's
(:mod:`seaway.colregs.encounter`) and the constraint geometry's
(:mod:`seaway.colregs.constraints`), kept free of NumPy so that the scenario schema
can read their fields and defaults cheaply; those modules re-export them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RoleSettings:
    """Table 3.2's decision parameters (metres, radians)."""

    rho_s_m: float = 2.0        # safety margin in the risk test (3.22b)
    rho_enc_m: float = 21.0     # encounter radius (3.22a)
    rho_emg_m: float = 10.0     # emergency radius (3.22h)
    psi_h_rad: float = 0.25     # head-on sector half-width (3.22c)
    # EM entry (3.23c) as printed is d < rho_emg alone; True also asks for a risk of
    # collision (3.22b), so that a ship inside rho_emg on a course that clears the ASV
    # (e.g. Imazu problem 13's slow ship abeam) is no emergency (docs/colregs.md)
    emergency_needs_risk: bool = True


@dataclass(frozen=True)
class ConstraintSettings:
    """Table 3.2's geometry parameters; margins as multiples of the ship's size."""

    bow_margin_lengths: float = 1.0       # rho_bm = l^i
    stern_margin_lengths: float = 0.5     # rho_st = l^i / 2
    port_margin_widths: float = 1.0       # rho_pt = w^i
    starboard_margin_widths: float = 1.0  # rho_sb = w^i
    alpha_give_way: float = 0.97          # rotation factor for GW (table 3.2's alpha)
    alpha_emergency: float = 0.0          # rotation factor for EM ("close to 0")
    # Rule 8.b: "the first few metres" of an encounter (the dissertation gives no number):
    # 6 m, about five ASV lengths; of 3, 6 and 10 m tried, 3 m left the six-ship run's
    # OV2 alteration below the docs/colregs.md threshold and 10 m made QPs infeasible
    apparent_distance_m: float = 6.0
    apparent_adds: bool = False
    # Heading floors (docs/planner.md), on by default. Rules 8.b, 13-15 (GW): a starboard
    # alteration of at least apparent_heading_deg from the heading at role entry, reached
    # apparent_ramp_s after entry and held while the ship is ahead of the ASV's beam and
    # still closing (t_cpa > 0), never asked to grow faster than floor_rate_deg_s from
    # the present heading. Rule 17 (c) (EM): the heading may not drop more than
    # port_tolerance_deg below the heading at EM entry while the ship is on the port
    # side and closing.
    # Rule 8 (d), committed alteration: with heading floors on, once GW or EM is taken
    # the heading may not drop more than commit_tolerance_deg below the most starboard
    # heading held since, at the stages where the ship is predicted on the port side
    # (to 112.5 deg abaft the bow) or within commit_ahead_deg of dead ahead, until it is
    # predicted past and clear (opening, beyond rho + rho^i + rho_s)
    heading_floors: bool = True
    # the floors bind the track (the bearing of each planned position from the present
    # one, the mean course over ground): a fully actuated hull can turn its bow without
    # changing its track. False: the floors bind the heading
    course_floor: bool = True
    # with course_floor, the heading is also kept within this of the floor (deg) where a
    # ship's floor binds, so that the mean-course row is met by one turn, not a swing
    # out and back (None: no such row)
    guard_slack_deg: float | None = 3.0
    apparent_heading_deg: float = 12.0
    apparent_ramp_s: float = 5.0
    floor_rate_deg_s: float = 6.0
    port_tolerance_deg: float = 0.5
    commit_until_clear: bool = True
    commit_tolerance_deg: float = 1.5
    commit_ahead_deg: float = 5.0
    # the heading the ASV returns to: the path tangent (or the committed heading, if to
    # port of it) less this intercept allowance, deg
    commit_return_margin_deg: float = 15.0
    # the rules apply from the first risk of collision by the straight-line CPA (within
    # commit_risk_horizon_s), while the FSM holds no role yet: no turn towards a ship on
    # the port side or ahead until it is past and clear (the commitment floor, from the
    # most starboard course since that risk)
    commit_from_risk: bool = True
    # and, where the geometry at that first risk makes the ASV give way, the alteration
    # floor from the course at that risk (no half-space until rho_enc): early action,
    # Rule 8 (a)
    early_alteration: bool = True
    # Rule 17 (a)(i): standing on for a watched ship (and giving way to none), the
    # course is kept within this of the course the stand-on duty starts with (deg;
    # None: not held)
    stand_on_hold_deg: float | None = 4.0
    # Rules 8 (b), 17 (b): in an emergency, an apparent alteration away from the ship
    # (apparent_heading_deg: to starboard for a ship to port, to port for one to
    # starboard); False: only Rule 17 (c)'s floor
    emergency_alteration: bool = True
    # a released ship is recommitted on a straight-line risk within this look-ahead, s
    commit_risk_horizon_s: float = 60.0
    # released only once past and clear for this long (seconds)
    clear_hold_s: float = 10.0
    # opening / closing: a range rate beyond this share of the reference speed; between,
    # a ship keeps the state it had (t_CPA is ill-conditioned for nearly parallel ships)
    steady_range_rate: float = 0.05
    # with heading floors on, the path pulls with a contouring error of at most this
    # (m): the ASV rejoins it along an intercept, not at full thrust (None: no limit)
    return_error_m: float | None = 1.0
    # no round turns, and a steady rejoin: with heading floors on, the heading stays
    # within port_corridor_deg to port of the path tangent at every stage (None: no limit)
    port_corridor_deg: float | None = 30.0
