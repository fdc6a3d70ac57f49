# /dcv/general/output_batch: the plant's report of one step of a general system
# (dcv-run --system FILE, docs/general_systems.md), the AccelBatch of the vector plant.
#
# The measurement of a general system is the pair (y, y') = (C1 Y, C1 Y') at t - tau, two
# scalars per step whatever m (y_out is one row C1), so the batch carries two arrays where
# the DCV's carries one. Sample i arrives at step k_sample + i; none arrives before step
# n_delay (the arrays are then empty): the observer steps to the step of the stamp
# (k = stamp / dt) and updates without a sample. Force i was held over
# [t_(k_force + i), t_(k_force + i + 1)).

# stamp: simulation time t_k of the plant at publication (= /clock); frame_id: "payload"
std_msgs/Header header

# Id of the dcv-run system that made the batch ("" outside dcv-run).
string run_id

# Step k at which outputs[0] arrives (-).
int64 k_sample
# Delayed output y = C1 Y(t_(k_sample + i) - tau), one per step (the file's units).
float64[] outputs
# Its derivative y' = C1 Y'(t_(k_sample + i) - tau), one per step (units per s).
float64[] output_rates
# First step of forces[0] (-).
int64 k_force
# Input U held over step k_force + i (the file's units; N for the DCV preset).
float64[] forces

# Grid step dt = 1 / (N q1) (s).
float64 dt
# Plant wall clock (monotonic, from the start of the run) at publication (s).
float64 wall_s
