#!/usr/bin/env bash
# super_resolution_benchmark --methods: the table has the rows asked for and no other, and a method
# it does not know is refused before anything runs; --shape limits the --shapes table to that shape.
# Usage: benchmark_methods_test.sh BENCHMARK
set -euo pipefail
bench=$1
out=$("$bench" --ablation --shape smooth-torus --points 1500 --methods "QSR,local fit")
rows=$(printf '%s\n' "$out" | awk -F'|' '/^\| / && $2 !~ /method|---/ { gsub(/^ +| +$/, "", $2); print $2 }')
expected=$(printf 'input\nQSR\nlocal fit')
if [ "$rows" != "$expected" ]; then
  echo "rows: [$rows], expected [$expected]"
  exit 1
fi
set +e
err=$("$bench" --ablation --methods "QSR,QSR (no such thing)" 2>&1 >/dev/null)
rc=$?
set -e
if [ "$rc" -ne 2 ] || [[ "$err" != *"unknown method 'QSR (no such thing)'"* ]]; then
  echo "an unknown method: exit $rc, message [$err]"
  exit 1
fi
shapes=$("$bench" --shapes --shape smooth-torus --points 1500 --methods "local fit" | awk '/^### / { print $2 }')
if [ "$shapes" != "smooth-torus" ]; then
  echo "--shapes --shape smooth-torus: tables of [$shapes]"
  exit 1
fi
echo "rows: $(printf '%s' "$rows" | tr '\n' ',') ; unknown method refused; --shape: one table"
