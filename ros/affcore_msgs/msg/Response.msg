# The participant's answer to an offer.
# The round, from 1.
uint32 round
# Whether the participant accepted.
bool accepted
# The participant's share of the offer answered.
float64 human_share
