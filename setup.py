"""Build script of the ``dcv_crane`` ament_python package."""

from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "dcv_crane"

# Executables started by ``ros2 run dcv_crane <exe>`` (installed in lib/dcv_crane).
CONSOLE_SCRIPTS = [
    "plant_sim = dcv_plant_sim.ros.plant_sim_node:main",
    "observer = dcv_control.ros.observer_node:main",
    "controller = dcv_control.ros.controller_node:main",
    "dcv-run = dcv_control.ros.system:main",
    "dcv-sim = dcv_control.apps.sim_cli:main",
    "dcv-analyze = dcv_control.apps.analyze:main",
    "dcv-replay = dcv_control.apps.replay:main",
    "dcv-constants = dcv_control.apps.constants_table:main",
    "dcv-sweep = dcv_control.apps.sweep:main",
    "dcv-plant-check = dcv_control.apps.plant_check:main",
    "dcv-suite = dcv_control.apps.suite:main",
]

# The hot loops compiled ahead of time (dcv_control/core/_native.c; dcv_control.core.jit
# uses them instead of numba, whose import and first dispatch cost 0.4-0.6 s of every
# process). Built for this machine's CPU, without fast-math and without fused
# multiply-add, so the numbers are numba's bit for bit. Optional: without a C compiler
# the build goes on and the package uses numba.
NATIVE = Extension(
    "dcv_control.core._native",
    sources=["dcv_control/core/_native.c"],
    extra_compile_args=["-O3", "-march=native", "-ffp-contract=off", "-fno-fast-math"],
    optional=True,
)

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    ext_modules=[NATIVE],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/params", glob("params/*.yaml")),
        (f"share/{PACKAGE}/params/scenarios", glob("params/scenarios/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/msg_docs", glob("msg_docs/*.md")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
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
