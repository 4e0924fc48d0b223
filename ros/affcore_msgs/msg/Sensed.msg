# What a live participant's camera and microphone gave in one 500 ms chunk
# (the participant's page sends it; the face is on the topic beside it as
# an image).
# When (the recording's epoch plus the simulated clock); frame_id participant.
std_msgs/Header header
# The page's count of chunks, from 1.
uint64 chunk
# Whether a face was found; its detector score and its box (x, y, width,
# height as fractions of the frame; empty without a face).
bool face
float32 score
float32[] bounds
# The expression model's categories and their probabilities (empty
# without a face).
string[] categories
float64[] probabilities
# The probabilities' arousal-valence on the circumplex (NaN without a
# face).
affcore_msgs/Affect affect
# The chunk's audio: samples a second, their RMS (full scale 1) and the
# samples (0, NaN and empty without a microphone).
uint32 sample_rate
float32 rms
int16[] samples
