#!/usr/bin/env bash
# The libFuzzer targets of test/fuzz (readers, the tool's options, the pipeline on small .xyz files),
# built with clang, AddressSanitizer and UndefinedBehaviorSanitizer in build-sanitize (the sanitizer
# build's support library, compiled once for its tests and these), each run for a
# bounded time from its corpus in test/fuzz/corpus. New inputs found go to a temporary folder, never
# into the repository. Usage (after scripts/setup.sh): scripts/fuzz.sh [SECONDS_PER_TARGET] (default 30).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}

bash scripts/configure_sanitize.sh
echo "building the fuzz targets with clang in build-sanitize (log in build-sanitize.log)"
targets=(fuzz_read_xyz fuzz_read_ply fuzz_read_off fuzz_options fuzz_pipeline)
cmake --build build-sanitize -j "$(nproc)" --target "${targets[@]}" >> build-sanitize.log 2>&1 ||
  { tail -n 50 build-sanitize.log; exit 1; }

# a huge allocation announced by a malformed file must come back as std::bad_alloc, which the readers
# turn into a File_error, rather than abort
export ASAN_OPTIONS=allocator_may_return_null=1:max_allocation_size_mb=1024:detect_leaks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
corpus_of() {
  case $1 in
    fuzz_read_xyz | fuzz_pipeline) echo test/fuzz/corpus/xyz ;;
    fuzz_read_ply) echo test/fuzz/corpus/ply ;;
    fuzz_read_off) echo test/fuzz/corpus/off ;;
    fuzz_options) echo test/fuzz/corpus/options ;;
  esac
}
for t in "${targets[@]}"; do
  mkdir -p "$work/$t"
  max_len=8192
  [ "$t" = fuzz_pipeline ] && max_len=4096
  if ! build-sanitize/test/fuzz/$t "$work/$t" "$(corpus_of $t)" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=3000 \
    -malloc_limit_mb=4096 -max_len=$max_len -artifact_prefix="$work/" -print_final_stats=1 > "$work/$t.log" 2>&1; then
    echo "FAILED: $t"
    grep -v '^#' "$work/$t.log" | tail -n 40
    for a in "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-*; do
      [ -e "$a" ] && { echo "input that failed ($a):"; head -c 600 "$a" | od -c | head -n 20; }
    done
    exit 1
  fi
  echo "ok: $t, $(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" | grep -o '[0-9]*$') runs in ${seconds} s"
done
