# A request of NICO's speech service nico/text_to_speech/say (service type
# nicomsg/SayText), field for field, recorded as a message: ROS bags record
# topics, and a bridge calls the service with these fields.
string text
# Language of the voice (gTTS), e.g. en-GB.
string language
# Pitch shift in octaves.
float64 pitch
# Speed factor.
float64 speed
# Whether the call returns only when the robot has spoken.
bool blocking
