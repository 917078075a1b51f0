# Field definitions identical to upstream control_msgs (Jazzy), so the type hash matches.
# Target position (gap in m for a parallel gripper; this project: finger bend angle in rad).
float64 position
# Effort limit (N for a parallel gripper); 0 or less: no limit.
float64 max_effort
