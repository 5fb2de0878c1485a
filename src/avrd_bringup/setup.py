import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_bringup",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_bringup"]),
        ("share/avrd_bringup", ["package.xml"]),
        ("share/avrd_bringup/scenarios", glob.glob("scenarios/*.yaml")),
        ("share/avrd_bringup/foxglove", glob.glob("foxglove/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Entry point: scenarios, the lockstep runner (single or multi process), the MCAP recorder, benchmarks.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'avrd = avrd_bringup.cli:main'
        ],
    },
)
