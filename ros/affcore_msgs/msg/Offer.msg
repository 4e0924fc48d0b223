# An Ultimatum-Game offer the robot made.
# When (the recording's epoch plus the simulated clock); frame_id <session>/nico.
std_msgs/Header header
# The round, from 1.
uint32 round
# The robot's and the participant's shares of the points, summing to 1.
float64 robot_share
float64 human_share
# The participant's share in points (of 100).
uint32 participant_points
