"""Build script of the ``dcv_crane`` ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "dcv_crane"

# Executables started by ``ros2 run dcv_crane <exe>`` (installed in lib/dcv_crane).
CONSOLE_SCRIPTS = [
    "plant_sim = dcv_plant_sim.ros.plant_sim_node:main",
    "observer = dcv_control.ros.observer_node:main",
    "controller = dcv_control.ros.controller_node:main",
    "dcv-run = dcv_control.ros.system:main",
    "dcv-sim = dcv_plant_sim.apps.runner:main",
    "dcv-analyze = dcv_control.apps.analyze:main",
    "dcv-replay = dcv_control.apps.replay:main",
    "dcv-constants = dcv_control.apps.constants_table:main",
    "dcv-sweep = dcv_control.apps.sweep:main",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/params", glob("params/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/msg_docs", glob("msg_docs/*.md")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="DCV crane maintainers",
    maintainer_email="dcv-crane@example.com",
    description="Delay-compensated boundary control of a DCV crane (Wang and Krstic).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
