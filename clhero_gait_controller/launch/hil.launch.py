"""ros2 launch clhero_gait_controller hil.launch.py

Starts the processes of the bring-up profile "hil" (config/bringup_hil.yaml), exactly what
`ros2 run clhero_gait_controller clhero_bringup hil` starts.
"""

from clhero_gait_controller.bringup import launch_description


def generate_launch_description():
    return launch_description("hil")
