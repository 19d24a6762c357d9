"""Contingency robust-adaptive MPC (chapter 6).

Built: the offline design (Algorithm 6) -- ``forces`` (the force-input coordinates and
the polytopic input set), ``linearization`` (error dynamics in the nominal body frame),
``lmis`` (the discrete-time SDP (6.8)) and ``design`` (grid, rho, cutting planes,
constants, cache; ``seaway design``). The online problem (6.7) is not built yet;
docs/rampc.md has the status and the measured tube sizes.
"""
