#!/usr/bin/env bash
# Assets (tpadsl.assets): trimesh (shapes, mesh I/O), fTetWild through pytetwild (tet meshes; it
# imports pyvista), Warp on the CPU (winding-number inside tests, SDFs), fast-simplification
# (decimating dense surfaces before fTetWild), rtree (trimesh proximity) and the thingi10k package
# (reading a local Thingi10K cache). Idempotent: pip runs only when a pinned version is missing.
# Env: VENV (the venv directory), ROOT (the repository). Run by scripts/setup.sh.
set -euo pipefail
VENV=${VENV:?VENV not set}
PY="$VENV/bin/python"
PINS=("trimesh==4.12.2" "pytetwild==0.4.2" "pyvista==0.49.3" "warp-lang==1.19.0" "fast-simplification==0.2.0"
      "rtree==1.4.1" "scipy>=1.10" "thingi10k==1.5.0")

missing=$("$PY" - "${PINS[@]}" <<'PYEOF'
import sys
from importlib import metadata
out = []
for pin in sys.argv[1:]:
    name, _, want = pin.partition("==")
    name = name.split(">=")[0]
    try:
        have = metadata.version(name)
    except metadata.PackageNotFoundError:
        out.append(pin); continue
    if want and have != want:
        out.append(pin)
print(" ".join(out))
PYEOF
)
if [ -n "$missing" ]; then
  # shellcheck disable=SC2086
  "$PY" -m pip install -q --disable-pip-version-check "numpy<2" $missing 2>&1 | grep -v "^WARNING: Location" || true
fi
# pyarrow >= 22 needs numpy 2, which bpy forbids; thingi10k imports it through `datasets`. 21 is
# the newest that imports with numpy 1.x (datasets declares >= 24 but its file readers work).
if ! "$PY" -c "import pyarrow" >/dev/null 2>&1; then
  "$PY" -m pip install -q --disable-pip-version-check "numpy<2" "pyarrow>=21,<22" 2>&1 \
    | grep -v -e "^WARNING: Location" -e "dependency resolver" -e "requires pyarrow" || true
fi
if [ -n "$missing" ]; then
  "$PY" -c "import trimesh, pytetwild, warp, fast_simplification, rtree" \
    || { echo "setup: assets dependencies did not install" >&2; exit 1; }
  "$PY" -c "import thingi10k" >/dev/null 2>&1 \
    || echo "setup: note: the thingi10k package does not import; Thingi10K caches are read without it" >&2
fi
