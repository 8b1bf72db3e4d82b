from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_mapping"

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
    description="Mapping for the CLHeRo (thesis ch. 10): SLAM on the laser and the leg odometry (small_gicp scan "
                "registration, a GTSAM pose graph, an occupancy grid) and the map saver.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "slam = clhero_mapping.slam_node:main",
        "map_saver = clhero_mapping.map_saver:main",
        "slam_replay = clhero_mapping.slam_replay:main",
    ]},
)
