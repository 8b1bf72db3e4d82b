"""ros2 launch clhero_gait_controller gait_controller.launch.py [ideal_actuator:=true]

For full ROS 2 installs: the gait pattern interface, the command interface and check_mode, each in
its own process, with the parameters of config/gait_controller.yaml; ideal_actuator:=true adds the
ideal kinematic legs of clhero_sim_control (the nodes of the gait controller demo).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    default_params = PathJoinSubstitution([FindPackageShare("clhero_gait_controller"), "config",
                                           "gait_controller.yaml"])
    params = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="Parameters of the gait controller nodes"),
        DeclareLaunchArgument("ideal_actuator", default_value="false",
                              description="Start the ideal kinematic legs as the actuator interface"),
        Node(package="clhero_gait_controller", executable="gait_pattern_interface", parameters=[params],
             output="screen"),
        Node(package="clhero_gait_controller", executable="command_interface", parameters=[params],
             output="screen"),
        Node(package="clhero_gait_controller", executable="check_mode", parameters=[params], output="screen"),
        Node(package="clhero_sim_control", executable="ideal_actuator_interface", output="screen",
             condition=IfCondition(LaunchConfiguration("ideal_actuator"))),
    ])
