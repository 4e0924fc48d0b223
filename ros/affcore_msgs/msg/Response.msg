# The participant's answer to an offer.
# When (the recording's epoch plus the simulated clock); frame_id <session>/participant.
std_msgs/Header header
# The round, from 1.
uint32 round
# Whether the participant accepted.
bool accepted
# The participant's share of the offer answered.
float64 human_share
