#!/usr/bin/env bash
# Blender in its own interpreter (opt-in: TPADSL_BLENDER_VENV=1): a venv beside the main one,
# <venv>-blender (e.g. .venv-blender), with bpy 5.0.1 and what the render worker imports (numpy < 2,
# OpenEXR, jsonschema). The renderer finds it by that name (or $TPADSL_BLENDER_PYTHON names any
# interpreter) and runs its worker there, so bpy's numpy < 2 no longer binds the main environment.
# Idempotent. Env: VENV (the main venv), ROOT (the repository).
set -euo pipefail
[ "${TPADSL_BLENDER_VENV:-0}" = 1 ] || exit 0
VENV=${VENV:?VENV not set}
BV="${VENV%/}-blender"
PY=${PYTHON:-python3}
[ -x "$BV/bin/python" ] || "$PY" -m venv "$BV"
if ! "$BV/bin/python" -c "import bpy, OpenEXR, numpy, jsonschema" >/dev/null 2>&1; then
  out=$(PIP_CONSTRAINT= "$BV/bin/python" -m pip install -q --disable-pip-version-check \
        "bpy==5.0.1" "numpy<2" "OpenEXR>=3.3" "jsonschema>=4.18" 2>&1) \
    || { echo "$out" | grep -v "^WARNING: Location" >&2; echo "setup: the Blender venv $BV did not install" >&2; exit 1; }
fi
