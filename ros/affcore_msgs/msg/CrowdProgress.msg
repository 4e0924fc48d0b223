# Where a crowd of concurrent sessions (or a run's shard of it) stands
# after a 500 ms chunk.
# When (the recording's epoch plus the simulated clock); frame_id crowd.
std_msgs/Header header
# The chunk, from 0.
uint32 chunk
# The crowd's sessions (the shard's, for a shard).
uint32 sessions
# Sessions that are over: their negotiation ended, or a fault stopped them.
uint32 done
# Negotiations that ended with an accepted offer.
uint32 accepted
# Sessions a fault stopped.
uint32 faulted
