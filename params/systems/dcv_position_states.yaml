# The DCV with position states, X = (b0', b0), Y = (b_L', b_L) (n = m = 2): the candidate
# of issue 17. It is REFUSED by the paper's Assumption 2: the positions never enter z(0, t),
# w(1, t) or the PDE (the Riemann variables are velocities), so the crane position is an
# unobservable mode at s = 0 of (A0, C0) (and the payload position of (A1, C1)); C0 adj(sI - A0) B0
# also vanishes at s = 0 (an invariant zero on the axis, Assumption 3). Kept as the record of
# that finding (test/test_general_files.py asserts the refusal); docs/general_systems.md.
system:
  name: dcv-position-states
  A0: [[-0.8039542049217385, 0.0], [1.0, 0.0]]
  E0: [0.003954204921738531, 0.0]
  B0: [1e-06, 0.0]
  C0: [2.0, 0.0]
  A1: [[-0.49011448769565363, 0.0], [1.0, 0.0]]
  B1: [-0.009885512304346328, 0.0]
  C1: [2.0, 0.0]
  p: -1.0
  q: -1.0
  q1: 0.4930430076980713
  q2: 0.4930430076980713
  c1: 0.03117206982543641
  c2: 0.03117206982543641
  tau: 0.1
  length: 1000.0
gains:
  observer_poles: {X: [-0.9, -0.5], Y: [-0.7, -0.4]}
  controller_poles: {X: [-1.7, -0.5], Y: [-0.5, -0.3]}
