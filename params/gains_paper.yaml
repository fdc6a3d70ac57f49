# The paper's gain preset (Section 6.2): L0 = 0.05, L1 = 0.1, F0 = 8.57e5, F1 = -2.9e6.
# Layer it over dcv_paper.yaml: --params params/dcv_paper.yaml --params params/gains_paper.yaml
# (ROS: two --params-file arguments). The controller refuses it: see docs/controller.md.
/**:
  ros__parameters:
    gains:
      L0: 0.05
      L1: 0.1
      F0: 8.57e+5
      F1: -2.9e+6
