# /dcv/general/estimate and /dcv/general/truth_state: the state of a general system
# (X in R^n, Y in R^m, Riemann variables z, w on the grid x_j = j / N, j = 0..N;
# docs/general_systems.md), the observer's estimate or the plant's ground truth at t_k.

# stamp: t_k (simulation time; for the estimate, the stamp of the force it feeds);
# frame_id: "cable"
std_msgs/Header header

# Id of the dcv-run system that made the state ("" outside dcv-run).
string run_id

# Time t_k = k dt (s).
float64 t
# X (n values): the proximal ODE's state.
float64[] x
# Y (m values): the distal ODE's state.
float64[] y
# z(x_j), j = 0..N (N + 1 values).
float64[] z
# w(x_j), j = 0..N (N + 1 values).
float64[] w
