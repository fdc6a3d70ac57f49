# Sensor preset "nav_usbl": a navigation-grade accelerometer (bias 0.1 mg with a slow
# random walk, 20 ug/sqrt(Hz)) and USBL fixes from the vessel (0.2 % of slant range,
# 0.5 Hz), fused by the kalman estimator. 1 g = 9.80665 m/s^2.
/**:
  ros__parameters:
    sim:
      sensors: position_fix
    observer:
      estimator: kalman
    accelerometer:
      bias: 9.80665e-4          # 0.1 mg (m/s^2)
      bias_walk: 5.0e-6         # m/s^2/sqrt(s)
      noise_density: 1.96133e-4 # 20 ug/sqrt(Hz)
      scale_factor: 0.0
      quantisation: 0.0
      dropout_rate: 0.0
    position_fix:
      mode: usbl
      range_fraction: 0.002     # 2 m at 1000 m
      period: 2.0               # s
      processing_time: 0.2      # s, beside the acoustic travel
      outlier_rate: 0.0
      dropout_rate: 0.0
    kalman:
      accel_noise_density: 1.96133e-4
      bias_walk: 5.0e-6
      initial_position_std: 1.0
      initial_velocity_std: 0.01
      initial_bias_std: 2.0e-3
      fix_std: 2.0
      gate_sigma: 4.0
