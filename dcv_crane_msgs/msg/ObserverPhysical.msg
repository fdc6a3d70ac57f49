# /dcv/observer/physical: the observer's estimate in physical terms at t_k, every
# sim.truth_decimation steps. Cable at depths x_j = j L / N, j = 0..N.

# stamp: t_k (simulation time); frame_id: "cable"
std_msgs/Header header

# Time of the estimate t_k (s).
float64 t
# X^: crane velocity b0' (m/s).
float64 crane_velocity
# Y^: payload velocity b_L' (m/s).
float64 payload_velocity
# b_L^: payload displacement (m).
float64 payload_displacement

# Cable velocity u_t^(x_j) = (z^ + w^) / 2, N + 1 values (m/s).
float64[] cable_velocity
# Cable slope u_x^(x_j) = (w^ - z^) / (2 c), N + 1 values (-).
float64[] cable_slope
# Delay line v^(1 + i / n_delay) = C1 Y^(t - i dt), n_delay + 1 values (m/s).
float64[] delay_line
