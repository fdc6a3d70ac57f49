rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - float64_layout_bag_0.mcap
  duration:
    nanoseconds: 499561732
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 120
  topics_with_message_count:
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 26
  - topic_metadata:
      name: /dcv/payload/accel
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 0
  - topic_metadata:
      name: /dcv/payload/accel_batch
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 26
  - topic_metadata:
      name: /dcv/crane/force
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 25
  - topic_metadata:
      name: /dcv/observer/state
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 5
  - topic_metadata:
      name: /dcv/observer/physical
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 5
  - topic_metadata:
      name: /dcv/truth/summary
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 26
  - topic_metadata:
      name: /dcv/truth/state
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 6
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 1
  - topic_metadata:
      name: /parameter_events
      type: rcl_interfaces/msg/ParameterEvent
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
    message_count: 0
  compression_format: ''
  compression_mode: ''
  files:
  - path: float64_layout_bag_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 499561732
    message_count: 120
  custom_data:
    model.L: '1000.0'
    model.R_D: '0.2'
    model.E: '4000000000.0'
    model.rho: '8.02'
    model.M0: '1000000.0'
    model.ML: '400000.0'
    model.g: '9.8'
    model.d_c: '0.5'
    model.h_c: '10.0'
    model.D_c: '5.0'
    model.d_L: '200000.0'
    model.d0: '800000.0'
    model.rho_s: '1024.0'
    model.payload_sign: paper
    delay.tau: '0.1'
    controller.period: '0.02'
    gains.L0: '0.05'
    gains.L1: '0.1'
    gains.F0: '857000.0'
    gains.F1: '0.0'
    disturbance.enabled: 'true'
    disturbance.scale: per_mass
    disturbance.P_min: '1.6'
    disturbance.P_max: '2.4'
    disturbance.P0: '2.0'
    disturbance.mu: '0.0'
    disturbance.noise_std: '0.1'
    disturbance.C_d: '1.0'
    disturbance.A_D: '400.0'
    disturbance.S_t: '0.2'
    disturbance.phase: '3.141592653589793'
    disturbance.full_depth: '300.0'
    disturbance.bottom_fraction: '0.1'
    disturbance.seed: '1'
    initial.z_amplitude: '4.0'
    initial.w_amplitude: '4.0'
    initial.b0: '0.0'
    initial.bL: '0.0'
    sim.dt: '0.01'
    sim.duration: '0.5'
    sim.mode: lockstep
    sim.force_timeout: '0.5'
    sim.truth_decimation: '10'
    sim.start_subscribers: '1'
    sim.measurement_noise_std: '0.0'
    sim.noise_seed: '2'
    controller.law: paper
    controller.saturation: '0.0'
    controller.filter_omega_c: '0.0'
    controller.payload_setpoint: '0.0'
    positioning.q_b: '1000000.0'
    positioning.r: 1e-10
    positioning.q_cable: '1.0'
    positioning.q_kinetic: '0.0'
    positioning.n_design: '100'
    positioning.u_max: '6700000.0'
    positioning.absorb_gain: '0.0'
    positioning.absorb_after: '40.0'
    positioning.absorb_ramp: '5.0'
    constant.force: '0.0'
    dcv.scenario_format: '1'
    dcv.control: paper
    dcv.constant_force: '0.0'
    dcv.source: dcv-sim
    complete: 'true'
    t_end_s: '0.4995617316817194'
    duration_requested_s: '0.4995617316817194'
  ros_distro: jazzy
