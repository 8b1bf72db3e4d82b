from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_hw_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["data/*.csv"]},  # the drives' object tables
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="clhero developers",
    maintainer_email="clhero@clhero-robot.org",
    description="The CLHeRo's EPOS drives over CANopen: the hardware actuator interface, hw_check, "
                "the drive emulator and the CAN hub.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hw_control_interface = clhero_hw_control.hw_control_interface:main",
            "epos_emulator = clhero_hw_control.emulator_node:main",
            "hw_check = clhero_hw_control.hw_check:main",
            "can_hub = clhero_hw_control.can_hub:main",
        ],
    },
)
