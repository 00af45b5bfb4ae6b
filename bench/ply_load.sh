#!/usr/bin/env bash
# Loading a big scanned-style scene (issue 22 item 4): the 5.1-million-triangle binary PLY of
# bench/big_scene.py, 8 VGA kinect_v1 views, read by our PLY reader (src/scene_ply.cpp) and by
# assimp (the same bytes under another extension, which assimp recognises by content), back to
# back in one binary; Open3D's read_triangle_mesh and a plain read of the bytes as references.
# Prints synthgen's load time, the whole process and its peak RSS, and whether the two datasets
# are byte-identical (they must be, but for the scene path in dataset.json).
# usage: bench/ply_load.sh BUILD_DIR WORK_DIR     (needs /usr/bin/time, python3-numpy, python3-open3d)
set -euo pipefail
BUILD=${1:?usage: bench/ply_load.sh BUILD_DIR WORK_DIR}
WORK=${2:?usage: bench/ply_load.sh BUILD_DIR WORK_DIR}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$WORK"
[ -f "$WORK/big5m.ply" ] || /usr/bin/python3 "$here/big_scene.py" "$WORK/big5m.ply"
cp "$WORK/big5m.ply" "$WORK/big5m.assimp"
for reader in ply assimp; do
  /usr/bin/time -v "$BUILD/generator/synthgen" "$WORK/big5m.$reader" --views 8 --rig-radius 2.2 --width 640 --height 480 \
    --sensor kinect_v1 -o "$WORK/ds_$reader" --overwrite > "$WORK/$reader.log" 2>&1
  echo "$reader: $(grep '^time:' "$WORK/$reader.log" | sed 's/^time: *//'), wall $(grep 'Elapsed (wall' "$WORK/$reader.log" | awk '{print $NF}'), peak RSS $(grep 'Maximum resident' "$WORK/$reader.log" | awk '{printf "%.2f GiB", $NF/1048576}')"
done
/usr/bin/python3 - "$WORK/big5m.ply" <<'PY'
import sys, time
import open3d as o3d
t = time.perf_counter(); mesh = o3d.io.read_triangle_mesh(sys.argv[1]); t1 = time.perf_counter() - t
t = time.perf_counter(); open(sys.argv[1], "rb").read(); t2 = time.perf_counter() - t
print(f"open3d read_triangle_mesh: {t1:.3f} s ({len(mesh.triangles)} triangles); reading the bytes: {t2:.3f} s")
PY
if diff -rq -x dataset.json "$WORK/ds_ply" "$WORK/ds_assimp" >/dev/null &&
   diff <(sed 's/big5m\.assimp/big5m.ply/' "$WORK/ds_assimp/dataset.json") "$WORK/ds_ply/dataset.json" >/dev/null; then
  echo "datasets: byte-identical (dataset.json up to the scene's file name)"
else
  echo "datasets: DIFFER"; exit 1
fi
