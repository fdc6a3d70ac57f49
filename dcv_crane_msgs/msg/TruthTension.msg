# /dcv/truth/tension: the cable's tension along it at t_k, every sim.truth_decimation steps
# (with /dcv/truth/state). The plant's own nodes: the linear plant's grid (uniform T0, the
# design model's), the MoorDyn line's nodes (its weight in water and its dynamics).

# stamp: t_k (simulation time); frame_id: "plant"
std_msgs/Header header

# Time t_k (s).
float64 t

# Still-water depth of each node below the crane (m), from the crane (0) to the payload.
float64[] depth
# Tension at each node (N), same order.
float64[] tension
