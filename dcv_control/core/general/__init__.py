"""The paper's general sandwiched system: X in R^n, Y in R^m (issue 17).

``system`` (the matrices, their shapes, Assumptions 1-4 for vectors), ``gains`` (pole
placement of L0, L1, F0, F1), ``draw`` (seeded random systems that satisfy the
assumptions), ``controller_kernels`` (the controller kernels with row-vector gamma,
lambda and vector Kbar's; the observer kernels of
:mod:`dcv_control.core.observer_kernels` are already general in n), ``reference``
(closed forms for c1 = c2 = 0 through matrix exponentials). Derivations:
``docs/general_systems.md``. Nothing here imports ROS.
"""
