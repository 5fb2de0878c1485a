import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_common",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"avrd_common": ["data/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_common"]),
        ("share/avrd_common", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    description="Shared conventions: frames, quaternions, constants, geometry, scenario schema, stage data types.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [

        ],
    },
)
