#!/usr/bin/env bash
# Installs what tpadsl needs into ./.venv (idempotent). Used by scripts/demo.sh and scripts/test.sh.
#   TPADSL_EXTRAS: pip extras of the core package to install (the tests use "test").
# Then every backend under backends/*/ (each its own distribution) is installed, and every hook
# scripts/setup.d/*.sh runs in name order (Debian packages, data laid out for NLTK, ...). Hooks get
# VENV (the venv directory) and ROOT (the repository) in their environment.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# Every install, the hooks' included, keeps the versions in scripts/constraints.txt.
export PIP_CONSTRAINT="$ROOT/scripts/constraints.txt"
pipq() {
  local out
  if ! out=$(.venv/bin/python -m pip install -q --disable-pip-version-check "$@" 2>&1); then
    echo "$out" >&2
    echo "setup: pip install $* failed" >&2
    return 1
  fi
  echo "$out" | grep -v "^WARNING: Location" || true
}
extras=${TPADSL_EXTRAS:-}
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
pipq -e "$spec"
for b in backends/*/; do
  [ -f "$b/pyproject.toml" ] && pipq -e "$b"
done
export VENV="$ROOT/.venv" ROOT
for hook in scripts/setup.d/*.sh; do
  [ -f "$hook" ] && bash "$hook"
done
.venv/bin/python -c "import tpadsl, lark, numpy, jsonschema" || { echo "setup failed: tpadsl did not install" >&2; exit 1; }
