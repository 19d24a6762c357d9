# Issue 7's campaign: 1,000 random encounters (1-6 ships, 10 % of them not complying)
# with the chapter-3 planner. About 38 minutes with --jobs 2 on a 2-core
# machine (measured 2,291 s); resumable, so it can be run in pieces:
#   seaway campaign campaigns/random_1000.yaml --out out/random_1000 --jobs 2
#   seaway report out/random_1000
name: random_1000
description: 1,000 random encounters, 1-6 ships, 10 % non-complying; MPCC (RTI).
scenarios:
  - name: random
    random:
      ships: [1, 6]
      non_compliant_share: 0.1
      speed_mps: [0.9, 1.2]
    count: 1000
    first_seed: 1
planners:
  - name: mpcc_rti
    planner: {type: mpcc, backend: rti}
diagnosers:
  - name: none
    diagnosis: {type: none}
