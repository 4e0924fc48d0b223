# A command on NICO's topic /nico/motion/setAngle (ROS 1 message type
# nicomsg/sff), field for field: ROS 2 type names must be CamelCase, so
# nicomsg's sff has no ROS 2 name of its own.
# The joint, e.g. head_y.
string param1
# The angle in degrees, within the joint's limit.
float64 param2
# The fraction of the joint's maximum speed, in [0, 1].
float64 param3
