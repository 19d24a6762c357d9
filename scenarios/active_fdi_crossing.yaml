# Chapter 4, section 4.4: active fault detection and isolation during a give-way
# maneuver. The ASV gives way to a ship crossing from starboard; at t = 7 s the right
# (starboard) azimuth thruster drops to 20 % effectiveness. The diagnoser detects the
# loss from observer residuals against adaptive thresholds, then asks the planner to
# hold the right azimuth at its nulling angle (the cost switch (4.22)) and isolates the
# fault from the reconfigured signature, while the rule constraints stay active.
# Disturbance: a body force (surge, sway, yaw); noise: chapter 5's bounds. (With the
# disturbance entering the state at chapter 5's bounds the chapter-4 thresholds are
# too wide to see this fault: docs/diagnosis_active.md.)
schema_version: 1
name: active_fdi_crossing
description: >
  Starboard crossing with the ASV giving way; right thruster at 20 % from t = 7 s;
  active FDI (chapter 4) with the MPCC planner honouring its azimuth request.
duration: 80.0           # s
dt: 0.1                  # s, control and measurement period (the plan's dk stays 0.25 s)
seed: 1
ego:
  start: {x: 0.0, y: 0.0, psi_deg: 0.0, speed: 1.0}
  path: {type: waypoints, points: [[0.0, 0.0], [60.0, 0.0]]}
  reference_speed: 1.0
  vessel: cybership2
obstacles:
  - name: OV1            # westbound, crosses x = 16 m at t = 16 s
    start: {x: 16.0, y: 16.0, psi_deg: 270.0}
    speed: 1.0
    length: 1.25
    width: 0.29
    status: power_driven
    behaviour: {type: constant_velocity}
faults:
  - {thruster: right, effectiveness: 0.2, time: 7.0}
environment:
  disturbance: {distribution: uniform, enters: force, bound: [0.2, 0.2, 0.02]}   # N, N, N m
  noise: {distribution: uniform, bound: [0.01, 0.01, 0.001, 0.007, 0.005, 0.012]}
planner: {type: mpcc, backend: rti}
diagnosis: {type: active}
