# One step of the plant's ground truth (a row of /dcv/truth/summary).

# Time t_k of the step (s).
float64 t
# X = b0': crane velocity (m/s).
float64 crane_velocity
# Y = b_L': payload velocity (m/s).
float64 payload_velocity
# b0: crane displacement (m).
float64 crane_displacement
# b_L: payload displacement (m).
float64 payload_displacement
# Cable energy rho/8 (||w + z||^2 + ||w - z||^2) (J).
float64 cable_energy
# Undelayed payload acceleration b_L''(t_k) (m/s^2).
float64 payload_acceleration
# Force U applied over [t_k, t_k + dt) (the previous step's before it is known) (N).
float64 force
