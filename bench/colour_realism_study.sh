#!/usr/bin/env bash
# Colour-using registration methods on ideal colour and on the realistic colour camera (issue 20's
# study, docs/results/colour_realism.md): the same problems of the bundled room, once through a
# pinhole with the exact colour, once through the TUM freiburg1 colour camera's lens
# (tum_fr1_rgb) and --color-camera cmos (shot and read noise, auto exposure, white-balance error,
# Bayer demosaic). Point-to-plane is the colour-blind control. The realistic dataset re-uses the
# ideal one's problems.csv (--problems-from), so every method meets the same misplacements.
# Seed 20261224: no method was tuned on it.
#
# With RIG=path both datasets come from the path rig moving at 0.5 m/s (TUM freiburg1-like
# speeds), and the realistic camera also has view-dependent light (--shading pbr: the glTF BRDF
# with shadows) and a rolling shutter reading its rows out over 33 ms (--line-delay 0.033/H).
#
# usage: bench/colour_realism_study.sh [BUILD_DIR] [OUT_DIR] [METHODS] [WIDTH HEIGHT] [PROBLEMS] [SENSORS] [RIG]
#   defaults: build, /tmp/colour_realism, icp_p2l,color_icp,color6d_icp,color6d_gicp,ikcp_k1,ikcp_k10,
#   320 240, 200 problems, "kinect_v1 tof", ring. Every method gets regrun's clouds at a 0.02 m voxel
#   and its own iteration limits, as bench/sensor_study.sh by default.
# Writes OUT_DIR/<sensor>/{ideal,realistic}/{ds,results} and prints each summary.md.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-build}
OUT=${2:-/tmp/colour_realism}
METHODS=${3:-icp_p2l,color_icp,color6d_icp,color6d_gicp,ikcp_k1,ikcp_k10}
W=${4:-320}
H=${5:-240}
PROBLEMS=${6:-200}
SENSORS=${7:-kinect_v1 tof}
RIG=${8:-ring}
[[ "$BUILD" = /* ]] || BUILD="$ROOT/$BUILD"
SEED=20261224
# The camera matrix of TUM's freiburg1 colour camera at W x H for both; the lens only for the realistic one.
camera=("$BUILD/scenes/room.gltf" --views 16 --width "$W" --height "$H" --camera tum_fr1_rgb --seed "$SEED" -q)
realism=(--color-camera cmos)
case "$RIG" in
  ring) ;;
  path) camera+=(--rig path --speed 0.5)
        realism+=(--shading pbr --line-delay "$(echo "scale=12; 0.033 / $H" | bc)") ;;
  *) echo "colour_realism_study.sh: RIG must be ring or path, got '$RIG'" >&2; exit 2 ;;
esac
params=()
IFS=, read -ra list <<< "$METHODS"
for m in "${list[@]}"; do
  params+=(--param "$m.preprocess.voxel_size=0.02")
done
mkdir -p "$OUT"
for sensor in $SENSORS; do
  d="$OUT/$sensor"
  rm -rf "$d"
  mkdir -p "$d/ideal" "$d/realistic"
  "$BUILD/generator/synthgen" "${camera[@]}" --sensor "$sensor" --distortion none --protocol fontana \
    --rot-range 0,10 --trans-range 0,0.2 --perturbations 4 --min-overlap 0.4 -o "$d/ideal/ds"
  awk -v keep="$PROBLEMS" '/^#|^id,/ {print; next} kept < keep {print; kept++}' "$d/ideal/ds/problems.csv" > "$d/problems.csv"
  "$BUILD/generator/synthgen" "${camera[@]}" --sensor "$sensor" "${realism[@]}" --problems-from "$d/problems.csv" \
    -o "$d/realistic/ds"
  cp "$d/problems.csv" "$d/ideal/ds/problems.csv"
  for colour in ideal realistic; do
    start=$(date +%s.%N)
    "$BUILD/registration/regrun" "$d/$colour/ds" --methods "$METHODS" "${params[@]}" --timeout 60 -q -o "$d/$colour/results"
    echo "== $sensor $colour: regrun wall time $(echo "$(date +%s.%N) - $start" | bc) s"
    "$BUILD/evaluator/regeval" "$d/$colour/results" -q
    cat "$d/$colour/results/report/summary.md"
  done
done
