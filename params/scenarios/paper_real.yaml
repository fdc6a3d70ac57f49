# Suite scenario "paper_real" (docs/suite.md): the paper's task on a real crane in water.
# The paper's initial data, no current; the MoorDyn plant (the cable and payload in water:
# added mass Ca = 1, Morison drag, the passive payload sign); the design model with the
# added mass; tactical_lbl sensors (a 1 mg accelerometer and LBL fixes, the kalman
# estimator); the crane limited to 2.5 MN, 1 MN/s, 2 m/s and +-60 m. b_L is measured from
# the set point 0. Self-contained: usable alone as --params over the defaults.
/**:
  ros__parameters:
    sim:
      plant: moordyn
      sensors: position_fix,crane_state  # the fix and the crane drive's own readings
      duration: 120.0
    observer:
      estimator: kalman
    controller:
      law: mpc
    mpc:
      horizon: 40.0            # s: about half the crane-payload swing period in water
      step: 1.0                # s
      integral_band: 1.0       # m: the integral grows only within 1 m of the target, so the
                               # transfer's metres of error do not wind it up (docs/crane.md)
      load_walk: 1.0e-6        # the law's own filter (docs/crane.md), no current: its load
      force_walk: 1.0          # and the other force on the crane barely move
      filter_cable_std: 1.0    # m/s: the cable's swing at the first call is unknown
      filter_force_std: 1.0e3  # N: the drive applies the law's force
    model:
      payload_sign: passive
      added_mass: 1.0          # the design model's cable added mass (Ca = 1)
      payload_added_mass: 1.0  # the design model's payload added mass (Ca = 1)
      drag_speed: 0.2          # the design model's drag, linearised about 0.2 m/s: the
                               # payload's and cable's speed in still water (docs/crane.md)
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
