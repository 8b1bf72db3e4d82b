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
    description="Simulated actuator interfaces of the CLHeRo (ideal kinematic legs; MuJoCo).",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "ideal_actuator_interface = clhero_sim_control.ideal_actuator_interface:main",
        "sim_control_interface = clhero_sim_control.sim_control_interface:main",
        "walk_report = clhero_sim_control.walk_report:main",
        "gait_controller_demo = clhero_sim_control.gait_controller_demo:main",
        "gait_study = clhero_sim_control.gait_study_runner:console_main",
    ]},
)
