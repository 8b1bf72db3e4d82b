"""ros2 launch clhero_gait_controller sim.launch.py

Starts the processes of the bring-up profile "sim" (config/bringup_sim.yaml), exactly what
`ros2 run clhero_gait_controller clhero_bringup sim` starts.
"""

from clhero_gait_controller.bringup import launch_description


def generate_launch_description():
    return launch_description("sim")
