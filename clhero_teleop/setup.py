from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_teleop"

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
    description="Teleoperation of the CLHeRo: a gamepad and the cmd_vel interface for navigation.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "clhero_vel_interface = clhero_teleop.vel_interface:main",
            "vel_limits = clhero_teleop.vel_interface:limits_main",
            "clhero_teleop_joy = clhero_teleop.teleop_joy:main",
            "joy_publisher = clhero_teleop.joy_publisher:main",
        ],
    },
)
