from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_harness"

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
    description="Rigs around the simulated CLHeRo: the Python harness SimulatedRobot, the walk report (the main job), the gait study, and the gait controller demo.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "walk_report = clhero_harness.walk_report:main",
            "gait_study = clhero_harness.gait_study_runner:console_main",
            "gait_controller_demo = clhero_harness.gait_controller_demo:main",
            "bench_trials = clhero_harness.bench_trials:main",
            "gait_search = clhero_harness.gait_search:console_main",
        ],
    },
)
