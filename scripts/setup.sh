#!/usr/bin/env bash
# One-command, idempotent workspace setup: venv, pinned requirements, CMake path fixes,
# top_msgs built with colcon, our Python packages installed editable into the venv.
# A second run on a set-up tree only checks stamps and changes nothing.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
VENV="$ROOT/.venv"
STAMPS="$VENV/.top_stamps"
PY_PACKAGES=(top_core top_ros top_sim_bridge top_motion top_policies top_teleop top_bringup)

say() { printf '[setup] %s\n' "$*"; }
hash_of() { cat "$@" | sha256sum | cut -c1-16; }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s' "$2" > "$STAMPS/$1"; }

# 0. System tools the tests drive (tmux runs the keyboard teleop in a real terminal).
if ! command -v tmux >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    say "installing tmux (apt-get)"
    (apt-get install -y -qq tmux >/dev/null 2>&1 || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq tmux >/dev/null 2>&1; }) \
      || { echo "[setup] error: could not install tmux (needed by tests/top_teleop/test_keyboard.py)" >&2; exit 1; }
  else
    echo "[setup] error: tmux is missing; install it (sudo apt-get install tmux): the keyboard teleop test needs it" >&2
    exit 1
  fi
fi

# 1. Virtual environment (Python 3.11: the ROS 2 Jazzy wheels are cp311).
if [ ! -x "$VENV/bin/python" ]; then
  ver="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
  if [ "$ver" != "3.11" ]; then
    echo "[setup] error: $PYTHON is Python $ver; the ROS 2 Jazzy wheels need Python 3.11 (set PYTHON=...)" >&2
    exit 1
  fi
  say "creating $VENV with $PYTHON"
  "$PYTHON" -m venv "$VENV"
else
  say "venv present: $VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)

# 2. Pinned requirements (runtime + build + training + dev), constrained by the lock file.
REQ=(requirements/runtime.txt requirements/build.txt requirements/training.txt requirements/dev.txt requirements/lock.txt)
h="$(hash_of "${REQ[@]}")"
if stamp_ok requirements "$h"; then
  say "requirements up to date ($h)"
else
  say "installing pinned requirements (a few minutes on first run)"
  "${PIP[@]}" install -q -c requirements/lock.txt \
    -r requirements/runtime.txt -r requirements/build.txt -r requirements/training.txt -r requirements/dev.txt
  stamp_set requirements "$h"
  rm -f "$STAMPS/cmake_paths"
fi

# 3. The ROS wheels' CMake export files hard-code the manylinux build paths; point them at
#    this interpreter's include dir and this venv's numpy, or CMake's generate step fails.
PY_INC="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NP_INC="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
if stamp_ok cmake_paths "$PY_INC:$NP_INC"; then
  say "CMake export paths already patched"
else
  mapfile -t files < <(grep -rlE '/opt/python/cp311-cp311' "$VENV/share" "$VENV/lib" --include='*.cmake' 2>/dev/null || true)
  for f in "${files[@]}"; do
    sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NP_INC#g" \
           -e "s#/opt/python/cp311-cp311/include/python3.11#$PY_INC#g" "$f"
  done
  left="$(grep -rlE '/opt/python/cp311-cp311' "$VENV/share" --include='*.cmake' 2>/dev/null | head -3 || true)"
  if [ -n "$left" ]; then
    echo "[setup] error: unpatched build paths remain in: $left" >&2; exit 1
  fi
  say "patched ${#files[@]} CMake export files (python: $PY_INC, numpy: $NP_INC)"
  stamp_set cmake_paths "$PY_INC:$NP_INC"
fi

# 4. top_msgs with colcon (the only compiled package). Rebuilt when its sources change.
MSG_HASH="$(cd ros_ws/src/top_msgs && find . -type f | sort | xargs cat | sha256sum | cut -c1-16)"
if stamp_ok top_msgs "$MSG_HASH" && [ -d ros_ws/install/top_msgs ]; then
  say "top_msgs up to date ($MSG_HASH)"
else
  say "building top_msgs with colcon"
  (
    export PATH="$VENV/bin:$PATH"
    export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export _ROS_WHEELS_BOOTSTRAP_COMPLETE=  # let the build's Python bootstrap LD_LIBRARY_PATH
    cd ros_ws
    "$VENV/bin/colcon" --log-base log build --packages-select top_msgs \
      --event-handlers console_cohesion- summary+ \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF >../ros_ws/colcon_build.log 2>&1 \
      || { echo "[setup] error: colcon build of top_msgs failed; see ros_ws/colcon_build.log:" >&2; tail -30 colcon_build.log >&2; exit 1; }
  )
  stamp_set top_msgs "$MSG_HASH"
  say "top_msgs built into ros_ws/install/top_msgs"
fi

# 5. Make the venv see the workspace: message modules on sys.path, their shared libraries
#    on LD_LIBRARY_PATH (ros_wheels_bootstrapper re-executes with it), and DDS kept on
#    loopback by default. Written only when it changes.
PTH="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/aa_top_workspace.pth"
PTH_BODY="$ROOT/ros_ws/install/top_msgs/lib/python3.11/site-packages
import os; _l = '$ROOT/ros_ws/install/top_msgs/lib'; _p = os.environ.get('LD_LIBRARY_PATH', ''); os.environ['LD_LIBRARY_PATH'] = _p if _l in _p.split(':') else (_l + (':' + _p if _p else '')); os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', '$ROOT/dds/fastdds_localhost.xml'); os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'); os.environ.setdefault('TOP_ROOT', '$ROOT')"
if [ -f "$PTH" ] && [ "$(cat "$PTH")" = "$PTH_BODY" ]; then
  say "workspace path hook up to date"
else
  printf '%s' "$PTH_BODY" > "$PTH"
  say "wrote $PTH"
fi

# 6. Our pure-Python packages, editable, without touching dependencies.
PKG_HASH="$(for p in "${PY_PACKAGES[@]}"; do cat "ros_ws/src/$p/setup.py" "ros_ws/src/$p/package.xml"; done | sha256sum | cut -c1-16)"
if stamp_ok py_packages "$PKG_HASH"; then
  say "python packages up to date (${PY_PACKAGES[*]})"
else
  args=()
  for p in "${PY_PACKAGES[@]}"; do args+=(-e "ros_ws/src/$p"); done
  mkdir -p "$STAMPS"
  "${PIP[@]}" install -q --no-deps --no-build-isolation "${args[@]}" >"$STAMPS/pip_editable.log" 2>&1 \
    || { echo "[setup] error: editable install failed:" >&2; tail -20 "$STAMPS/pip_editable.log" >&2; exit 1; }
  stamp_set py_packages "$PKG_HASH"
  say "installed editable: ${PY_PACKAGES[*]}"
fi

# 7. Smoke check: messages import and the CLI answers.
"$VENV/bin/python" -c 'import rclpy, top_msgs.msg, mujoco, pinocchio, onnxruntime, rosbags' \
  || { echo "[setup] error: the venv cannot import the runtime set" >&2; exit 1; }
"$VENV/bin/top" --version >/dev/null || { echo "[setup] error: the top CLI does not start" >&2; exit 1; }
say "ok: $("$VENV/bin/top" --version). Next: make test, make demo"
