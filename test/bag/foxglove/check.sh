#!/usr/bin/env bash
# Opens bags with Foxglove's own MCAP / ROS 2 libraries (check.mjs; pinned in package-lock.json)
# and compares every topic's message count with rpr_flex_ros's reader. Needs node >= 18 and npm
# (not part of `make test`: it installs from the npm registry). Default: the demo bags in bags/.
#   test/bag/foxglove/check.sh [BAG.mcap ...]        exit 0 = every bag opened, counts equal
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../../.." && pwd)
cd "$HERE"
npm ci --no-audit --no-fund --ignore-scripts --silent
BAGS=("$@")
[ ${#BAGS[@]} -gt 0 ] || BAGS=("$ROOT"/bags/*.mcap)
node check.mjs "${BAGS[@]}" | "$ROOT/.venv/bin/python" compare.py
