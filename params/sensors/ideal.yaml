# Sensor preset "ideal": the paper's sensor, an exact accelerometer delayed tau, and the
# paper's observer. Layer it over a scenario: --params params/dcv_paper.yaml
# --params params/sensors/ideal.yaml. Every number of the paper's runs is unchanged.
/**:
  ros__parameters:
    sim:
      sensors: ""
    observer:
      estimator: paper
    accelerometer:
      bias: 0.0
      bias_walk: 0.0
      noise_density: 0.0
      scale_factor: 0.0
      quantisation: 0.0
      dropout_rate: 0.0
