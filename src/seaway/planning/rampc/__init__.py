"""Contingency robust-adaptive MPC (chapter 6).

Offline design (Algorithm 6): ``forces`` (the force-input coordinates and the polytopic
input set), ``linearization`` (error dynamics in the nominal body frame), ``lmis`` (the
discrete-time SDP (6.8)) and ``design`` (grid, rho, cutting planes, constants, cache;
``seaway design``). Online (Algorithm 7): ``problem`` (the two-level OCP (6.7) in CasADi,
solved by IPOPT), ``rti`` (its real-time iteration on HPIPM's tree QP), ``planner`` (the
planner interface: FPS box, tubes, rule half-spaces, fallbacks) and ``validation`` (tube
and closed-loop constraint checks). docs/rampc.md has the status and measured numbers.
"""
