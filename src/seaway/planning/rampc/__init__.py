"""Offline design of the contingency robust-adaptive MPC (chapter 6, Algorithm 6).

Work in progress: ``linearization`` (error dynamics in the nominal body frame,
Jacobians from ``VesselModel.split``) and ``lmis`` (the discrete-time SDP (6.8)).
See docs/rampc.md for the status and the measured infeasibility of a common
metric over the single-fault set.
"""
