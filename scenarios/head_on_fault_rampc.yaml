# Chapter 6: the contingency RAMPC in a head-on encounter (Rule 14) during which the
# left (port) azimuth fails completely (theta_l = 0) at t = 22 s, just after the other
# ship has come inside the encounter radius. The set-membership diagnoser of chapter 5
# supplies the estimated parameters and their box (6.19) to the primary plan; the
# contingency plan is robust to any single thruster fault (6.4) and shares the first
# input with it (6.7j). The bounds are a fiftieth of chapter 5's: with chapter 5's
# bounds the tube outgrows the force limits within a few steps (docs/rampc.md), and the
# horizon is 16 steps (4 s) for the same reason. The planner runs on the real-time
# backend (SQP-RTI on HPIPM's tree QP); `backend: ipopt` is the converged reference
# (about 0.5 s per step against 15 ms, docs/rampc.md).
schema_version: 1
name: head_on_fault_rampc
description: Head-on encounter, left azimuth lost at 22 s, contingency RAMPC (chapter 6).
duration: 90.0           # s
dt: 0.25                 # s, control and measurement period = the planner's dk
seed: 1
ego:
  start: {x: 0.0, y: 0.0, psi_deg: 0.0, speed: 1.0}
  path: {type: waypoints, points: [[0.0, 0.0], [70.0, 0.0]]}
  reference_speed: 1.0
  vessel: cybership2
obstacles:
  - name: OV1
    start: {x: 60.0, y: 0.0, psi_deg: 180.0}
    speed: 1.0
    length: 1.25
    width: 0.29
    status: power_driven
    behaviour: {type: constant_velocity}
faults:
  - {thruster: left, effectiveness: 0.0, time: 22.0}
environment:
  disturbance:            # 2 % of section 5.8's bounds, per sample (x, y, psi, u, v, r)
    distribution: uniform
    enters: state
    bound: [0.0004, 0.0006, 0.00006, 0.0004, 0.0006, 0.0002]
  noise:
    distribution: uniform
    bound: [0.0002, 0.0002, 0.00002, 0.00014, 0.0001, 0.00024]
planner: {type: rampc, backend: rti, horizon: 16, fault_force_N: 2.0}
diagnosis: {type: set_membership, phi: 1}
