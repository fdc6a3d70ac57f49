# Sensor preset "mems_usbl": a MEMS accelerometer (bias 5 mg, 150 ug/sqrt(Hz)) and USBL
# fixes from the vessel (0.2 % of slant range, 0.5 Hz), fused by the kalman estimator.
/**:
  ros__parameters:
    sim:
      sensors: position_fix
    observer:
      estimator: kalman
    accelerometer:
      bias: 4.903325e-2         # 5 mg (m/s^2)
      bias_walk: 5.0e-5         # m/s^2/sqrt(s)
      noise_density: 1.4709975e-3  # 150 ug/sqrt(Hz)
      scale_factor: 0.0
      quantisation: 0.0
      dropout_rate: 0.0
    position_fix:
      mode: usbl
      range_fraction: 0.002
      period: 2.0
      processing_time: 0.2
      outlier_rate: 0.0
      dropout_rate: 0.0
    kalman:
      accel_noise_density: 1.4709975e-3
      bias_walk: 5.0e-5
      initial_position_std: 1.0
      initial_velocity_std: 0.01
      initial_bias_std: 0.1
      fix_std: 2.0
      gate_sigma: 4.0
