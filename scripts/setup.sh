#!/usr/bin/env bash
# Installs what tpadsl needs into ./.venv (idempotent). Used by scripts/demo.sh and scripts/test.sh.
#   TPADSL_EXTRAS: pip extras to install (default: none; the tests use "test").
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
extras=${TPADSL_EXTRAS:-}
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import tpadsl, lark, numpy, jsonschema" || { echo "setup failed: tpadsl did not install" >&2; exit 1; }
