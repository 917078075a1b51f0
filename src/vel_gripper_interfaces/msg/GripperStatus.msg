# The driver's state in one message. Published transient local (depth 1) on every
# change and at a steady rate.

# stamp: when the state was sampled; frame_id: empty.
std_msgs/Header header
# "full" (tendon free, every fold bends) or "tip" (tendon locked).
string mode
# Folds free to bend, per finger [count].
uint8 free_folds
# Proximal folds held by the tendon lock, per finger [count].
uint8 locked_folds
# Commanded pressure [kPa, gauge].
float64 setpoint_kpa
# Measured pressure [kPa, gauge].
float64 measured_kpa
# Tendon lock (stepper) state: homed since start-up or the last home_tendon,
# lock engaged, and moving now.
bool tendon_homed
bool tendon_engaged
bool tendon_moving
# Names of the latched faults (cleared by the recover service); empty when healthy.
string[] faults
