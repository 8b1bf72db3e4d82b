from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_sim_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="clhero developers",
    maintainer_email="clhero@clhero-robot.org",
    description="The simulated CLHeRo: MuJoCo model, terrain, simulated and ideal actuator interfaces, hardware in the loop.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "ideal_actuator_interface = clhero_sim_control.ideal_actuator_interface:main",
        "sim_control_interface = clhero_sim_control.sim_control_interface:main",
        "hil_simulation = clhero_sim_control.hil_simulation:main",
        "robot_frames = clhero_sim_control.robot_frames:main",
        "robot_description = clhero_sim_control.robot_description:main",
    ]},
)
