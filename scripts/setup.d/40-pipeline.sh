#!/usr/bin/env bash
# The dataset pipeline (tpadsl run / export / gallery): YAML configs, progress display, coverage
# plots, Hugging Face datasets and WebDataset (the tests read the manifest and shards back with
# them), Ray (--executor ray; its test starts a local Ray), and Debian's chromium for the
# gallery's headless-browser test. Idempotent.
# Env: VENV (the venv directory), ROOT (the repository). Run by scripts/setup.sh.
set -euo pipefail
VENV=${VENV:?VENV not set}
PY="$VENV/bin/python"
PINS="pyyaml==6.0.4 rich==15.0.0 matplotlib==3.11.2 datasets==5.2.0 webdataset==1.0.2 ray==2.60.0"
missing=$("$PY" - "$PINS" <<'PYEOF'
import sys
from importlib.metadata import PackageNotFoundError, version
out = []
for pin in sys.argv[1].split():
    name, want = pin.split("==")
    try:
        if version(name) != want:
            out.append(pin)
    except PackageNotFoundError:
        out.append(pin)
print(" ".join(out))
PYEOF
)
if [ -n "$missing" ]; then
  # shellcheck disable=SC2086
  "$PY" -m pip install -q --disable-pip-version-check "numpy<2" $missing 2>&1 | grep -v "^WARNING: Location" || true
  "$PY" -c "import yaml, rich, matplotlib, webdataset" || { echo "setup: pipeline packages did not install" >&2; exit 1; }
fi
# Headless Chromium for tests/test_pipeline_gallery.py (skipped, visibly, where it cannot install).
if ! command -v chromium >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; } 2>/dev/null \
    || echo "setup: note: could not install chromium; the gallery browser test will be skipped" >&2
fi
