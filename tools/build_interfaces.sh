#!/usr/bin/env bash
# Build the rosidl interface packages against the ROS 2 Jazzy PyPI wheels.
#
#   tools/build_interfaces.sh [VENV]                  build and install into VENV (default .venv)
#   tools/build_interfaces.sh --colcon VENV ARGS...   run `VENV/bin/colcon ARGS...` (a build,
#                                                     ARGS with the verb) with the same fixes
#
# The plain rosidl_generate_interfaces path breaks in four places with the wheels (see
# src/vel_gripper_interfaces/README.md); this script is the one place that handles them:
#   1. build dependencies missing from the wheels' metadata: pinned in requirements.txt
#      (constraints.txt holds the whole known-good venv); checked below, not installed here;
#   2. "No 'rosidl_typesupport_c' found": AMENT_PREFIX_PATH=VENV at build time;
#   3. the wheel builder's include dirs in the export_*__rosidl_generator_pyExport.cmake
#      files: tools/cmake/wheel_include_fix.cmake through -DCMAKE_PROJECT_INCLUDE;
#   4. -DPython3_EXECUTABLE=VENV/bin/python, and install into the venv prefix itself (the
#      wheels' bootstrapper puts only VENV/lib on LD_LIBRARY_PATH).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
#: Built into the venv, in this order. control_msgs and tf2_msgs are venv-only subsets (see
#: their READMEs). The Makefile's IFACE_PACKAGES lists the same (tests/unit/test_make_install.py).
PACKAGES=(src/vel_gripper_interfaces interfaces/venv_only/control_msgs interfaces/venv_only/tf2_msgs)

colcon_mode=false
if [[ "${1:-}" == "--colcon" ]]; then
    colcon_mode=true
    shift
fi
VENV=$(cd "${1:-$ROOT/.venv}" && pwd)
shift || true
PY="$VENV/bin/python"

# Breakage 1: the build wheels must be there (requirements.txt pins them).
if [[ ! -f "$VENV/share/rosidl_default_generators/cmake/rosidl_default_generatorsConfig.cmake" ]] \
    || ! "$PY" -c "import ament_package, catkin_pkg, numpy" 2>/dev/null; then
    echo "build_interfaces: $VENV lacks the rosidl build wheels; run: $PY -m pip install -r requirements.txt" >&2
    exit 1
fi

# Breakage 2: ament's index (rosidl_typesupport_c & co.) is searched only through this.
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# Breakages 3 and 4 (the install prefix is set per mode below).
CMAKE_ARGS=(
    "-DCMAKE_PROJECT_INCLUDE=$ROOT/tools/cmake/wheel_include_fix.cmake"
    "-DPython3_EXECUTABLE=$PY"
    "-DBUILD_TESTING=OFF"
    "-DCMAKE_BUILD_TYPE=Release"
)

if $colcon_mode; then
    exec "$VENV/bin/colcon" "$@" --cmake-args "${CMAKE_ARGS[@]}"
fi

JOBS=$(nproc 2>/dev/null || echo 2)
build=$(mktemp -d)
trap 'rm -rf "$build"' EXIT
start=$SECONDS
i=0
for pkg in "${PACKAGES[@]}"; do
    name=$(basename "$pkg")
    log="$build/$name.log"
    i=$((i + 1))
    echo "build_interfaces: [$i/${#PACKAGES[@]}] $name -> $VENV ($((SECONDS - start)) s so far)"
    if ! {
        cmake -S "$ROOT/$pkg" -B "$build/$name" -DCMAKE_INSTALL_PREFIX="$VENV" "${CMAKE_ARGS[@]}" \
            && cmake --build "$build/$name" -j "$JOBS" \
            && cmake --install "$build/$name"
    } >"$log" 2>&1; then
        tail -n 60 "$log" >&2
        echo "build_interfaces: $name failed (log above)" >&2
        exit 1
    fi
done
# The generated Python packages must import from the plain venv interpreter.
"$PY" -c "import vel_gripper_interfaces.action, vel_gripper_interfaces.msg, \
vel_gripper_interfaces.srv, control_msgs.action, control_msgs.msg, tf2_msgs.msg"
echo "build_interfaces: ${#PACKAGES[@]} packages built and installed in $((SECONDS - start)) s"
