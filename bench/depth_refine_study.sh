#!/usr/bin/env bash
# Issue 5's depth-refinement study: IKCP depth refinement (Algorithm 4 at the dataset's exact poses,
# and Algorithm 3 + 4 with --multiview from misplaced poses) on the bundled room under each
# sensor, scored by regeval against the exact depth, on every valid pixel and on the pixels
# another view sees (--depth-overlap). The seed is one no parameter was tuned on.
#
# usage: bench/depth_refine_study.sh [BUILD_DIR] [OUT_DIR] [VIEWS] [WIDTH HEIGHT] [SENSORS] [METHODS]
#   defaults: build, /tmp/depth_study, 8 views, 320x240, "tof kinect_v1", ikcp_k1,ikcp_k10
# Writes OUT_DIR/<sensor>/{ds,gt_poses,multiview}/ and prints each run's depth table (all pixels,
# then overlap only).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-build}
OUT=${2:-/tmp/depth_study}
VIEWS=${3:-8}
W=${4:-320}
H=${5:-240}
SENSORS=${6:-tof kinect_v1}
METHODS=${7:-ikcp_k1,ikcp_k10}
[[ "$BUILD" = /* ]] || BUILD="$ROOT/$BUILD"
SEED=20261222
mkdir -p "$OUT"
for sensor in $SENSORS; do
  d="$OUT/$sensor"
  rm -rf "$d"
  mkdir -p "$d"
  "$BUILD/generator/synthgen" "$BUILD/scenes/room.gltf" --views "$VIEWS" --width "$W" --height "$H" --sensor "$sensor" \
    --seed "$SEED" -q -o "$d/ds"
  # --problems 0: one pairwise problem (regrun needs a selection); the depth step refines every view.
  for run in gt_poses multiview; do
    extra=()
    [[ "$run" == multiview ]] && extra=(--multiview)
    start=$(date +%s.%N)
    "$BUILD/registration/regrun" "$d/ds" --methods "$METHODS" --problems 0 --refine-depth "${extra[@]}" -q -o "$d/$run"
    end=$(date +%s.%N)
    echo "== $sensor $run: regrun $(echo "$end - $start" | bc) s"
    "$BUILD/evaluator/regeval" "$d/$run" -q -o "$d/$run/report_all"
    "$BUILD/evaluator/regeval" "$d/$run" --depth-overlap -q -o "$d/$run/report_overlap"
    for rep in report_all report_overlap; do
      echo "-- $rep"
      sed -n '/^## Depth refinement/,/^## /p' "$d/$run/$rep/summary.md" | grep '^|'
    done
  done
done
