import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_ros",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_ros"]),
        ("share/avrd_ros", ["package.xml"]),
        ("share/avrd_ros/config", ["config/fastdds_localhost.xml"]),  # the loopback-only DDS profile (avrd_ros.dds)
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The ROS adapter every AVRD node shares: node base, QoS, message conversion.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [

        ],
    },
)
