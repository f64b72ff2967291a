#!/usr/bin/env bash
# Installs what the tests need (into ./.venv) and runs them.
set -euo pipefail
cd "$(dirname "$0")/.."
TPADSL_EXTRAS=all scripts/setup.sh   # all = captions, assets, mpm, render, pipeline and test
exec .venv/bin/python -m pytest -p no:cacheprovider -rsx "$@"
