#!/usr/bin/env bash
# What time costs (issue 20 item 5's benchmark): 8 views of the bundled room along the path rig
# at 640x480 with kinect_v1 depth and the realistic colour camera (the tum_fr1_rgb preset's lens,
# --color-camera cmos at a fixed 10 ms exposure, the one --exposure-time 0.01 sets), as
# bench/color_camera.sh's realistic run,
#   static:  a global-shutter colour camera at the depth instant (the same rig in time, --fps 30)
#   offset:  + Kinect v1's colour-depth offset and jitter (one colour render, other instants)
#   timed:   + rolling shutter (30 us a row) and motion blur (10 ms, 8 sub-frames)
# Prints synthgen's render time (render + sensor model + colour camera) of each run; the target
# is timed <= 6 x static. Usage: bench/time.sh [build] [runs]
set -euo pipefail
build="${1:-$(cd "$(dirname "$0")/.." && pwd)/build}"
runs=${2:-5}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {  # label, synthgen arguments...
  local label=$1; shift
  for i in $(seq "$runs"); do
    rm -rf "$out/ds"
    "$build/generator/synthgen" --views 8 --rig path --arc 90 --fps 30 --camera tum_fr1_rgb --sensor kinect_v1 \
      --color-camera cmos --color-param auto_exposure=0 --color-param exposure_s=0.01 -o "$out/ds" "$@" | sed -n "s/^time: *\(.*\)/$label run $i: \1/p"
  done
}
run "static colour (global shutter)        "
run "colour-depth offset 15 ms +- 3 ms     " --color-time-offset 0.015 --color-time-jitter 0.003
run "rolling shutter + blur, 8 sub-frames  " --line-delay 30e-6 --exposure-time 0.01 --blur-samples 8
