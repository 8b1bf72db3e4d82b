"""ros2 launch clhero_gait_controller hardware.launch.py

Starts the processes of the bring-up profile "hardware" (config/bringup_hardware.yaml), exactly what
`ros2 run clhero_gait_controller clhero_bringup hardware` starts.
"""

from clhero_gait_controller.bringup import launch_description


def generate_launch_description():
    return launch_description("hardware")
