#!/usr/bin/env bash
# Process start-up of the three tools: the best of N runs of `synthgen --version`,
# `regrun --help` and `regeval --version`, and of a test executable listing no test, for one or
# two build folders (before / after, back to back). Usage: bench/startup.sh BUILD [BASE_BUILD] [N]
set -euo pipefail
build=$1; base=${2:-}; runs=${3:-20}
tmp=$(mktemp); trap 'rm -f "$tmp"' EXIT
best() {  # best wall time of $runs runs of "$@", seconds
  local best=999 t
  for _ in $(seq "$runs"); do
    /usr/bin/time -f "%e" -o "$tmp" "$@" > /dev/null 2>&1 || true
    t=$(tail -1 "$tmp")
    best=$(awk -v a="$best" -v b="$t" 'BEGIN { print (b < a ? b : a) }')
  done
  echo "$best"
}
row() {
  local dir=$1
  local tests="-"
  if [ -x "$dir/tests/test_io" ]; then tests=$(best "$dir/tests/test_io" --gtest_filter=NONE); fi
  printf "%-28s synthgen --version %5s s  regrun --help %5s s  regeval --version %5s s  test_io %5s s  (synthgen maps %s libraries)\n" \
    "$dir" "$(best "$dir/generator/synthgen" --version)" "$(best "$dir/registration/regrun" --help)" \
    "$(best "$dir/evaluator/regeval" --version)" "$tests" "$(ldd "$dir/generator/synthgen" | wc -l)"
}
row "$build"
if [ -n "$base" ]; then row "$base"; fi
