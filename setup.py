"""ament_python package setup for marine_sim (also a plain pip-installable package)."""
from glob import glob

from setuptools import find_packages, setup

package_name = "marine_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + package_name + "/config/hardware", sorted(glob("config/hardware/*.yaml"))),
        ("share/" + package_name + "/config/autopilot", sorted(glob("config/autopilot/*.yaml"))),
        # the nodes' parameters file, the RViz config and the Foxglove layout
        ("share/" + package_name + "/config/ros", sorted(glob("config/ros/*"))),
    ],
    package_data={package_name: []},
    include_package_data=False,
    python_requires=">=3.10",
    install_requires=["numpy>=1.24", "PyYAML>=6.0"],
    extras_require={
        "fast": ["numba>=0.58"],
        "plot": ["matplotlib>=3.6"],
        "ros": [
            "ros-jazzy-rclpy",
            "ros-jazzy-common-interfaces",
            "ros-jazzy-rmw-fastrtps-cpp",
            "ros-jazzy-std-srvs",
            "ros-jazzy-rosgraph-msgs",
        ],
        "record": ["mcap>=1.6", "mcap-ros2-support>=0.5"],
        # python-can + dronecan (DSDL) + pyserial (slcan) for CAN; pymavlink for MAVLink
        "hardware": ["python-can>=4.0", "pymavlink>=2.4", "dronecan>=1.0.27", "pyserial>=3.5"],
        "identify": ["scipy>=1.9"],  # chi^2 / F p-values (a fallback is used without it)
        # marine-sim sweep: campaigns on Dask distributed, Parquet results, progress bar
        "sweep": ["dask[distributed]>=2023.1", "pyarrow>=12", "tqdm>=4.60"],
        # rosbags: an independent reader that opens the recorded bag folder as rosbag2 does
        "test": ["pytest>=7", "scipy>=1.9", "rosbags>=0.10"],
    },
    zip_safe=True,
    maintainer="marine_sim developers",
    maintainer_email="marine-sim@example.org",
    description="6-DOF marine vehicle simulator (Fossen model) with ROS 2 nodes and thruster backends",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "marine-sim = marine_sim.cli.main:main",
            "simulator = marine_sim.ros.simulator_node:main",
            "allocator = marine_sim.ros.allocator_node:main",
        ],
    },
)
