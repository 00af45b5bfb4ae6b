#!/usr/bin/env bash
# Issue 5's sensor study: every local registration method on >= 200 problems per sensor
# (kinect_v1, tof) of the bundled room, scored by regeval. The problems are generated with a
# seed no method was tuned on (the tests and the tuning used seed 0 and other scenes' pairs).
#
# usage: bench/sensor_study.sh [BUILD_DIR] [OUT_DIR] [METHODS] [WIDTH HEIGHT] [VOXEL] [ITERS] [PROBLEMS] [SENSORS]
#   BUILD_DIR defaults to build, OUT_DIR to /tmp/sensor_study, METHODS to every local method,
#   the image size to 320x240, VOXEL to 0.02 m: every method gets the same clouds, downsampled
#   at VOXEL by regrun (`--param M.preprocess.voxel_size`; IKCP's own default is 0.02 m too),
#   as the IKCP paper compares methods on one downsampled input. (Without it the ICP family runs on
#   all 76,800 points of a 320x240 view: the 9-method kinect_v1 study then used more than an
#   hour of CPU without finishing on the 2-core machine.)
#   ITERS (default: the methods' own) caps max_iterations per distance stage of the ICP family
#   (icp_p2p, icp_p2l, gicp, color_icp, color6d_icp, color6d_gicp); 30 is Open3D's default. Under
#   sensor noise the correspondences keep switching, the increments never fall below the 1e-6
#   tolerances and every stage runs its whole budget (icp_p2p's 5 stages x 100 = 500 iterations).
#   IKCP (its EM converges) and multiscale_icp (its levels are 50/30/14) keep their own.
#   PROBLEMS (default: all) keeps the first PROBLEMS problems of problems.csv (e.g. 200), so regrun
#   runs and regeval scores exactly those (regeval counts a problem without a result as failed).
#   SENSORS (default "kinect_v1 tof"): the sensors to run. The Open3D peers (open3d_icp_p2p,
#   open3d_icp_p2l, open3d_gicp, open3d_color_icp; docs/registration.md "Peer backends") take the
#   same voxel and ITERS settings as their counterparts.
# Writes OUT_DIR/<sensor>/{ds,results,results/report} and prints each sensor's summary.md.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-build}
OUT=${2:-/tmp/sensor_study}
METHODS=${3:-icp_p2p,icp_p2l,gicp,color_icp,color6d_icp,color6d_gicp,multiscale_icp,ikcp_k1,ikcp_k10}
W=${4:-320}
H=${5:-240}
VOXEL=${6:-0.02}
ITERS=${7:-}
PROBLEMS=${8:-}
SENSORS=${9:-kinect_v1 tof}
[[ "$BUILD" = /* ]] || BUILD="$ROOT/$BUILD"
SEED=20261217
mkdir -p "$OUT"
for sensor in $SENSORS; do
  d="$OUT/$sensor"
  rm -rf "$d"
  mkdir -p "$d"
  # 16 ring views (320x240 by default); pairs with overlap >= 0.4 (64 ordered pairs); perturbations up to
  # 10 deg / 0.2 m (the local-method regime of issue 5) about the source centroid, 4 per pair.
  "$BUILD/generator/synthgen" "$BUILD/scenes/room.gltf" --views 16 --width "$W" --height "$H" --sensor "$sensor" \
    --protocol fontana --rot-range 0,10 --trans-range 0,0.2 --perturbations 4 --min-overlap 0.4 --seed "$SEED" -q -o "$d/ds"
  if [[ -n "$PROBLEMS" ]]; then
    awk -v keep="$PROBLEMS" '/^#|^id,/ {print; next} kept < keep {print; kept++}' "$d/ds/problems.csv" > "$d/ds/problems.csv.tmp"
    mv "$d/ds/problems.csv.tmp" "$d/ds/problems.csv"
  fi
  n=$(grep -vc '^#\|^id,' "$d/ds/problems.csv" || true)
  echo "== $sensor: $n problems"
  start=$(date +%s.%N)
  params=()
  IFS=, read -ra list <<< "$METHODS"
  for m in "${list[@]}"; do
    params+=(--param "$m.preprocess.voxel_size=$VOXEL")
    case "$m" in
      icp_p2p|icp_p2l|gicp|color_icp|color6d_icp|color6d_gicp|open3d_icp_p2p|open3d_icp_p2l|open3d_gicp|open3d_color_icp)
        [[ -z "$ITERS" ]] || params+=(--param "$m.max_iterations=$ITERS") ;;
    esac
  done
  "$BUILD/registration/regrun" "$d/ds" --methods "$METHODS" "${params[@]}" --timeout 60 -o "$d/results"
  end=$(date +%s.%N)
  echo "regrun wall time: $(echo "$end - $start" | bc) s"
  "$BUILD/evaluator/regeval" "$d/results" -q
  cat "$d/results/report/summary.md"
done
