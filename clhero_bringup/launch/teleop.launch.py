"""ros2 launch clhero_bringup teleop.launch.py

Starts the processes of the bring-up profile "teleop" (config/bringup_teleop.yaml), exactly what
`ros2 run clhero_bringup clhero_bringup teleop` starts.
"""

from clhero_bringup.profiles import launch_description


def generate_launch_description():
    return launch_description("teleop")
