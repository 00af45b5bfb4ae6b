#!/usr/bin/env bash
# The Comparative Evaluation thesis's comparison on our data (docs/results/seed003.md, issue 6): the thesis's method set
# (ICP point-to-point, point-to-plane, multi-scale ICP, FPFH + RANSAC, FGR) plus ours (GICP, IKCP
# K = 10, and the global + local pipelines the seed's limitations section recommends) on the bundled
# scenes under each SENSOR, thesis protocol (misplacements up to 60° and 0.5 m per axis).
# usage: bench/seed003_study.sh BUILD_DIR WORK_DIR [SENSORS] [PROBLEMS] [VIEWS] [THREADS] [SCENES]
#   SENSORS  comma-separated (default ideal,kinect_v1); PROBLEMS per dataset, the first of
#   problems.csv (default 24); VIEWS ring views at 320x240 (default 12); THREADS regrun --threads
#   (default 0 = all); SCENES comma-separated from room, tabletop, street (default room,tabletop;
#   the street is the seed's ETH-like laser data: use it with SENSORS tls — scans at a 0.5° step,
#   local methods on 10 cm voxels, IKCP without its colour term since scans have no colour).
#   Pairs with overlap >= 0.3, 2 misplacements per pair, seed 3003 (no method was tuned on it).
# Writes the datasets WORK_DIR/<scene>_<sensor>/ (the folder name is the report's column label)
# and their results WORK_DIR/results/<scene>_<sensor>/, then scores everything with one regeval call
# over those results folders (datasets as columns: the seed's table layout) into WORK_DIR/report
# (WORK_DIR/report/summary.md has the tables).
set -euo pipefail
BUILD=${1:?usage: bench/seed003_study.sh BUILD_DIR WORK_DIR [SENSORS] [PROBLEMS] [VIEWS] [THREADS] [SCENES]}
WORK=${2:?usage: bench/seed003_study.sh BUILD_DIR WORK_DIR [SENSORS] [PROBLEMS] [VIEWS] [THREADS] [SCENES]}
SENSORS=${3:-ideal,kinect_v1}
PROBLEMS=${4:-24}
VIEWS=${5:-12}
THREADS=${6:-0}
SCENES=${7:-room,tabletop}
METHODS=icp_p2p,icp_p2l,multiscale_icp,ransac,fgr,gicp,ikcp_k10,ransac+icp_p2l,fgr+icp_p2l
mkdir -p "$WORK"
results=()
IFS=, read -ra sensors <<< "$SENSORS"
IFS=, read -ra scenes <<< "$SCENES"
for scene in "${scenes[@]}"; do
  extra=()
  case "$scene" in
    room) rig=(); voxel=0.02 ;;
    tabletop) rig=(--rig-radius 0.9 --rig-height 0.6); voxel=0.005 ;;  # the default ring sees the table edge-on
    street) rig=(--sensor-param step_deg=0.5); voxel=0.1; extra=(--param ikcp_k10.sigma_c=0) ;;
    *) echo "unknown scene $scene (room, tabletop, street)" >&2; exit 2 ;;
  esac
  for sensor in "${sensors[@]}"; do
    ds="$WORK/${scene}_${sensor}" res="$WORK/results/${scene}_${sensor}"
    rm -rf "$ds" "$res"
    mkdir -p "$WORK/results"
    "$BUILD/generator/synthgen" "$BUILD/scenes/$scene.gltf" "${rig[@]}" --views "$VIEWS" --width 320 --height 240 \
      --sensor "$sensor" --protocol thesis --min-overlap 0.3 --perturbations 2 --seed 3003 -q -o "$ds"
    awk -v keep="$PROBLEMS" '/^#|^id,/ {print; next} kept < keep {print; kept++}' "$ds/problems.csv" > "$ds/problems.csv.tmp"
    mv "$ds/problems.csv.tmp" "$ds/problems.csv"
    # Local methods (and the local stage of a pipeline) on VOXEL-downsampled clouds; ransac and fgr
    # prepare their own 5 cm clouds (the Comparative Evaluation thesis's preset).
    params=()
    IFS=, read -ra list <<< "$METHODS"
    for m in "${list[@]}"; do params+=(--param "$m.preprocess.voxel_size=$voxel"); done
    params+=("${extra[@]}")
    start=$(date +%s)
    "$BUILD/registration/regrun" "$ds" --methods "$METHODS" "${params[@]}" --timeout 120 --threads "$THREADS" -q -o "$res"
    echo "== ${scene}_${sensor}: $(grep -vc '^#\|^id,' "$ds/problems.csv") problems, regrun $(( $(date +%s) - start )) s"
    results+=("$res")
  done
done
"$BUILD/evaluator/regeval" "${results[@]}" -q --overwrite -o "$WORK/report"
echo "summary: $WORK/report/summary.md"
