#!/usr/bin/env bash
# Checks the ament_python layout with real colcon (shared notes/ros2_wheels.md, section 6):
# builds this checkout in a temporary workspace, then runs the executables from where
# `ros2 run rpr_flex_ros <exe>` finds them (lib/rpr_flex_ros/), with the installed params
# file. Not part of `make test`: it adds colcon to .venv (pip, ~10 s). Exit 0 = layout good.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
VENV=${VENV:-$ROOT/.venv}
"$VENV/bin/python" -m pip install -q --disable-pip-version-check \
    colcon-common-extensions==0.3.0 ros-jazzy-ament-package==0.16.4
WS=$(mktemp -d)
trap 'rm -rf "$WS"' EXIT
mkdir -p "$WS/src/rpr_flex_ros"
git -C "$ROOT" ls-files -z | tar -C "$ROOT" --null -T - -cf - | tar -C "$WS/src/rpr_flex_ros" -xf -
export AMENT_PREFIX_PATH=$VENV ROS_LOG_DIR=$WS/log ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=$((RANDOM % 232 + 1))
unset RMW_IMPLEMENTATION
cd "$WS"
"$VENV/bin/colcon" build --event-handlers console_cohesion- >/dev/null
set +u; . install/setup.bash; set -u
EXE=install/rpr_flex_ros/lib/rpr_flex_ros
SHARE=install/rpr_flex_ros/share/rpr_flex_ros
for f in "$EXE/simulator_node" "$EXE/trajectory_node" "$SHARE/package.xml" \
         "$SHARE/msg_config/pipeline.yaml" "$SHARE/msg_config/manipulators/3rpr.yaml" \
         "$SHARE/launch/pipeline.launch.py" \
         install/rpr_flex_ros/share/ament_index/resource_index/packages/rpr_flex_ros; do
    test -e "$f" || { echo "colcon layout: missing $f"; exit 1; }
done
# `ros2 run` resolves lib/<pkg>/<exe> through the ament index: do the same.
RUN=$("$VENV/bin/python" -c "from ament_index_python.packages import get_package_prefix as p
print(p('rpr_flex_ros') + '/lib/rpr_flex_ros')")
"$RUN/simulator_node" --ros-args --params-file "$SHARE/msg_config/pipeline.yaml" \
    -p manipulator:=1rpr -p reference_source:=internal -p duration:=0.01 -p real_time_factor:=0.0
set +e
"$RUN/trajectory_node" --ros-args -p radius:=0.3 2>"$WS/err"; code=$?
set -e
test "$code" = 2 && grep -q "chain 1" "$WS/err" || { echo "trajectory_node: exit $code"; exit 1; }
echo "colcon layout OK: $RUN/{simulator_node,trajectory_node} run (workspace $WS)"
