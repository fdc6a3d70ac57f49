# /dcv/observer/state: the observer's estimate at t_k, once per control period (its first
# step k = j m). Riemann variables z = u_t - c u_x and w = u_t + c u_x on the grid
# x_j = j L / N, j = 0..N; delay line v(1 + i / n_delay) = C1 Y(t - i dt), i = 0..n_delay.

# stamp: t_k (simulation time; the stamp of the force this estimate feeds);
# frame_id: "cable"
std_msgs/Header header

# Id of the dcv-run system that made the estimate ("" outside dcv-run).
string run_id

# Time of the estimate t_k = k dt (s), as the observer computed it.
float64 t
# X^: crane velocity b0' (m/s).
float64 crane_velocity
# Y^: payload velocity b_L' (m/s).
float64 payload_velocity
# b_L^: payload displacement (m).
float64 payload_displacement

# z^(x_j), j = 0..N (N + 1 values, m/s).
float64[] z
# w^(x_j), j = 0..N (N + 1 values, m/s).
float64[] w
# v^(1 + i / n_delay), i = 0..n_delay (n_delay + 1 values, m/s).
float64[] v

# Var b_L^ (m^2) from an estimator that keeps a covariance (observer.estimator: kalman);
# NaN: none (the paper's observer). Appended: a message recorded before it has none,
# and decodes with NaN.
float64 payload_displacement_variance

# b0^: crane position (m) from the crane's own readings (observer.estimator: kalman with
# sim.sensors: crane_state); NaN: none. Appended after the variance, NaN when absent.
float64 crane_position
