"""An independent pure-NumPy implementation of the plant and of the default
PFC controller, used as an oracle for twmr and as its speed baseline.

- :mod:`reference.plant`: the model of docs/model.md (section 1) with the
  rotor and friction terms of the README; the Coriolis terms from the
  Christoffel symbols of ``M(q)`` plus the two nonholonomic terms, not from
  twmr's closed forms; RK4.
- :mod:`reference.pfc`: SPADO, RTOB, the arm and yaw DOB + PD, the load latch
  and the PFC of twmr's default configuration, written from the paper's
  equations and twmr's documented choices; the PFC gains by direct summation
  of the prediction and an SVD pseudo-inverse instead of twmr's closed forms
  and QR.
- :mod:`reference.sim`: the closed loop (physics substeps, zero-order hold).

``tests/test_reference.py`` checks that twmr agrees with it;
``scripts/bench_python.py`` times both on the same work.
"""
