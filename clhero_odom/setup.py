from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_odom"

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
    description="Leg odometry of the CLHeRo.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["legs_odometry = clhero_odom.legs_odometry:main",
                                      "odometry_replay = clhero_odom.replay:main"]},
)
