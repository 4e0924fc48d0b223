# The robot's intrinsic mood (a Gamma-GWR) after a chunk.
# Its read-out (NaN before it is seeded).
affcore_msgs/Affect affect
# Its size.
uint32 neurons
