#!/usr/bin/env bash
# Runtime ratio ours / Open3D for FPFH + RANSAC and FPFH + FGR on the same clouds, in one run.
#
# usage: bench/global_vs_open3d.sh BUILD DATASET [PROBLEMS] [ROUNDS]
#   BUILD     build folder with registration/regrun built with the Open3D peers
#   DATASET   a synthgen dataset (e.g. seed003.md's room_ideal)
#   PROBLEMS  regrun --problems selection (default 0-11)
#   ROUNDS    rounds (default 2); each runs the four methods with --threads 1 (one problem at
#             a time, every method on one thread), odd rounds in the order ours, Open3D's, even
#             rounds reversed, so that neither side always runs first on a problem; each round
#             first runs fgr+icp_p2l, not reported, to warm the process's heap (whichever method
#             runs first otherwise pays the page faults of fresh memory: ~0.1 s a problem here)
# Prints per round and overall the mean seconds per problem (regrun's runtime_s: align() only,
# the shared cloud loading excluded; both sides prepare their 5 cm clouds with our
# prepare_feature_clouds inside it) and the ratios, plus each method's success count.
set -euo pipefail
build=${1:?usage: $0 BUILD DATASET [PROBLEMS] [ROUNDS]}
dataset=${2:?usage: $0 BUILD DATASET [PROBLEMS] [ROUNDS]}
problems=${3:-0-11}
rounds=${4:-2}
out=$(mktemp -d /tmp/synthreg_global_bench.XXXXXX)
trap 'rm -rf "$out"' EXIT
for round in $(seq 1 "$rounds"); do
  if (( round % 2 )); then order="ransac,open3d_ransac,fgr,open3d_fgr"; else order="open3d_fgr,fgr,open3d_ransac,ransac"; fi
  order="fgr+icp_p2l,$order"
  "$build/registration/regrun" "$dataset" --methods "$order" --threads 1 --problems "$problems" -q -o "$out/r$round" >/dev/null
done
/usr/bin/python3 - "$out" "$rounds" <<'PY'
import csv, sys, pathlib
out, rounds = pathlib.Path(sys.argv[1]), int(sys.argv[2])
def read(r, m):
    rows = [l for l in (out / f"r{r}" / m / "estimates.csv").read_text().splitlines() if l and not l.startswith("#")]
    rec = list(csv.DictReader(rows))
    return sum(float(x["runtime_s"]) for x in rec) / len(rec), sum(x["status"] == "ok" for x in rec), len(rec)
total = {m: 0.0 for m in ("ransac", "open3d_ransac", "fgr", "open3d_fgr")}
for r in range(1, rounds + 1):
    t = {m: read(r, m) for m in total}
    for m in total: total[m] += t[m][0] / rounds
    print(f"round {r}: " + ", ".join(f"{m} {t[m][0]:.3f} s" for m in total) +
          f"; ratio ransac {t['ransac'][0] / t['open3d_ransac'][0]:.2f}, fgr {t['fgr'][0] / t['open3d_fgr'][0]:.2f}")
ok = {m: read(1, m) for m in total}
print("status ok: " + ", ".join(f"{m} {ok[m][1]}/{ok[m][2]}" for m in total))
print(f"overall: ransac {total['ransac']:.3f} s vs open3d_ransac {total['open3d_ransac']:.3f} s = {total['ransac'] / total['open3d_ransac']:.2f}; "
      f"fgr {total['fgr']:.3f} s vs open3d_fgr {total['open3d_fgr']:.3f} s = {total['fgr'] / total['open3d_fgr']:.2f}")
PY
