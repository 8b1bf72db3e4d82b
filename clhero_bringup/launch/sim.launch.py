"""ros2 launch clhero_bringup sim.launch.py

Starts the processes of the bring-up profile "sim" (config/bringup_sim.yaml), exactly what
`ros2 run clhero_bringup clhero_bringup sim` starts.
"""

from clhero_bringup.profiles import launch_description


def generate_launch_description():
    return launch_description("sim")
