#!/usr/bin/env bash
# Build tf2_msgs/msg/TFMessage (it has no PyPI wheel) from the rosidl generators that are on PyPI,
# into PREFIX (default: .tf2_msgs in the repository), then check /tf end to end with the plant.
#   tools/tf2_msgs/build.sh [PREFIX]
# Needs gcc, cmake, make and the project's .venv (./run venv). Takes a few minutes (a scratch
# build venv of pinned wheels, then CMake). Afterwards, before starting nodes:
#   source PREFIX/env.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
prefix="$(realpath -m "${1:-$repo/.tf2_msgs}")"
work="$prefix/_build"
mkdir -p "$work"
if [ ! -x "$work/venv/bin/python" ]; then
  python3 -m venv "$work/venv"
fi
"$work/venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/build-requirements.txt"
export PATH="$work/venv/bin:$PATH" AMENT_PREFIX_PATH="$work/venv"
rm -rf "$work/cmake" && mkdir -p "$work/cmake"
cmake -S "$here" -B "$work/cmake" -DCMAKE_PREFIX_PATH="$work/venv" -DCMAKE_INSTALL_PREFIX="$prefix" \
  -DPython3_EXECUTABLE="$work/venv/bin/python" -DBUILD_TESTING=OFF > "$work/cmake.log"
cmake --build "$work/cmake" -j 2 > "$work/build.log"
cmake --install "$work/cmake" > "$work/install.log"
py="$(ls -d "$prefix"/lib/python3*/site-packages)"
cat > "$prefix/env.sh" <<ENV
export AMENT_PREFIX_PATH="$prefix\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
export PYTHONPATH="$py\${PYTHONPATH:+:\$PYTHONPATH}"
export LD_LIBRARY_PATH="$prefix/lib:$repo/.venv/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
ENV
# shellcheck disable=SC1091
source "$prefix/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 90) + 10 ))}"
"$repo/.venv/bin/python" "$here/check_tf.py"
echo "tf2_msgs installed in $prefix; 'source $prefix/env.sh' before starting the nodes"
