# Sensor preset "tactical_lbl": a tactical-grade accelerometer (bias 1 mg, 100 ug/sqrt(Hz))
# and LBL fixes (sigma 0.2 m, 0.5 Hz), fused by the kalman estimator.
/**:
  ros__parameters:
    sim:
      sensors: position_fix
    observer:
      estimator: kalman
    accelerometer:
      bias: 9.80665e-3          # 1 mg (m/s^2)
      bias_walk: 2.0e-5         # m/s^2/sqrt(s)
      noise_density: 9.80665e-4 # 100 ug/sqrt(Hz)
      scale_factor: 0.0
      quantisation: 0.0
      dropout_rate: 0.0
    position_fix:
      mode: lbl
      sigma: 0.2                # m
      period: 2.0               # s
      processing_time: 0.2      # s
      outlier_rate: 0.0
      dropout_rate: 0.0
    kalman:
      accel_noise_density: 9.80665e-4
      bias_walk: 2.0e-5
      initial_position_std: 1.0
      initial_velocity_std: 0.01
      initial_bias_std: 2.0e-2
      fix_std: 0.2
      gate_sigma: 4.0
