# Chapter 5, figure 5.7: healthy run along a sinusoidal path with the chapter's
# disturbance and noise bounds (uniform). Used to show that the set-membership
# diagnoser raises no false alarm.
schema_version: 1
name: sinusoid_healthy
description: Sinusoidal path, no faults, disturbance and noise at the bounds of section 5.8.
duration: 160.0
dt: 0.1
seed: 1
ego:
  start: {x: 0.0, y: 0.0, psi_deg: 0.0, speed: 0.5}
  path: {type: sinusoid, start: [0.0, 0.0], heading_deg: 0.0, length: 140.0,
         amplitude: 5.0, wavelength: 50.0}
  reference_speed: 1.0
  vessel: cybership2
obstacles: []
faults: []
environment:
  disturbance:
    distribution: uniform
    enters: state                       # x+ = f(x) + G(u) theta + d, (5.1)
    bound: [0.02, 0.03, 0.003, 0.02, 0.03, 0.01]
  noise:
    distribution: uniform
    bound: [0.01, 0.01, 0.001, 0.007, 0.005, 0.012]
planner: {type: los}
diagnosis:                  # chapter 5, with the noise-ignoring prior art alongside (fig. 5.8)
  type: set_membership
  phi: 1
  compare:
    - {name: baseline, ignore_noise: true}
