# A small fault campaign (about two minutes on 2 cores):
#   seaway campaign campaigns/smoke_faults.yaml --out out/smoke_faults
#   seaway report out/smoke_faults
# Random encounters (1-3 ships) in which one stern thruster loses 70-90 % of its
# effectiveness between t = 15 s and 40 s, under the disturbance and noise bounds of
# section 5.8; the MPCC planner with chapter 5's set-membership diagnoser. The report's
# detection and isolation delays come from these runs.
name: smoke_faults
description: Random encounters with a stern-thruster fault; MPCC (RTI) + set-membership FD.
scenarios:
  - name: random_faults
    random:
      ships: [1, 3]
      non_compliant_share: 0.1
      fault_probability: 1.0
      fault_thrusters: [left, right]
      fault_effectiveness: [0.1, 0.3]
      fault_time_s: [15.0, 40.0]
      environment:
        disturbance: {distribution: uniform, enters: state,
                      bound: [0.02, 0.03, 0.003, 0.02, 0.03, 0.01]}
        noise: {distribution: uniform, bound: [0.01, 0.01, 0.001, 0.007, 0.005, 0.012]}
    count: 8
    first_seed: 2000
planners:
  - name: mpcc_rti
    planner: {type: mpcc, backend: rti}
diagnosers:
  - name: set_membership
    diagnosis: {type: set_membership}
