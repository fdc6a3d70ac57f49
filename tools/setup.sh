#!/usr/bin/env bash
# Set up from nothing: a venv with the pinned packages from PyPI, the package
# installed editable for development, and a colcon build (install/dcv_crane) so
# that executables resolve the way `ros2 run` finds them. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
touch .venv/COLCON_IGNORE
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
(
  export PATH="$PWD/.venv/bin:$PATH"
  colcon --log-base build/colcon-log build --base-paths . --build-base build --install-base install \
    --event-handlers console_cohesion- status- summary- >/dev/null
)
echo "setup: venv .venv ready, package built into install/dcv_crane"
