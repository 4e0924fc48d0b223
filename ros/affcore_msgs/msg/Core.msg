# The robot's affective core in a chunk: its personality condition and
# what its two Gamma-GWRs answered for the chunk.
# When (the recording's epoch plus the simulated clock); frame_id <session>/nico.
std_msgs/Header header
# The condition, e.g. patient-excitatory or impatient-inhibitory.
string condition
# Chunks since the session began (the time-perception core's clock).
uint32 clock
# The time-perception core's best-matching units.
affcore_msgs/Affect[] time_perception
# The social-conditioning core's best-matching units.
affcore_msgs/Affect[] social_conditioning
