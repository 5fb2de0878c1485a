import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_sim",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_sim"]),
        ("share/avrd_sim", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Truth models of the target (LDEF) and the chase, and the lockstep sim node that owns /clock.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'sim_node = avrd_sim.node:main'
        ],
    },
)
