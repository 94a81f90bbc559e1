#!/usr/bin/env bash
# The README's two commands: `scripts/run.sh demo` and `scripts/run.sh test`.
# Both set up first (idempotent, ~1 s when already set up).
set -euo pipefail
root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export AMENT_PREFIX_PATH="$root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
cd "$root"
case "${1:-}" in
  demo)
    shift
    exec "$root/.venv/bin/cdpr-stability" demo "$@"
    ;;
  test)
    shift
    set +e
    "$root/.venv/bin/python" -m pytest "$@"
    status=$?
    # pytest exits 5 when it collected nothing: that is a failure for CI, not a pass.
    exit $status
    ;;
  *)
    echo "usage: scripts/run.sh {demo|test} [args...]" >&2
    exit 2
    ;;
esac
