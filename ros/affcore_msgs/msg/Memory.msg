# The participant's affective memory (a Gamma-GWR) after a chunk.
# When (the recording's epoch plus the simulated clock); frame_id <session>/participant.
std_msgs/Header header
# Its read-out: the mean of its neurons' labels (NaN before it is seeded).
affcore_msgs/Affect affect
# Its size.
uint32 neurons
