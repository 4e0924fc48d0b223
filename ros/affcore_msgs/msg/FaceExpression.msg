# A command on NICO's topic nico/faceExpression/sendFaceExpression (ROS 1
# message type nicomsg/s), field for field.
# The preset: happiness, sadness, anger, disgust, surprise, fear, neutral
# or clear.
string param1
