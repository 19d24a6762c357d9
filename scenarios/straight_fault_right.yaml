# Chapter 5, figure 5.10: straight path among ships, with the right (starboard)
# azimuth losing 80 % of its effectiveness at t = 20 s (theta_r = 0.2), and the
# disturbance and noise bounds of section 5.8. As in the dissertation the ASV is
# driven by the chapter-3 trajectory optimizer (MPCC), here at its prediction step
# dk = 0.25 s, which is also the sampling time of the diagnoser: the bounds d_bar and
# n_bar hold per sample (5.3)-(5.4), so the fault's per-sample effect G(u)(theta - 1)
# grows with dt while the slab widths do not (docs/diagnosis.md has the numbers).
schema_version: 1
name: straight_fault_right
description: Straight path, two crossing ships, right thruster fault theta_r = 0.2 at 20 s.
duration: 130.0
dt: 0.25                  # s, control and measurement period = the planner's dk
seed: 1
ego:
  start: {x: 0.0, y: 0.0, psi_deg: 0.0, speed: 1.0}
  path: {type: waypoints, points: [[0.0, 0.0], [120.0, 0.0]]}
  reference_speed: 1.0
  vessel: cybership2
obstacles:
  - name: OV1            # crossing from starboard, meets the undisturbed track at x = 35 m
    start: {x: 35.0, y: 38.5, psi_deg: 270.0}
    speed: 1.1
    behaviour: {type: constant_velocity}
  - name: OV2            # head-on, meets at x = 70 m
    start: {x: 140.0, y: 0.5, psi_deg: 180.0}
    speed: 1.0
    behaviour: {type: give_way}
faults:
  - {thruster: right, effectiveness: 0.2, time: 20.0}
environment:
  disturbance:
    distribution: uniform
    enters: state
    bound: [0.02, 0.03, 0.003, 0.02, 0.03, 0.01]
  noise:
    distribution: uniform
    bound: [0.01, 0.01, 0.001, 0.007, 0.005, 0.012]
# chapter 3 (tables 3.1-3.2), N = 41, dk = 0.25 s, planning on the healthy model: chapter 5
# diagnoses without feeding the estimate back (docs/diagnosis.md shows what feeding it does)
planner: {type: mpcc, backend: rti, adapt_to_estimate: false}
diagnosis:                  # chapter 5: set membership, phi = 1 against phi = 0 (figure 5.11)
  type: set_membership
  phi: 1
  compare:
    - {name: phi0, phi: 0}
