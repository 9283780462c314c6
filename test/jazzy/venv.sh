#!/usr/bin/env bash
# The Jazzy command-line tools (ros2 launch/run/param/topic, colcon) for the tests in this
# folder: a venv of their own with the project's requirements plus ../shared/jazzy/install.sh,
# cached outside the clone under ${XDG_CACHE_HOME:-~/.cache}/rpr_flex_ros/jazzy-venv-<key>,
# key = hash of requirements.txt and the installer's inputs, so a second run returns at once
# (install.sh keeps its own stamp). Venvs of other keys stay (another checkout may use one).
# usage: venv.sh [SHARED_JAZZY_DIR]   prints the venv path on stdout (exit 0);
#        exit 3 with one line on stderr when the installer is not there.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
jazzy="${1:-$root/../shared/jazzy}"
[[ -x "$jazzy/install.sh" ]] || { echo "no Jazzy tools installer at $jazzy/install.sh" >&2; exit 3; }
jazzy="$(cd "$jazzy" && pwd)"
python="${PYTHON:-$(command -v python3.11 || command -v python3)}"
key="$(cat "$root/requirements.txt" "$jazzy"/install.sh "$jazzy"/requirements-*.txt \
       "$jazzy"/src/*/package.xml | sha256sum | cut -c1-16)"
cache="${XDG_CACHE_HOME:-$HOME/.cache}/rpr_flex_ros"
venv="$cache/jazzy-venv-$key"
mkdir -p "$cache"
exec 9>"$cache/.lock"
flock 9                                   # two suites at once: one builds, the other waits
if [[ ! -f "$venv/.requirements" ]]; then
    rm -rf "$venv"
    "$python" -m venv "$venv"
    "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$root/requirements.txt" >&2
    touch "$venv/.requirements"
fi
"$jazzy/install.sh" "$venv" >&2
echo "$venv"
