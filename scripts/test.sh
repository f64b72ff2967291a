#!/usr/bin/env bash
# Installs what the tests need (into ./.venv) and runs them.
set -euo pipefail
cd "$(dirname "$0")/.."
TPADSL_EXTRAS=test scripts/setup.sh
exec .venv/bin/python -m pytest -p no:cacheprovider -rsx "$@"
