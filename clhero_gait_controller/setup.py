from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_gait_controller"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="clhero developers",
    maintainer_email="clhero@clhero-robot.org",
    description="Gait Pattern Interface, Command Interface and the Clhero_robot FSM library.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gait_pattern_interface = clhero_gait_controller.gait_pattern_interface:main",
            "command_interface = clhero_gait_controller.command_interface:main",
            "check_mode = clhero_gait_controller.pattern_host:check_mode",
            "stand_up = clhero_gait_controller.pattern_host:stand_up",
            "lay_down = clhero_gait_controller.pattern_host:lay_down",
            "alternating_tripod = clhero_gait_controller.pattern_host:alternating_tripod",
            "turn = clhero_gait_controller.pattern_host:turn",
            "step_climb = clhero_gait_controller.pattern_host:step_climb",
            "offset_setting = clhero_gait_controller.pattern_host:offset_setting",
            "gait_patterns = clhero_gait_controller.pattern_host:main",
            "control_terminal = clhero_gait_controller.control_terminal:main",
        ],
    },
)
