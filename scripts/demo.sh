#!/usr/bin/env bash
# The main job, end to end on the embedded default (the TPA-Net grammar, generated shapes, CPU):
# a small dataset made by `tpadsl run` (sample -> assets -> simulate -> verify -> caption ->
# render -> write), its WebDataset shards and its gallery. Rerunning resumes.
#   scripts/demo.sh [N]      (N scenes, default 4; everything goes to out/demo/)
set -euo pipefail
cd "$(dirname "$0")/.."
TPADSL_EXTRAS= scripts/setup.sh
N=${1:-4}
T=.venv/bin/tpadsl
OUT=out/demo
$T check grammar/tpa_net.tpa
$T backends
# 36 frames (1.5 s) per scene on a coarse MPM grid; 2 views at 96x96, 2 samples per pixel
$T run -n "$N" -o "$OUT" --views 2 --frames 36 --resolution 96 --workers 2 \
  --set simulate.resolution=32 --set render.samples=2 --set verify.attempts=8
$T export "$OUT" --webdataset >/dev/null
echo "demo: $OUT/manifest.jsonl ($(wc -l < "$OUT/manifest.jsonl") scenes), gallery $OUT/gallery/index.html," \
     "coverage $OUT/coverage/, shards $OUT/webdataset/"
