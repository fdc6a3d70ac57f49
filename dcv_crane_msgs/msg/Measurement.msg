# One reading of a sensor of the sensor seam (sim.sensors), as the accel batch carries it.
# The arrays come before the scalars (and are never empty): the CDR of rmw_fastrtps and
# of rosbags then agree byte for byte.

# Name of the sensor that made it (its sim.sensors entry).
string sensor
# The reading, in the sensor's units (its documentation); at least one value.
float64[] value
# The variance of each value (as many as value); NaN where the sensor states none.
float64[] variance
# When the quantity was measured (s, simulation time).
float64 sample_time
# When the reading reached the estimator's side (s, simulation time, >= sample_time).
float64 arrival_time
