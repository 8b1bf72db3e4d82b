"""ros2 launch clhero_gait_controller teleop.launch.py

Starts the processes of the bring-up profile "teleop" (config/bringup_teleop.yaml), exactly what
`ros2 run clhero_gait_controller clhero_bringup teleop` starts.
"""

from clhero_gait_controller.bringup import launch_description


def generate_launch_description():
    return launch_description("teleop")
