# Layered over params/dcv_paper.yaml to record test/data/float64_layout_bag (dcv-sim of
# commit 331cff2, the last with the std_msgs/Float64MultiArray layout).
/**:
  ros__parameters:
    sim:
      dt: 0.01
      duration: 0.5
      truth_decimation: 10
    controller:
      period: 0.02
