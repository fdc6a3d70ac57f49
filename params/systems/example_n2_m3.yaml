# A made-up general system with n = 2, m = 3 (the tests' example; docs/general_systems.md).
# W0 = C0 (sI - A0)^-1 B0 = (s + 1)/((s + 1)(s + 2)): an invariant zero at s = -1; the distal
# ODE has an unstable mode (A1 has eigenvalue 0.2) and two invariant zeros in Re s < 0.
system:
  name: example-n2-m3
  A0: [[0.0, 1.0], [-2.0, -3.0]]
  E0: [0.3, -0.2]
  B0: [0.0, 1.0]
  C0: [1.0, 1.0]
  A1: [[-1.0, 0.5, 0.0], [0.0, 0.2, 1.0], [0.0, 0.0, -0.5]]
  B1: [0.0, 1.0, 1.0]
  C1: [1.0, 1.0, 0.5]
  p: 0.5
  q: -0.8
  q1: 1.0
  q2: 1.0
  c1: 0.1
  c2: 0.05
  tau: 0.2
  length: 1.0
gains:
  observer_poles: {X: [-1.0, -1.5], Y: [-1.0, -1.3, -1.6]}
  controller_poles: {X: [-0.8, -1.1], Y: [-0.8, -1.1, -1.4]}
initial:
  X: [1.0, -0.5]
  Y: [0.5, 0.0, -0.5]
  z: {sin: [1.0]}
  w: {cos: [0.0, 1.0]}
