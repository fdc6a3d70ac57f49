#!/usr/bin/env bash
# Set up from nothing: a venv with the pinned packages from PyPI, the package
# installed editable for development, and a colcon build of both packages,
# install/dcv_crane_msgs (the typed messages, ament_cmake + rosidl) and
# install/dcv_crane, so that executables resolve the way `ros2 run` finds them.
# The nodes find the built messages through dcv_control/ros/interfaces.py (no
# setup script to source). Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
touch .venv/COLCON_IGNORE
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
# the editable install also compiles the hot loops ahead of time in place
# (dcv_control/core/_native.c -> _native*.so, setup.py; optional: without a C compiler
# the package uses numba, whose import and first dispatch lengthen every process start)
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
# bytecode of the package now (an editable install has none, and with
# PYTHONDONTWRITEBYTECODE every process would compile the modules it imports again, at
# each node's start-up); a module edited later compiles from source until the next set-up
.venv/bin/python -m compileall -q dcv_control dcv_plant_sim >/dev/null
(
  # The wheels install ament_cmake, rosidl and the message packages into the venv's
  # prefix: CMake and ament find them there. colcon does not look for a package inside
  # a package folder, hence both paths explicitly (dcv_crane_msgs is built first).
  export PATH="$PWD/.venv/bin:$PATH"
  export AMENT_PREFIX_PATH="$PWD/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$PWD/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  colcon --log-base build/colcon-log build --paths . dcv_crane_msgs \
    --build-base build --install-base install \
    --cmake-args -DPython3_EXECUTABLE="$PWD/.venv/bin/python" -DBUILD_TESTING=OFF \
    --event-handlers console_cohesion- status- summary- >/dev/null
)
echo "setup: venv .venv ready, packages built into install/dcv_crane_msgs and install/dcv_crane"
