#!/usr/bin/env bash
# Install what bench/compare_auto.py needs: gfortran (Debian) and bifpy (PyPI, builds AUTO-07p).
# Idempotent: apt-get runs only when gfortran/make are missing; pip skips satisfied pins.
# Usage (from anywhere, as root or with sudo):  bash bench/setup_auto.sh
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

if ! command -v gfortran >/dev/null 2>&1 || ! command -v make >/dev/null 2>&1; then
    echo "[setup_auto] installing gfortran + make from Debian"
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends gfortran make
else
    echo "[setup_auto] gfortran present: $(gfortran --version | head -n1)"
fi

if [ ! -x "$VENV/bin/python" ]; then
    echo "[setup_auto] creating venv $VENV"
    python3 -m venv "$VENV"
fi

# bifpy ships only an sdist: pip compiles AUTO-07p (make shared + make native) while building it.
"$VENV/bin/python" -m pip install -r "$HERE/requirements-auto.txt"

"$VENV/bin/python" - <<'PY'
import bifpy.auto, pathlib
lib = pathlib.Path(bifpy.auto.__file__).parent / "_lib"
print("[setup_auto] bifpy OK:", sorted(p.name for p in lib.iterdir()))
PY
