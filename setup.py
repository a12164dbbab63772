"""ament_python package: colcon on a Jazzy install, or `pip install -e .` here."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = "coroute_ros"


def files(pattern):
    return [f for f in glob(pattern) if os.path.isfile(f)]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", files("config/*")),
        # only what `ros2 run` and `coroute` load: the weights (the model cards and curves stay in the repository)
        ("share/" + package_name + "/models", files("models/*.pt")),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=True,
    maintainer="coroute_ros developers",
    maintainer_email="dev@coroute.invalid",
    description="Energy-constrained cooperative routing of UAV and UGV teams (Mondal et al.)",
    license="Apache-2.0",
    # colcon test runs pytest when it finds pytest among the test dependencies; setuptools >= 72 no
    # longer keeps tests_require, so it is declared as the "test" extra, which colcon also reads.
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "coroute = coroute_ros.cli.main:main",
            "planner = coroute_ros.ros.planner_node:main",
            "fleet = coroute_ros.ros.mock_fleet_node:main",
            "mock_fleet = coroute_ros.ros.mock_fleet_node:main",
        ],
    },
)
