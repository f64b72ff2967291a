#!/usr/bin/env bash
# The main job, end to end on the embedded default: the TPA-Net grammar, CPU only.
#   scripts/demo.sh [N]      (N scenes, default 200; output in out/demo/)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
N=${1:-200}
T=.venv/bin/tpadsl
$T check grammar/tpa_net.tpa
$T compile grammar/tpa_net.tpa -o out/demo/tpa_net.ir.json
$T sample out/demo/tpa_net.ir.json -n "$N" --seed 0 --workers 2 -o out/demo/scenes
$T sample --replay out/demo/scenes/scene_000000.json --check
$T backends
echo "demo: $N scenes in out/demo/scenes (manifest.json summarises them)"
