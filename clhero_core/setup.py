from setuptools import find_packages, setup

package_name = "clhero_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="clhero developers",
    maintainer_email="clhero@clhero-robot.org",
    description="The CLHeRo's description and conventions that every clhero package builds on: geometry, leg shapes, angles, leg commands, the drive law, and the small ROS helpers of the node shells.",
    license="Apache-2.0",
)
