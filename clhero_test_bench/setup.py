from glob import glob

from setuptools import find_packages, setup

package_name = "clhero_test_bench"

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
    description="The test bench of the CLHeRo (thesis ch. 11): treadmill control, belt drive, log, trials.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["belt_drive = clhero_test_bench.belt_drive:main",
                                      "bench_control = clhero_test_bench.bench_control:main",
                                      "bench_log = clhero_test_bench.bench_log:main"]},
)
