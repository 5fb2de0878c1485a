import glob  # noqa: F401

from setuptools import find_packages, setup

setup(
    name="avrd_guidance",
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/avrd_guidance"]),
        ("share/avrd_guidance", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Goal selection, control law and thruster selection (paper and oracle guidance) and the guidance node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'guidance_node = avrd_guidance.node:main'
        ],
    },
)
