from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_hw_control"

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
    description="EPOS2-over-CAN actuator interface of the CLHeRo.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hw_control_interface = clhero_hw_control.hw_control_interface:main",
            "epos2_emulator = clhero_hw_control.emulator_nodes:emulator_main",
            "hil_simulation = clhero_hw_control.emulator_nodes:hil_main",
            "can_hub = clhero_hw_control.can_hub:main",
        ],
    },
)
