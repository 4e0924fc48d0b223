# The robot's intrinsic mood (a Gamma-GWR) after a chunk.
# When (the recording's epoch plus the simulated clock); frame_id <session>/nico.
std_msgs/Header header
# Its read-out (NaN before it is seeded).
affcore_msgs/Affect affect
# Its size.
uint32 neurons
