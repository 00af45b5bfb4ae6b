#!/usr/bin/env bash
# Whole-process timing of regeval (issue 4 benchmark): 10,000 pairwise problems from a 20-view
# synthgen dataset of the bundled room, one method folder, full report. Target: < 3 s on 2 cores.
#
# usage: bench/regeval_whole_process.sh [BUILD_DIR] [WIDTH HEIGHT] [EXTRA_REGEVAL_ARGS...]
#   BUILD_DIR defaults to build; the image size to 320x240 (76,800 exact points per view).
# Prints the wall time of each of 3 runs and the best. Needs /usr/bin/python3 (no numpy).
set -euo pipefail
BUILD=${1:-build}
W=${2:-320}
H=${3:-240}
shift $(( $# > 3 ? 3 : $# ))
ROOT=$(cd "$(dirname "$0")/.." && pwd)
[[ "$BUILD" = /* ]] || BUILD="$ROOT/$BUILD"
SYNTHGEN="$BUILD/generator/synthgen"
REGEVAL="$BUILD/evaluator/regeval"
SCENE="$BUILD/scenes/room.gltf"
work=${REGEVAL_BENCH_DIR:-$(mktemp -d)}
mkdir -p "$work"
[[ -n "${REGEVAL_BENCH_DIR:-}" ]] || trap 'rm -rf "$work"' EXIT

# 1. The problem list: every ordered pair of 20 ring views (380) × 27 thesis perturbations,
#    cut to exactly 10,000 rows (a tiny render suffices: problems do not depend on resolution).
"$SYNTHGEN" "$SCENE" --views 20 --width 32 --height 24 --min-overlap 0 --perturbations 27 -q -o "$work/list"
/usr/bin/python3 - "$work/list/problems.csv" "$work/problems.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
head = [l for l in lines if l.startswith('#') or l.startswith('id,')]
rows = [l for l in lines if l and not l.startswith('#') and not l.startswith('id,')]
assert len(rows) >= 10000, len(rows)
open(sys.argv[2], 'w').write('\n'.join(head + rows[:10000]) + '\n')
PY
# 2. The dataset at the benchmark resolution with exactly those problems.
"$SYNTHGEN" "$SCENE" --views 20 --width "$W" --height "$H" --problems-from "$work/problems.csv" -q -o "$work/ds"
# 3. A method that answers every problem with its initial guess T_init·T_gt (full matrices).
mkdir -p "$work/results/initial"
/usr/bin/python3 - "$work/ds" "$work/results/initial" <<'PY'
import json, sys
ds, out = sys.argv[1], sys.argv[2]
m = json.load(open(ds + '/dataset.json'))
P = {v['index']: [v['T_world_camera'][4 * r:4 * r + 4] for r in range(4)] for v in m['views']}
def mul(A, B): return [[sum(A[i][k] * B[k][j] for k in range(4)) for j in range(4)] for i in range(4)]
def inv(T):
    R = [[T[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(R[i][k] * T[k][3] for k in range(3)) for i in range(3)]
    return [R[0] + [t[0]], R[1] + [t[1]], R[2] + [t[2]], [0, 0, 0, 1]]
rows = ['id,status,runtime_s,' + ','.join(f't{r}{c}' for r in range(3) for c in range(4))]
for l in open(ds + '/problems.csv'):
    if l.startswith('#') or l.startswith('id,'): continue
    c = l.strip().split(',')
    s, t = int(c[1]), int(c[2])
    Ti = [[float(x) for x in c[4 + 4 * r:8 + 4 * r]] for r in range(3)] + [[0, 0, 0, 1]]
    E = mul(Ti, mul(inv(P[t]), P[s]))
    rows.append(f'{c[0]},ok,0.01,' + ','.join(repr(E[r][k]) for r in range(3) for k in range(4)))
open(out + '/estimates.csv', 'w').write('\n'.join(rows) + '\n')
json.dump({'name': 'initial', 'dataset': ds}, open(out + '/method.json', 'w'))
PY
echo "dataset: 20 views at ${W}x${H}, $(grep -vc '^#' "$work/ds/problems.csv") lines in problems.csv (incl. header)"
best=""
for run in 1 2 3; do
  start=$(date +%s.%N)
  "$REGEVAL" "$work/results" -q --overwrite "$@"
  end=$(date +%s.%N)
  t=$(echo "$end - $start" | bc -l)
  printf 'run %d: %.3f s\n' "$run" "$t"
  if [[ -z "$best" ]] || (( $(echo "$t < $best" | bc -l) )); then best=$t; fi
done
rows=$(($(grep -vc '^#' "$work/results/report/per_problem.csv") - 1))
printf 'regeval whole process, %d problems: best %.3f s\n' "$rows" "$best"
