# Wang & Krstic, Section 6: the DCV of Table 1, the paper's gains, disturbance and
# simulation settings. ROS 2 parameter format: read by every node
# (--ros-args --params-file) and by the offline core (dcv_control.core.config).
# Doubles are written as doubles (1.0, not 1).
/**:
  ros__parameters:
    model:
      L: 1000.0          # cable length (m)
      R_D: 0.2           # cable diameter (m)
      E: 4.0e9           # cable Young's modulus (N/m^2), unused by the linear model
      rho: 8.02          # cable linear density (kg/m)
      M0: 1.0e6          # crane mass (kg)
      ML: 4.0e5          # payload mass (kg)
      g: 9.8             # gravity (m/s^2)
      d_c: 0.5           # cable damping (N s/m^2)
      h_c: 10.0          # payload height (m)
      D_c: 5.0           # payload diameter (m)
      d_L: 2.0e5         # payload damping (N s/m)
      d0: 8.0e5          # crane damping (N s/m)
      rho_s: 1024.0      # seawater density (kg/m^3)
      added_mass: 0.0    # cable added-mass coefficient in the design model (0 = the paper)
      payload_added_mass: 0.0  # payload added-mass coefficient in the design model (0 = the paper)
      drag_speed: 0.0    # m/s, the model's drag linearised about this speed (0 = the paper)
      drag_cd: 1.2       # the model's cable normal drag coefficient
      payload_drag_cd: 1.0  # the model's payload drag coefficient
      payload_sign: paper  # paper (+T0 u_x(L), eq:5.5 as printed) | passive (-T0 u_x(L))
    delay:
      tau: 0.1           # acoustic sensor delay (s)
    gains:
      # The paper's L0, L1, F0. F1 is the tuned default 0.0: the paper's F1 = -2.9e6
      # (params/gains_paper.yaml) makes the boundary kernels Kbar1..Kbar3 grow like
      # exp(5.8e4) (docs/controller.md), and is not Hurwitz for the passive sign.
      L0: 0.05           # observer gain at the crane ODE (1/s)
      L1: 0.1            # observer gain at the payload ODE (1/s)
      F0: 8.57e5         # controller gain on Z^ (N s/m)
      F1: 0.0            # controller gain on Y^ (-), valid for both signs in (-51.58, 49.58)
    controller:
      period: 0.01       # control period (s): one force per period, held over it; a whole number of sim.dt
      law: paper         # the crane force law: paper (the paper's, default) | positioning | off | constant
      saturation: 0.0    # |U| <= saturation (N); 0 = off
      autostart: true    # the lifecycle controller configures and activates itself; false: wait for a manager
      filter_omega_c: 0.0  # paper law: cut-off of the low-pass Omega (rad/s); 0 = automatic
      payload_setpoint: 0.0  # positioning law: payload position to hold (m); its positioning.*
                             # weights and its force bound u_max = 6.7e6 N are the law's defaults
    setpoint:            # the placing laws' set point: setpoint.initial, then payload_setpoint
      initial: 0.0       # the set point before move_at (m)
      move_at: 0.0       # s after the law's first call; 0 = payload_setpoint from the start
    disturbance:
      enabled: true
      scale: per_mass    # per_mass: f/rho (eq:5.3) | literal: f added to z_t, w_t as printed (eq:x2-x3)
      P_min: 1.6         # current speed bounds (m/s)
      P_max: 2.4
      P0: 2.0            # initial surface current (m/s)
      mu: 0.0            # Gauss-Markov rate (1/s)
      noise_std: 0.1     # white-noise intensity of the Gauss-Markov process (m/s^1.5)
      C_d: 1.0           # drag coefficient
      A_D: 400.0         # amplitude of the oscillating drag
      S_t: 0.2           # Strouhal number
      phase: 3.141592653589793  # phase angle (rad)
      full_depth: 300.0  # current is P(t) down to this depth (m), then declines linearly
      bottom_fraction: 0.1  # P(L,t) = bottom_fraction P(t)
      seed: 1
    initial:
      z_amplitude: 4.0   # z(x,0) = z_amplitude sin(pi x / L)  (m/s)
      w_amplitude: 4.0   # w(x,0) = w_amplitude cos(pi x / L)  (m/s)
      b0: 0.0            # crane displacement (m)
      bL: 0.0            # payload displacement (m)
      settled: false     # moordyn: start in the static equilibrium of the current (payload at bL)
    sim:
      dt: 0.001          # nominal time step (s); the grid uses dt = L / (N c), N = round(L/(c dt))
      duration: 20.0     # run length (s)
      start_time: 0.0    # the run's first instant (s): plant time, stamps and node clocks start here
      mode: lockstep     # lockstep | realtime | open_loop
      force_timeout: 0.5 # lockstep wait for the force of a step (wall s)
      truth_decimation: 100  # full-state ground truth every this many steps
      start_subscribers: 1   # step 0 waits until the accelerometer has this many subscribers
      recorders: 0           # recorders of every topic each publisher waits for (dcv-run: 1)
      measurement_noise_std: 0.0  # accelerometer noise (m/s^2)
      noise_seed: 2
      realtime_priority: 20  # realtime mode: SCHED_FIFO priority of the nodes (1-99; without root: a warning); 0 = off
      plant: linear      # plant backend: linear (the exact characteristic plant of the design model)
      sensors: ""        # optional sensors besides the accelerometer, comma-separated: crane_state, position_fix
    observer:
      estimator: paper   # the state estimator: paper (the paper's delay-compensated observer) | kalman (docs/sensing.md)
    crane_state:         # the crane_state sensor (sim.sensors: crane_state)
      rate: 10.0         # readings per second (Hz)
      position_std: 0.01 # position noise (m)
      velocity_std: 0.005  # velocity noise (m/s)
    crane:               # the crane drive's limits, enforced by the plant (docs/crane.md); 0 = none
      force_max: 0.0     # |applied force| (N); controller.saturation 0 takes it as the law's bound
      force_rate_max: 0.0  # |d applied force / dt| (N/s)
      speed_max: 0.0     # |crane velocity| (m/s)
      stroke: 0.0        # |crane position - its position at the start| (m)
    accelerometer:       # the payload accelerometer's errors (all 0.0: the ideal sensor, the paper's)
      bias: 0.0          # constant bias (m/s^2)
      bias_walk: 0.0     # bias random-walk density (m/s^2/sqrt(s))
      noise_density: 0.0 # white-noise density (m/s^2/sqrt(Hz))
      scale_factor: 0.0  # scale-factor error (-)
      quantisation: 0.0  # resolution (m/s^2); 0 = none
      dropout_rate: 0.0  # probability that a sample is lost
    position_fix:        # the acoustic payload position fix (sim.sensors: position_fix)
      mode: usbl         # usbl: std range_fraction x slant range | lbl: std sigma
      range_fraction: 0.002  # usbl: std / slant range (-)
      sigma: 0.2         # lbl: std (m)
      period: 2.0        # time between fixes (s)
      processing_time: 0.1   # latency beyond the acoustic travel slant / sound_speed (s)
      sound_speed: 1500.0    # m/s
      outlier_rate: 0.0  # probability that a fix is off by +-outlier_size
      outlier_size: 30.0 # m
      dropout_rate: 0.0  # probability that a fix is lost
      outage_start: 0.0  # an outage: no fix taken in [start, start + duration) (s)
      outage_duration: 0.0
    kalman:              # observer.estimator: kalman, its model of the sensors
      accel_noise_density: 2.0e-4  # m/s^2/sqrt(Hz)
      bias_walk: 1.0e-5  # m/s^2/sqrt(s)
      initial_position_std: 1.0   # m
      initial_velocity_std: 0.01  # m/s
      initial_bias_std: 0.05      # m/s^2
      fix_std: 2.0       # std of a fix that states none (m)
      gate_sigma: 4.0    # innovations beyond this many std are gated out; 0 = no gate
      history: 5.0       # fixes older than this at arrival are refused as stale (s)
      crane_velocity_gain: 1.0  # share of a crane_state velocity innovation taken into X^ (sim.sensors: crane_state); 0 = not fused
    system:
      file: ""           # a general system (params/systems/*.yaml) run by the nodes instead of the DCV; "" = the DCV
      cells: 0           # with file: grid cells N (0 = dt closest to 1 ms)
    viz:
      lateral_scale: 20.0  # cable topics and animations: lateral displacement drawn x this (docs/visualisation.md)
      rate: 10.0         # cable topics per second of simulation time (Hz); 0 = none
      live_port: 0       # plant_sim / observer: Foxglove WebSocket on localhost at this port (+1 observer); 0 = off
    moordyn:             # sim.plant moordyn: the cable as a MoorDyn line (docs/plant_validation.md)
      segments: 40       # line segments
      dt: 0.002          # MoorDyn's own step (s); each model step is split into whole substeps <= this
      axial_damping: 0.8 # internal axial damping, fraction of critical per segment (MoorDyn BA = -zeta)
      offset_limit: 300.0  # largest |b_L - b0| (m) before the run stops (out of range)
    hydro:               # Morison coefficients of the MoorDyn plant
      cable_cd_normal: 1.2
      cable_ca_normal: 1.0
      cable_cd_tangential: 0.0
      cable_ca_tangential: 0.0
      cable_diameter: 0.0  # volume-equivalent diameter (m); 0 = model.R_D
      payload_cd: 1.0    # on D_c h_c
      payload_ca: 1.0    # on pi/4 D_c^2 h_c
    current:             # ocean current of the MoorDyn plant
      speed: 0.0         # at the surface (m/s)
      direction: 0.0     # heading from the lateral axis of b0, b_L (deg)
      profile: uniform   # uniform | linear | power
      bottom_fraction: 0.1  # linear: speed at depth L / surface speed
      exponent: 0.14285714285714285  # power: (1 - depth/water_depth)^exponent
      water_depth: 2000.0  # power: water depth of the profile (m)
      ramp_to: 0.0       # speed the current ramps to (m/s)
      ramp_start: 0.0    # start of the ramp (s)
      ramp_time: 0.0     # ramp duration (s); 0 = no ramp
