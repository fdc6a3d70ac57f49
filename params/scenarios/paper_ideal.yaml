# Suite scenario "paper_ideal" (docs/suite.md): the paper's nominal task as the package ran
# it before the realistic scenarios. The paper's initial data, the paper's payload sign,
# no disturbance, the exact characteristic plant (sim.plant linear) on the paper's model,
# the paper's ideal sensor (params/sensors/ideal.yaml inlined), no crane limits.
# Self-contained: usable alone as --params over the defaults (docs/parameters.md).
/**:
  ros__parameters:
    sim:
      plant: linear
      duration: 120.0
      # params/sensors/ideal.yaml
      sensors: ""
    disturbance:
      enabled: false
    observer:
      estimator: paper
    accelerometer:
      bias: 0.0
      bias_walk: 0.0
      noise_density: 0.0
      scale_factor: 0.0
      quantisation: 0.0
      dropout_rate: 0.0
