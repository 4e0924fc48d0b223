# What the robot perceived of the participant in one 500 ms chunk: the
# Perception-GWR's winners for the chunk's MCCNN feature, nearest first.
uint8 FEATURE=0
uint8 MISSING=1
uint8 ENDED=2

# When (the recording's epoch plus the simulated clock); frame_id <session>/participant.
std_msgs/Header header
# FEATURE: face and voice gave a feature; MISSING: no feature this chunk;
# ENDED: the participant's clip has ended.
uint8 chunk
# The winners' mean (NaN unless chunk is FEATURE).
affcore_msgs/Affect mean
# The winners' labels, nearest first (empty unless chunk is FEATURE).
affcore_msgs/Affect[] winners
