import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_estimation",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_estimation"]),
        ("share/avrd_estimation", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The position filter and the target-attitude filter (two Kalman filters) and their nodes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'position_filter_node = avrd_estimation.position_node:main',
            'attitude_filter_node = avrd_estimation.attitude_node:main'
        ],
    },
)
