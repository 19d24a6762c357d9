# Chapter 3, figure 3.15: a multi-vessel encounter along a straight path.
# The story: the ASV first overtakes OV1; OV2 and OV3 cross from starboard
# (the ASV gives way, passing astern); OV6 comes from port and does not comply
# (the ASV slows down); then OV4 meets it head-on and OV5 crosses from port,
# also non-compliant. OV1-OV4 are on collision courses with the ASV's undisturbed
# track (1 m/s along x). The ASV's earlier give-way maneuvers (overtaking OV1
# takes long at 0.5 m/s relative speed) put it a few seconds behind that schedule,
# and its emergency for OV6 costs more, so the two non-compliant ships are placed on
# collision courses with where the MPCC planner's ASV is then (x = 100 m at
# t = 103 s; x = 145 m at t = 152.8 s, after the head-on with OV4, measured on both
# backends with OV5 left out). The LOS baseline, which does not slow down, meets them
# at other times and may pass them far off.
schema_version: 1
name: six_ship_encounter
description: Overtaking, two starboard crossings, a head-on and two non-compliant port crossings.
duration: 260.0
dt: 0.25                 # s, control period = the prediction step dk
seed: 1
ego:
  start: {x: 0.0, y: 0.0, psi_deg: 0.0, speed: 1.0}
  path: {type: waypoints, points: [[0.0, 0.0], [200.0, 0.0]]}
  reference_speed: 1.0
  vessel: cybership2
obstacles:
  - name: OV1            # overtaken (ASV give-way, Rule 13); meets at x = 20 m, t = 20 s
    start: {x: 10.0, y: 0.0, psi_deg: 0.0}
    speed: 0.5
    behaviour: {type: constant_velocity}
  - name: OV2            # crossing from starboard (Rule 15); meets at x = 50 m, t = 50 s
    start: {x: 50.0, y: 55.0, psi_deg: 270.0}
    speed: 1.1
    behaviour: {type: constant_velocity}
  - name: OV3            # crossing from starboard (Rule 15); meets at x = 58 m, t = 58 s
    start: {x: 58.0, y: 58.0, psi_deg: 270.0}
    speed: 1.0
    behaviour: {type: constant_velocity}
  - name: OV6            # from port, non-compliant; crosses x = 100 m at t = 103 s
    start: {x: 100.0, y: -123.6, psi_deg: 90.0}
    speed: 1.2
    behaviour: {type: non_compliant}
  - name: OV4            # head-on (Rule 14), keeps its course; meets at x = 130 m, t = 130 s
    start: {x: 260.0, y: 0.0, psi_deg: 180.0}
    speed: 1.0
    behaviour: {type: constant_velocity}
  - name: OV5            # from port, non-compliant; crosses x = 145 m at t = 152.8 s
    start: {x: 145.0, y: -137.5, psi_deg: 90.0}
    speed: 0.9
    behaviour: {type: non_compliant}
faults: []
environment:
  disturbance: {distribution: uniform, enters: state, bound: [0, 0, 0, 0, 0, 0]}
  noise: {distribution: uniform, bound: [0, 0, 0, 0, 0, 0]}
planner: {type: mpcc, backend: rti}       # chapter 3: N = 41, dk = 0.25 s, tables 3.1-3.2
diagnosis: {type: none}
