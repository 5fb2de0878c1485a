import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_vision",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"avrd_vision": ["data/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_vision"]),
        ("share/avrd_vision", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    description="Camera rendering, lamp-centroid extraction (OpenCV) and image interpretation (ATITUD, MPROVE).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'vision_node = avrd_vision.node:main'
        ],
    },
)
