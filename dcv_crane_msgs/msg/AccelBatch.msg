# /dcv/payload/accel_batch: the plant's report of one control period (one per period).
#
# The accelerometer samples that arrived during the period (the observer's measurements)
# and the force the plant actually held over each of its steps (the observer's input).
# Sample i arrives at step k_sample + i and was taken at t = (k_sample + i) dt - tau;
# force i was held over [t_(k_force + i), t_(k_force + i + 1)). The arrays come before the
# scalars: an empty float64[] (no force in the first batch) then ends in no CDR padding.

# stamp: simulation time of the plant at publication (the period's last step, = /clock);
# frame_id: "payload"
std_msgs/Header header

# Id of the dcv-run system that made the batch ("" outside dcv-run); a node with a run id
# drops, and counts in /diagnostics, the batches of another run.
string run_id

# Step k at which samples[0] arrives (-).
int64 k_sample
# Delayed payload acceleration b_L''(t_(k_sample + i) - tau), one per step (m/s^2).
float64[] samples
# First step of forces[0] (-).
int64 k_force
# Crane force U held over step k_force + i (N).
float64[] forces

# Grid step dt (s).
float64 dt
# Steps so far over which the plant held an older force because the one commanded for the
# step's period was late (cumulative count, -).
uint64 deadline_misses
# Wall time from publishing the last sample of the previous period to the force of this
# batch's first period taking effect (s); NaN if none took effect.
float64 latency_s
# Plant wall clock (monotonic, from the start of the run) at publication (s).
float64 wall_s

# Other sensors' readings that arrived during the period (sim.sensors, the sensor seam),
# in arrival order; empty with the accelerometer alone.
Measurement[] measurements
