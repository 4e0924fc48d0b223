cmake_minimum_required(VERSION 3.8)
project(affcore_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Affect.msg"
  "msg/Core.msg"
  "msg/CrowdProgress.msg"
  "msg/FaceExpression.msg"
  "msg/Memory.msg"
  "msg/Mood.msg"
  "msg/Offer.msg"
  "msg/Perception.msg"
  "msg/Response.msg"
  "msg/SayTextRequest.msg"
  "msg/Sensed.msg"
  "msg/SetAngle.msg"
  DEPENDENCIES std_msgs
)

ament_package()
