#!/usr/bin/env bash
# The dataset pipeline (tpadsl run / export / gallery), what pip cannot do: its packages are the
# `pipeline` extra of pyproject.toml (matplotlib, datasets, webdataset, ray); this hook installs
# Debian's chromium for the gallery's headless-browser test. Idempotent.
# Env: VENV (the venv directory), ROOT (the repository). Run by scripts/setup.sh.
set -euo pipefail
# Headless Chromium for tests/test_pipeline_gallery.py (skipped, visibly, where it cannot install).
if ! command -v chromium >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; } 2>/dev/null \
    || echo "setup: note: could not install chromium; the gallery browser test will be skipped" >&2
fi
