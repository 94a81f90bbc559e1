#!/usr/bin/env bash
# Idempotent set-up: .venv with the pinned ROS 2 Jazzy wheels, the cdpr_stability_msgs
# interfaces built with rosidl into the venv prefix, and this package installed (ros2 run layout).
# Each step is skipped when the hash of its inputs is unchanged, so a warm run takes ~1 s.
set -euo pipefail

root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
venv="$root/.venv"
stamps="$venv/.cdpr_stamps"
py="$venv/bin/python"

log() { printf '[setup] %s\n' "$*" >&2; }

hash_of() {  # hash of the named files and of every file below the named folders
  (cd "$root" && find "$@" -type f ! -name '*.pyc' ! -path '*/__pycache__/*' -print0 | sort -z | xargs -0 sha256sum) | sha256sum | cut -d' ' -f1
}
up_to_date() { [ -f "$stamps/$1" ] && [ "$(cat "$stamps/$1")" = "$2" ]; }
mark_done() { mkdir -p "$stamps"; printf '%s' "$2" > "$stamps/$1"; }

# The bootstrapper of the ROS wheels re-executes Python with its own library path; a stale
# marker inherited from a parent without that path breaks the import.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

if [ ! -x "$py" ]; then
  base_python=${PYTHON:-python3}
  "$base_python" -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' \
    || { log "Python 3.11 is required (the ROS 2 Jazzy wheels are cp311); set PYTHON=python3.11"; exit 1; }
  for tool in cmake gcc g++; do
    if ! command -v "$tool" >/dev/null; then
      if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        log "installing the interface build tools (cmake, g++) from Debian"
        apt-get update -qq && apt-get install -y -qq cmake g++ >/dev/null
      else
        log "$tool is required to build msg_defs: apt-get install cmake g++"; exit 1
      fi
    fi
  done
  log "creating $venv"
  "$base_python" -m venv "$venv"
fi

requirements_hash=$(hash_of requirements)
if ! up_to_date requirements "$requirements_hash"; then
  log "installing pinned requirements"
  "$py" -m pip install --quiet --disable-pip-version-check --upgrade pip==26.3
  "$py" -m pip install --quiet --disable-pip-version-check \
    -r "$root/requirements/runtime.txt" -r "$root/requirements/build.txt" -r "$root/requirements/dev.txt"
  mark_done requirements "$requirements_hash"
  rm -f "$stamps/msg_defs" "$stamps/package"
fi

msgs_hash=$(hash_of msg_defs)
if ! up_to_date msg_defs "$msgs_hash" || ! "$py" -c 'import cdpr_stability_msgs.msg' 2>/dev/null; then
  log "building msg_defs (cdpr_stability_msgs) with rosidl"
  build="$root/build/msg_defs"
  rm -rf "$build" && mkdir -p "$build"
  (
    cd "$build"
    export AMENT_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
    cmake "$root/msg_defs" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
      -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release >cmake.log 2>&1 \
      || { tail -40 cmake.log >&2; exit 1; }
    make -j"$(nproc)" install >make.log 2>&1 || { tail -40 make.log >&2; exit 1; }
  )
  # rosidl drops an egg-info beside the generated package; pip should see one distribution only.
  rm -rf "$venv"/lib/python3.11/site-packages/cdpr_stability_msgs-*.egg-info
  "$py" -c 'import cdpr_stability_msgs.msg, cdpr_stability_msgs.srv'
  mark_done msg_defs "$msgs_hash"
fi

package_hash=$(hash_of setup.py setup.cfg package.xml resource config launch cdpr_stability)
if ! up_to_date package "$package_hash"; then
  log "installing cdpr_stability into $venv"
  "$py" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation --force-reinstall "$root"
  rm -rf "$root/build/lib" "$root/build/bdist."* "$root"/*.egg-info
  mark_done package "$package_hash"
fi
