#!/usr/bin/env bash
# What the realistic colour camera costs (issue 20's benchmark): 8 views of the bundled room at
# 640x480 with kinect_v1 depth, through the same camera matrix (the tum_fr1_rgb preset),
#   ideal:     pinhole (--distortion none), ideal colour: today's kinect_v1
#   realistic: the preset's Brown-Conrady lens, --color-camera cmos (noise, auto exposure, AWB, Bayer)
#   realistic + pbr: the same with --shading pbr (the glTF BRDF, occlusion-ray shadows)
# and, for the yardstick "one exact render", the ideal sensor on the pinhole. Prints synthgen's
# render time (render + sensor model + colour camera) of each run. Usage: bench/color_camera.sh [build] [runs]
set -euo pipefail
build="${1:-$(cd "$(dirname "$0")/.." && pwd)/build}"
runs=${2:-5}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {  # label, synthgen arguments...
  local label=$1; shift
  for i in $(seq "$runs"); do
    rm -rf "$out/ds"
    "$build/generator/synthgen" --views 8 --camera tum_fr1_rgb -o "$out/ds" "$@" | sed -n "s/^time: *\(.*\)/$label run $i: \1/p"
  done
}
run "exact render (ideal sensor, pinhole)  " --sensor ideal --distortion none
run "kinect_v1, pinhole, ideal colour      " --sensor kinect_v1 --distortion none
run "kinect_v1, lens, cmos colour camera   " --sensor kinect_v1 --color-camera cmos
run "kinect_v1, lens, cmos, pbr shading    " --sensor kinect_v1 --color-camera cmos --shading pbr
