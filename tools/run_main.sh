#!/usr/bin/env bash
# The main job: the most complete run available (see README).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/dcv-constants
