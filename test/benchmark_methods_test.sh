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
# EAR+APSS: APSS projects EAR's points, so it keeps their count and brings them nearer the surface
pair=$("$bench" --shapes --shape smooth-torus --points 1500 --methods "EAR,EAR+APSS" |
  awk -F'|' '$2 ~ /^ (EAR|EAR\+APSS) $/ { gsub(/ /, "", $2); printf "%s %s %s\n", $2, $5, $9 }')
if ! printf '%s\n' "$pair" | awk '$1 == "EAR" { a = $2; n = $3 } $1 == "EAR+APSS" { b = $2; m = $3 }
     END { exit !(a > 0 && b > 0 && b < a && m > 0.99 * n && m <= n) }'; then
  echo "EAR and EAR+APSS (method, accuracy, points): [$pair]"
  exit 1
fi
echo "rows: $(printf '%s' "$rows" | tr '\n' ',') ; unknown method refused; --shape: one table; EAR+APSS nearer than EAR"
