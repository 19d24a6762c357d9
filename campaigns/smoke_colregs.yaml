# A small campaign that runs in a few minutes on 2 cores:
#   seaway campaign campaigns/smoke_colregs.yaml --out out/smoke_colregs
#   seaway report out/smoke_colregs
# The 22 Imazu problems and 16 random encounters (1-6 ships, 10 % not complying,
# 10 % not power-driven (Rule 18)),
# each with the chapter-3 MPCC planner (RTI backend) and the LOS baseline, which does
# not avoid other ships: its collisions show what the planner adds.
name: smoke_colregs
description: Imazu problems and random encounters, MPCC (RTI) against the LOS baseline.
scenarios:
  - name: imazu
    imazu: {}                       # all 22, at imazu_problem's default radius and speed
  - name: random
    random:
      ships: [1, 6]
      non_compliant_share: 0.1
      rule18_share: 0.1             # not under command, restricted, fishing, sailing
      speed_mps: [0.9, 1.2]         # chapter 3
    count: 16
    first_seed: 1000
planners:
  - name: mpcc_rti
    planner: {type: mpcc, backend: rti}
  - name: los
    planner: {type: los}
diagnosers:
  - name: none
    diagnosis: {type: none}
