#!/usr/bin/env bash
# The main job, end to end on the embedded default (the TPA-Net grammar, generated shapes, CPU):
# sample scenes with captions, simulate one with Warp MPM, render it with Blender, print captions.
#   scripts/demo.sh [N]      (N scenes, default 100; everything goes to out/demo/)
set -euo pipefail
cd "$(dirname "$0")/.."
TPADSL_EXTRAS= scripts/setup.sh
N=${1:-100}
T=.venv/bin/tpadsl
OUT=out/demo
$T check grammar/tpa_net.tpa
$T compile grammar/tpa_net.tpa -o "$OUT/tpa_net.ir.json"
$T sample "$OUT/tpa_net.ir.json" -n "$N" --seed 0 --workers 2 --captions 8 -o "$OUT/scenes"
$T sample --replay "$OUT/scenes/scene_000000.json" --check
$T backends
# one scene the MPM family simulates: 1 s at a coarse grid, then 2 views x 6 frames at 128x128
scene=$(grep -l '"simulator":"mpm"' "$OUT"/scenes/scene_*.json | head -n 1)
$T simulate "$scene" --duration 1.0 --set resolution=40 --overwrite
$T render "$scene" --views 2 --resolution 128 --samples 6 --frames 0:24:4 --overwrite
$T describe "$scene" -n 4
echo "demo: $N scenes in $OUT/scenes (manifest.json summarises them); $scene simulated and rendered to ${scene%.json}/"
