"""ros2 launch clhero_bringup hil.launch.py

Starts the processes of the bring-up profile "hil" (config/bringup_hil.yaml), exactly what
`ros2 run clhero_bringup clhero_bringup hil` starts.
"""

from clhero_bringup.profiles import launch_description


def generate_launch_description():
    return launch_description("hil")
