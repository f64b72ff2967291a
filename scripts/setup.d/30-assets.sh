#!/usr/bin/env bash
# Assets (tpadsl.assets), what pip cannot do: the packages are the `assets` extra of pyproject.toml
# (trimesh, pytetwild, pyvista, Warp, fast-simplification, rtree, scipy, thingi10k). thingi10k reads
# through `datasets`, which declares pyarrow >= 24; pyarrow >= 22 needs numpy 2, which bpy 5.0.1
# forbids in this environment, so pyarrow 21 goes in outside datasets' declared range (its file
# readers work with it). Idempotent. Env: VENV (the venv directory), ROOT (the repository).
set -euo pipefail
VENV=${VENV:?VENV not set}
PY="$VENV/bin/python"
# (pip's resolver, following datasets, installs the newest pyarrow, which does not import with numpy 1.x:
# what counts is that pyarrow and datasets import, not the version.)
if ! "$PY" -c "import pyarrow, datasets" >/dev/null 2>&1; then
  "$PY" -m pip install -q --disable-pip-version-check "numpy<2" "pyarrow>=21,<22" 2>&1 \
    | grep -v -e "^WARNING: Location" -e "dependency resolver" -e "requires pyarrow" || true
  "$PY" -c "import pyarrow, datasets" || { echo "setup: pyarrow or datasets does not import" >&2; exit 1; }
fi
