# /dcv/truth/state: the full plant state at t_k, every sim.truth_decimation steps.
# Riemann variables z = u_t - c u_x and w = u_t + c u_x at depths x_j = j L / N, j = 0..N.

# stamp: t_k (simulation time); frame_id: "plant"
std_msgs/Header header

# Time t_k (s).
float64 t
# X = b0': crane velocity (m/s).
float64 crane_velocity
# Y = b_L': payload velocity (m/s).
float64 payload_velocity
# b0: crane displacement (m).
float64 crane_displacement
# b_L: payload displacement (m).
float64 payload_displacement

# z(x_j), j = 0..N (N + 1 values, m/s).
float64[] z
# w(x_j), j = 0..N (N + 1 values, m/s).
float64[] w
