#!/usr/bin/env bash
# IKCP K=10 on one pair of 640x480 views, downsampled as the preset does (voxel_select at the
# method's voxel_size), timed by regrun's own runtime_s (the align call, clouds prepared) and
# end to end. Target (issue 5): < 2 s per pair on 2 cores.
#   bench/ikcp_pair.sh [BUILD_DIR] [SENSOR]      (defaults: build-ikcp, kinect_v1)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build-ikcp}
sensor=${2:-kinect_v1}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/generator/synthgen" "$build/scenes/room.gltf" --views 8 --width 640 --height 480 --sensor "$sensor" \
  --protocol fontana --perturbations 1 --rot-range 5,5 --trans-range 0.1,0.1 --min-overlap 0.5 -q -o "$tmp/ds"
echo "load before: $(uptime)"
for threads in 1 2; do
  start=$(date +%s.%N)
  "$build/registration/regrun" "$tmp/ds" --methods ikcp_k10,ikcp_k1 --problems 0-1 --threads "$threads" -q -o "$tmp/r$threads"
  end=$(date +%s.%N)
  for m in ikcp_k10 ikcp_k1; do
    awk -F, -v m="$m" -v t="$threads" '!/^#/ && $1 != "id" { s += $3; n++; if ($3 > mx) mx = $3 }
      END { printf "%-9s threads=%d  align runtime_s per pair: mean %.3f  max %.3f  (%d pairs)\n", m, t, s/n, mx, n }' \
      "$tmp/r$threads/$m/estimates.csv"
  done
  echo "  regrun wall time (read 8 views' clouds, prepare, 2 methods x 2 pairs): $(echo "$end - $start" | bc) s"
  echo "  load: $(uptime)"
done
