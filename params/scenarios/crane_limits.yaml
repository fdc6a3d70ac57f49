# The paper's task on a crane with a real drive (docs/crane.md): the paper's initial data,
# the passive hanging cable, no disturbance, the crane limited to 2.5 MN, 1 MN/s, 2 m/s and
# +-60 m. The constrained law plans within the limits; any law's force is limited by the
# plant's drive. Unset parameters take the schema's defaults (docs/parameters.md).
/**:
  ros__parameters:
    model:
      payload_sign: passive
    disturbance:
      enabled: false
    crane:
      force_max: 2.5e6       # N
      force_rate_max: 1.0e6  # N/s
      speed_max: 2.0         # m/s
      stroke: 60.0           # m either side of the crane's position at the start
    controller:
      law: mpc
    sim:
      duration: 60.0
