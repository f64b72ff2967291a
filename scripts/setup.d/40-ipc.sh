#!/usr/bin/env bash
# IPC backend (backends/warp_ipc): IPC Toolkit, the independent oracle its tests check every step
# against (surface intersections, collision-free steps). Idempotent. Run by scripts/setup.sh.
set -euo pipefail
VENV=${VENV:?VENV not set}
PY="$VENV/bin/python"
if ! "$PY" -c "from importlib.metadata import version; assert version('ipctk') == '1.6.1'" 2>/dev/null; then
  "$PY" -m pip install -q --disable-pip-version-check ipctk==1.6.1
fi
