# The DCV of Section 6 as a general system (n = m = 1): the coefficients of
# dcv_control.core.model.sandwiched_system(PhysicalParameters(), tau = 0.1, "paper") to the
# last bit (test/test_general_files.py), with the default gains (model.DEFAULT_GAINS) and the
# paper's initial data (Section 6.3.1: z = 4 sin(pi x), w = 4 cos(pi x), X(0) = 2, Y(0) = -2).
# Format: docs/general_systems.md, dcv_control/core/general/system_file.py.
system:
  name: dcv-paper
  A0: [[-0.8039542049217385]]
  E0: [0.003954204921738531]
  B0: [1e-06]
  C0: [2.0]
  A1: [[-0.49011448769565363]]
  B1: [-0.009885512304346328]
  C1: [2.0]
  p: -1.0
  q: -1.0
  q1: 0.4930430076980713
  q2: 0.4930430076980713
  c1: 0.03117206982543641
  c2: 0.03117206982543641
  tau: 0.1
  length: 1000.0
gains:
  L0: [0.05]
  L1: [0.1]
  F0: [857000.0]
  F1: [0.0]
initial:
  X: [2.0]
  Y: [-2.0]
  z: {sin: [4.0]}
  w: {cos: [0.0, 4.0]}
run:
  energy_density: 8.02  # rho (kg/m): the PDE energy is then the cable's energy in J
