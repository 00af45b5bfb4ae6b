#!/usr/bin/env bash
# The scale measurements of docs/performance.md "Scale" (issue 7): wall time and peak RSS of
#  1. synthgen on a 5.1-million-triangle scene (bench/big_scene.py), 8 VGA kinect_v1 views;
#  2. synthgen of a 200-view VGA kinect_v1 dataset of the room with 79,600 problems
#     (every ordered pair has overlap >= 0.1; 2 misplacements per pair, fontana protocol);
#  3. regeval scoring all of them (a results folder from bench/scale_results.py).
# usage: bench/scale_study.sh BUILD_DIR WORK_DIR       (needs /usr/bin/time and python3-numpy; ~4 GB of disk)
set -euo pipefail
BUILD=${1:?usage: bench/scale_study.sh BUILD_DIR WORK_DIR}
WORK=${2:?usage: bench/scale_study.sh BUILD_DIR WORK_DIR}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$WORK"
measure() {  # label, command...: prints the tool's summary and the wall time / peak RSS
  local label=$1; shift
  /usr/bin/time -v "$@" > "$WORK/$label.log" 2>&1
  grep -E "^(dataset|scene|views|problems|time):" "$WORK/$label.log" || true
  echo "$label: wall $(grep 'Elapsed (wall' "$WORK/$label.log" | awk '{print $NF}'), peak RSS $(grep 'Maximum resident' "$WORK/$label.log" | awk '{printf "%.2f GiB", $NF/1048576}'), CPU $(grep 'Percent of CPU' "$WORK/$label.log" | awk '{print $NF}')"
}
/usr/bin/python3 "$here/big_scene.py" "$WORK/big5m.ply"
measure big_scene "$BUILD/generator/synthgen" "$WORK/big5m.ply" --views 8 --rig-radius 2.2 --width 640 --height 480 \
  --sensor kinect_v1 -o "$WORK/big_ds" --overwrite
measure views200 "$BUILD/generator/synthgen" "$BUILD/scenes/room.gltf" --views 200 --width 640 --height 480 --sensor kinect_v1 \
  --protocol fontana --min-overlap 0.1 --perturbations 2 --seed 7 -o "$WORK/ds200" --overwrite
rm -rf "$WORK/res200"
/usr/bin/python3 "$here/scale_results.py" "$WORK/ds200" "$WORK/res200/perturbed_gt"
measure regeval200 "$BUILD/evaluator/regeval" "$WORK/res200" --dataset "$WORK/ds200" -q --overwrite -o "$WORK/rep200"
du -sh "$WORK/ds200" "$WORK/rep200"
