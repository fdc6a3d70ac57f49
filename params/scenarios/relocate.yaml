# Suite scenario "relocate" (docs/suite.md): move the payload 10 m upstream and hold it.
# The MoorDyn plant starts settled in a steady 0.5 m/s current (towards +b; the payload
# over 0, the crane upstream by the offset); the set point moves from 0 to -10 m (against
# the current, in the control plane) at the start. The realistic crane, design model and
# tactical_lbl sensors of paper_real.yaml. Self-contained: usable alone as --params over
# the defaults.
/**:
  ros__parameters:
    sim:
      plant: moordyn
      sensors: position_fix,crane_state  # the fix and the crane drive's own readings
      duration: 300.0
    observer:
      estimator: kalman
      payload_velocity_at_start: 0.0  # the settled payload is at rest
    initial:
      settled: true
      bL: 0.0
      z_amplitude: 0.0
      w_amplitude: 0.0
    current:
      speed: 0.5               # m/s at the surface, uniform with depth, towards +b
      direction: 0.0
    controller:
      law: mpc
      payload_setpoint: -10.0  # m: 10 m upstream
    setpoint:
      initial: 0.0
      move_at: 0.0             # the set point is -10 m from the law's first call
    mpc:
      horizon: 40.0            # s: about half the crane-payload swing period in water
      step: 1.0                # s
      r_v: 0.5                 # a gentler force rate: station keeping, not a transfer
      q_X: 1.0                 # damp the crane's own motion
      load_walk: 2.0           # the law's own filter, with a current's load (docs/crane.md)
      load_rate_walk: 0.02     # N/m/s/sqrt(s): a current that strengthens steadily
      filter_load_known: true  # the load is the change since the first call: zero then
      filter_rate_hold: true   # a transfer's own drag is not a strengthening current
      filter_rate_std: 0.3     # N/m/s: the law cannot know at its first call whether the
                               # current is changing (0.3: 1 m/s gaining 0.07 m/s a minute)
      filter_position_std: 0.1 # m: the kalman estimate's b_L^, fixes averaged with the IMU
      filter_payload_velocity_std: 0.2  # m/s: Y^ carries the accelerometer's bias until
                               # the fixes teach it (1 mg: 0.01 m/s per second); docs/crane.md
      filter_force_std: 1.0e3  # N: the drive applies the law's force (docs/crane.md)
      force_walk: 100.0        # N/sqrt(s): the other force on the crane barely moves;
                               # a strengthening current's pull is the load's
      setpoint_rate: 0.3       # m/s: the reference walks to the new target (docs/crane.md)
      setpoint_lag: 30.0       # s: and slows down within 9 m of it
    model:
      payload_sign: passive
      added_mass: 1.0          # the design model's cable added mass (Ca = 1)
      payload_added_mass: 1.0  # the design model's payload added mass (Ca = 1)
      drag_speed: 0.5          # the design model's drag, linearised about 0.5 m/s (docs/crane.md,
                               # docs/sensing.md: the observer's gains grow as exp(c1 L / c))
    disturbance:
      enabled: false           # the paper's disturbance; the current is MoorDyn's own
    hydro:                     # the plant's: Ca = 1, Morison drag (the defaults, stated)
      cable_cd_normal: 1.2
      cable_ca_normal: 1.0
      payload_cd: 1.0
      payload_ca: 1.0
    crane:
      force_max: 2.5e6         # N
      force_rate_max: 1.0e6    # N/s
      speed_max: 2.0           # m/s
      stroke: 60.0             # m either side of the crane's position at the start
    # params/sensors/tactical_lbl.yaml inlined (test/test_suite.py keeps it equal)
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
