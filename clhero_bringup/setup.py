from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_bringup"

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
    description="Bring-up of the CLHeRo: the profiles (sim, hil, hardware, teleop), their launch files and the clhero_bringup executable that starts a profile's processes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "clhero_bringup = clhero_bringup.profiles:console_main",
            "discovery_server = clhero_bringup.discovery_server:main",
            "record = clhero_bringup.recorder:main",
            "recording_info = clhero_bringup.recording_info:main",
            "node_host = clhero_bringup.node_host:main",
        ],
    },
)
