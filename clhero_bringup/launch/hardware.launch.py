"""ros2 launch clhero_bringup hardware.launch.py

Starts the processes of the bring-up profile "hardware" (config/bringup_hardware.yaml), exactly what
`ros2 run clhero_bringup clhero_bringup hardware` starts.
"""

from clhero_bringup.profiles import launch_description


def generate_launch_description():
    return launch_description("hardware")
