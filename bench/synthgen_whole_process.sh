#!/usr/bin/env bash
# Whole-process synthgen timing: 8 views at 640x480 of the bundled room, every file written.
# Prints synthgen's own split (load, BVH, render, encode+write+overlap) and the wall time of 5 runs.
# Usage: bench/synthgen_whole_process.sh [build-dir]
set -euo pipefail
build="${1:-$(cd "$(dirname "$0")/.." && pwd)/build}"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for i in 1 2 3 4 5; do
  start=$(date +%s.%N)
  "$build/generator/synthgen" --views 8 -o "$out/ds" --overwrite | grep '^time:'
  end=$(date +%s.%N)
  echo "run $i wall: $(echo "$end - $start" | bc) s"
done
