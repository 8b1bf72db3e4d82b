cmake_minimum_required(VERSION 3.8)
project(clhero_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ArgConstraint.msg"
  "msg/ArgDeclaration.msg"
  "msg/BeltSpeed.msg"
  "msg/DriveError.msg"
  "msg/GaitManagerStatus.msg"
  "msg/LegCommand.msg"
  "msg/LegState.msg"
  "msg/LockstepAck.msg"
  "msg/LockstepTick.msg"
  "msg/OffsetSetting.msg"
  "msg/OperatorHeartbeat.msg"
  "msg/OperatorLink.msg"
  "msg/PatternCommand.msg"
  "msg/PatternInfo.msg"
  "msg/PatternState.msg"
  "msg/SimulationStatus.msg"
  "srv/ChangeGaitPattern.srv"
  "srv/GaitPatternControl.srv"
  "srv/GetDriveErrors.srv"
  "srv/InjectDriveFault.srv"
  "srv/LegCommandRequest.srv"
  "srv/RegisterGaitPattern.srv"
  "srv/ResetOdometry.srv"
  "srv/SetRobotPose.srv"
  "srv/StepSimulation.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
