#!/usr/bin/env bash
# The super_resolve tool from the command line: outputs, messages, exit codes, no partial files.
#   tool_test.sh SUPER_RESOLVE GENERATE_SHAPE
set -u
tool=$1
gen=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
failures=0
check() { # description, condition (a command)
  if eval "$2"; then echo "ok: $1"; else echo "FAILED: $1"; failures=$((failures + 1)); fi
}

"$gen" knurled-torus "$dir/in.xyz" --points 3000 --period 0.1 --amplitude 0.008 > /dev/null
n_in=$(wc -l < "$dir/in.xyz")

out=$("$tool" "$dir/in.xyz" -o "$dir/out.xyz" 2>&1); rc=$?
check "runs with default parameters" "[ $rc -eq 0 ] && [ -s '$dir/out.xyz' ]"
check "prints parameters, counts and stage times" "echo \"\$out\" | grep -q 'patch_radius' && echo \"\$out\" | grep -q 'stages:' && echo \"\$out\" | grep -q 'wrote'"
check "writes 6 columns" "[ \"\$(head -1 '$dir/out.xyz' | wc -w)\" -eq 6 ]"

"$tool" --no-merge "$dir/in.xyz" -o "$dir/out.ply" --output-size 10000 --quiet; rc=$?
check "binary ply output with an exact size" "[ $rc -eq 0 ] && head -c 300 '$dir/out.ply' | grep -q 'binary_little_endian' && head -c 300 '$dir/out.ply' | grep -q 'element vertex 10000'"
"$tool" --no-merge "$dir/out.ply" -o "$dir/again.xyz" --quiet --output-size 20000; rc=$?
check "reads its own ply" "[ $rc -eq 0 ] && [ \$(wc -l < '$dir/again.xyz') -eq 20000 ]"

check "merges similar samples by default, and says so" "echo \"\$out\" | grep -q 'merged similar samples: [1-9]'"
out=$("$tool" "$dir/in.xyz" -o "$dir/fast.xyz" --no-merge 2>&1); rc=$?
check "--no-merge: no merge, and 3-spacing patches" "[ $rc -eq 0 ] && [ -s '$dir/fast.xyz' ] && ! echo \"\$out\" | grep -q 'merged similar samples' && \"$tool\" '$dir/in.xyz' --explain --no-merge | grep -q '^patch_radius: 3 average spacings'"

# an output far smaller than the input: resampling by quarters, not one elimination whose neighbourhoods
# hold every candidate (it took 20 s for one point from 2,000 and grows as the cube)
for size in 1 10; do
  timeout 60 "$tool" --no-merge "$dir/in.xyz" -o "$dir/small.xyz" --output-size $size --quiet; rc=$?
  check "an output of $size point(s) in a few seconds" "[ $rc -eq 0 ] && [ \$(wc -l < '$dir/small.xyz') -eq $size ]"
done

# ... and under a memory limit: done, or refused with a message, never aborted by std::bad_alloc
err=$( (ulimit -v 300000; "$tool" --no-merge "$dir/in.xyz" -o "$dir/small_lim.xyz" --threads 1 --output-size 10 --quiet) 2>&1 ); rc=$?
check "an output of 10 points under ulimit -v 300000 (exit $rc)" "[ $rc -eq 0 ] || { [ $rc -eq 1 ] && echo \"\$err\" | grep -q 'memory'; }"

cut -d' ' -f1-3 "$dir/in.xyz" > "$dir/nonormals.xyz"
out=$("$tool" --no-merge "$dir/nonormals.xyz" -o "$dir/nn.xyz" 2>&1); rc=$?
check "estimates normals when the file has none, and says so" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'estimated normals'"

# normals with random signs (as a scanner or PCA gives them): oriented by MST, with a warning
awk 'BEGIN { srand(3) } { if (rand() < 0.5) { $4 = -$4; $5 = -$5; $6 = -$6 } print }' "$dir/in.xyz" > "$dir/unoriented.xyz"
out=$("$tool" --no-merge "$dir/unoriented.xyz" -o "$dir/uo.xyz" 2>&1); rc=$?
check "orients normals with random signs, and says so" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'not consistently oriented' && [ -s '$dir/uo.xyz' ]"
out=$("$tool" --no-merge "$dir/in.xyz" -o "$dir/o2.xyz" 2>&1)
check "no orientation warning on oriented normals" "! echo \"\$out\" | grep -q 'not consistently oriented'"

# the fraction of a torus's (R = 0.6, about the z axis; a copy moved by 1000 in x) output normals that
# point outwards, per copy: "outward_fraction FILE COPY" (COPY 0 or 1)
outward_fraction() {
  awk -v copy="$2" '{ x = $1; c = (x > 500); if (c) x -= 1000; if (c != copy) next;
    r = sqrt(x * x + $2 * $2); d = (x - 0.6 * x / r) * $4 + ($2 - 0.6 * $2 / r) * $5 + $3 * $6;
    n++; if (d > 0) o++ } END { printf "%.4f", (n ? o / n : 0) }' "$1"
}
# one stray point above a scan without normals: dropped, and the rest oriented (the orientation starts
# from the highest point, and from the stray none was oriented)
{ cat "$dir/nonormals.xyz"; echo "0.01 0.01 3.1"; } > "$dir/stray.xyz"
out=$("$tool" --no-merge "$dir/stray.xyz" -o "$dir/stray_out.xyz" 2>&1); rc=$?
f=$(outward_fraction "$dir/stray_out.xyz" 0)
check "a stray point is dropped, and the normals point outwards ($f)" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'dropped 1 isolated point' && ! echo \"\$out\" | grep -q 'could not be oriented' && awk 'BEGIN { exit !($f > 0.99) }'"
out=$("$tool" --no-merge "$dir/stray.xyz" -o "$dir/stray_out2.xyz" --remove-outliers 2>&1); rc=$?
check "--remove-outliers removes the stray before the normals are estimated" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q '^removed 1 outliers' && cmp -s '$dir/stray_out.xyz' '$dir/stray_out2.xyz'"
out=$("$tool" --no-merge "$dir/in.xyz" -o "$dir/clean_out.xyz" --remove-outliers 2>&1); rc=$?
check "--remove-outliers removes nothing from a clean scan" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q '^removed 0 outliers'"
# two separate objects: each part's normals are estimated and oriented on their own
{ cat "$dir/nonormals.xyz"; awk '{ print $1 + 1000, $2, $3 }' "$dir/nonormals.xyz"; } > "$dir/two.xyz"
out=$("$tool" --no-merge "$dir/two.xyz" -o "$dir/two_out.xyz" 2>&1); rc=$?
f0=$(outward_fraction "$dir/two_out.xyz" 0); f1=$(outward_fraction "$dir/two_out.xyz" 1)
check "two objects without normals: both oriented outwards ($f0, $f1)" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q '2 separate parts' && awk 'BEGIN { exit !($f0 > 0.99 && $f1 > 0.99) }'"
{ cat "$dir/unoriented.xyz"; awk '{ $1 += 1000; print }' "$dir/unoriented.xyz"; } > "$dir/two_unoriented.xyz"
out=$("$tool" --no-merge "$dir/two_unoriented.xyz" -o "$dir/two_uo.xyz" 2>&1); rc=$?
f0=$(outward_fraction "$dir/two_uo.xyz" 0); f1=$(outward_fraction "$dir/two_uo.xyz" 1)
check "two objects with random-sign normals: both oriented outwards ($f0, $f1)" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'not consistently oriented' && awk 'BEGIN { exit !($f0 > 0.99 && $f1 > 0.99) }'"

{ echo "garbage line"; head -n 1500 "$dir/in.xyz"; echo "1 2"; echo "nan nan nan 0 0 1"; tail -n +1501 "$dir/in.xyz"; } > "$dir/garbage.xyz"
out=$("$tool" --no-merge "$dir/garbage.xyz" -o "$dir/g.xyz" 2>&1); rc=$?
check "skips garbage lines with a warning and drops non-finite points" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'skipped 2 unreadable lines' && echo \"\$out\" | grep -q 'ignored 1 points'"

# columns 4 to 6 holding colours are not normals: ignored, the normals estimated, and said
awk 'BEGIN { srand(5) } { print $1, $2, $3, int(rand() * 256), int(rand() * 256), int(rand() * 256) }' "$dir/in.xyz" > "$dir/colours.xyz"
out=$("$tool" --no-merge "$dir/colours.xyz" -o "$dir/colours_out.xyz" 2>&1); rc=$?
check "colour columns are not read as normals" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'colours, not normals' && echo \"\$out\" | grep -q 'estimated normals'"
# an .off with normals (NOFF), its counts on the keyword's line: read with them
{ echo "NOFF $n_in 0 0"; cat "$dir/in.xyz"; } > "$dir/in.off"
out=$("$tool" --no-merge "$dir/in.off" -o "$dir/off_out.xyz" 2>&1); rc=$?
check "reads a NOFF file with its normals" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'with normals'"
printf '1 2 3 4\n5 6 7 8\n' > "$dir/four.xyz"
err=$("$tool" "$dir/four.xyz" -o "$dir/e0.xyz" 2>&1)
check "a file of unreadable lines says why ($err)" "echo \"\$err\" | grep -q 'its 2 data lines are unreadable (the first, line 1: 4 numbers'"

# a replaced output keeps its permissions; past the file-size limit, a clean error and no file left
cp "$dir/in.xyz" "$dir/kept_mode.xyz"; chmod 600 "$dir/kept_mode.xyz"
"$tool" --no-merge "$dir/in.xyz" -o "$dir/kept_mode.xyz" --quiet --output-size 100
check "a replaced output keeps its permissions ($(stat -c %a "$dir/kept_mode.xyz"))" "[ \$(stat -c %a '$dir/kept_mode.xyz') = 600 ] && [ \$(wc -l < '$dir/kept_mode.xyz') -eq 100 ]"
err=$( (ulimit -f 20; "$tool" --no-merge "$dir/in.xyz" -o "$dir/fsize.xyz" --quiet) 2>&1 ); rc=$?
check "past the file-size limit: exit 1, one line, nothing left ($err)" "[ $rc -eq 1 ] && [ \$(echo \"\$err\" | wc -l) -eq 1 ] && [ ! -e '$dir/fsize.xyz' ] && [ -z \"\$(ls -a '$dir' | grep 'fsize.*tmp')\" ]"
out=$("$tool" --no-merge "$dir/in.xyz" -o "$dir/few.xyz" --max-similar 0 2>&1)
check "fewer output points than input points is warned with both counts" "echo \"\$out\" | grep -q 'warning: the output holds fewer points ([0-9]*) than the input ($n_in)'"

expect_error() { # description, expected exit code, args...
  local d=$1 code=$2; shift 2
  local err; err=$("$tool" "$@" 2>&1 >/dev/null); local rc=$?
  check "$d (exit $rc)" "[ $rc -eq $code ] && [ \$(echo \"\$err\" | wc -l) -eq 1 ] && echo \"\$err\" | grep -q '^super_resolve: '"
}
v=$("$tool" --version); rc=$?
check "--version prints the version ($v)" "[ $rc -eq 0 ] && echo \"\$v\" | grep -Eq '^super_resolve \(Point_set_super_resolution\) [0-9]+\.[0-9]+\.[0-9]+$'"
out=$("$tool" "$dir/in.xyz" --explain --lr-bins 5 2>&1); rc=$?
check "--explain gives each parameter's reason and writes nothing" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q '^patch_radius: for the merge, 6 average spacings' && echo \"\$out\" | grep -q '^number_of_low_resolution_bins: given' && echo \"\$out\" | grep -q '^similarity_radius: the median' && echo \"\$out\" | grep -q '^number_of_super_resolution_bins: sqrt(K)' && echo \"\$out\" | grep -q '^chosen: patch_radius' && ! echo \"\$out\" | grep -q '^wrote'"
expect_error "--explain with a baseline method" 2 "$dir/in.xyz" --explain --method apss
out=$("$tool" --no-merge "$dir/in.xyz" --output="$dir/eq.xyz" --output-size=100 --threads=0 2>&1); rc=$?
check "--option=value, and --threads 0 for all cores" "[ $rc -eq 0 ] && [ \$(wc -l < '$dir/eq.xyz') -eq 100 ] && echo \"\$out\" | grep -q \"$(nproc) threads\""
expect_error "a value given to a flag" 2 "$dir/in.xyz" -o "$dir/e3b.xyz" --quiet=1
expect_error "missing input file" 1 "$dir/missing.xyz" -o "$dir/e1.xyz"
expect_error "directory as input" 1 "$dir" -o "$dir/e2.xyz"
expect_error "unknown option" 2 "$dir/in.xyz" -o "$dir/e3.xyz" --bogus
expect_error "bad option value" 2 "$dir/in.xyz" -o "$dir/e4.xyz" --lr-bins zero
expect_error "zero bins" 2 "$dir/in.xyz" -o "$dir/e4b.xyz" --sr-bins 0
expect_error "a patch radius of 0" 2 "$dir/in.xyz" -o "$dir/e4c.xyz" --patch-radius 0
expect_error "a patch radius larger than the object" 1 "$dir/in.xyz" -o "$dir/e4d.xyz" --patch-radius 50
expect_error "unknown output format" 2 "$dir/in.xyz" -o "$dir/e5.obj"
expect_error "no output" 2 "$dir/in.xyz"
expect_error "unwritable output" 1 "$dir/in.xyz" -o "/nonexistent-dir/e6.xyz"
# the output is checked before the input is read (a run must not fail on it after minutes)
err=$("$tool" "$dir/in.xyz" -o "/nonexistent-dir/e6.xyz" 2>&1)
check "an unwritable output is refused before the input is read" "! echo \"\$err\" | grep -q '^read '"
mkdir -p "$dir/outdir.xyz"
expect_error "a directory as output" 1 "$dir/in.xyz" -o "$dir/outdir.xyz"
long=$(printf 'l%.0s' $(seq 1 246)).xyz
"$tool" --no-merge "$dir/in.xyz" -o "$dir/$long" --quiet --output-size 100; rc=$?
check "a 250-character output file name" "[ $rc -eq 0 ] && [ -s '$dir/$long' ] && [ -z \"\$(ls -a '$dir' | grep '\.tmp')\" ]"
printf '0 0 0 0 0 1\n1 0 0 0 0 1\n' > "$dir/two.xyz"
expect_error "too few points" 1 "$dir/two.xyz" -o "$dir/e7.xyz"
: > "$dir/empty.xyz"
expect_error "empty file" 1 "$dir/empty.xyz" -o "$dir/e8.xyz"
# a .ply with extra properties (intensity, colour) and a face element: read, extras ignored
{
  echo "ply"; echo "format ascii 1.0"; echo "element vertex $n_in"
  echo "property float x"; echo "property float y"; echo "property float z"
  echo "property float intensity"
  echo "property float nx"; echo "property float ny"; echo "property float nz"
  echo "property uchar red"; echo "property uchar green"; echo "property uchar blue"
  echo "element face 0"; echo "property list uchar int vertex_indices"; echo "end_header"
  awk '{ print $1, $2, $3, 0.5, $4, $5, $6, 10, 20, 30 }' "$dir/in.xyz"
} > "$dir/extra.ply"
out=$("$tool" --no-merge "$dir/extra.ply" -o "$dir/extra_out.xyz" 2>&1); rc=$?
check "reads a .ply with extra properties, with its normals" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'with normals'"

head -c 200 "$dir/out.ply" > "$dir/truncated.ply"
expect_error "truncated ply" 1 "$dir/truncated.ply" -o "$dir/e9.xyz"
cp "$dir/in.xyz" "$dir/same.xyz"
expect_error "input and output the same file" 2 "$dir/same.xyz" -o "$dir/same.xyz"
check "input left unchanged" "cmp -s '$dir/in.xyz' '$dir/same.xyz'"
check "no partial or temporary output left" "[ -z \"\$(ls -A '$dir' | grep -E '^e[0-9]|\\.tmp')\" ]"

# any triangle mesh as ground truth, with the repeated texture, then super-resolved
{
  echo "OFF"; echo "8 6 0"
  for z in -1 1; do for y in -1 1; do for x in -1 1; do echo "$x $y $z"; done; done; done
  echo "4 0 2 3 1"; echo "4 4 5 7 6"; echo "4 0 1 5 4"; echo "4 2 6 7 3"; echo "4 0 4 6 2"; echo "4 1 3 7 5"
} > "$dir/cube.off"
out=$("$gen" "mesh:$dir/cube.off" "$dir/cube.xyz" --points 3000 --period 0.15 --amplitude 0.01 2>&1); rc=$?
check "generates a textured scan of a mesh ($out)" "[ $rc -eq 0 ] && [ \$(wc -l < '$dir/cube.xyz') -gt 2800 ]"
"$tool" --no-merge "$dir/cube.xyz" -o "$dir/cube_out.xyz" --quiet; rc=$?
check "super-resolves it" "[ $rc -eq 0 ] && [ \$(wc -l < '$dir/cube_out.xyz') -gt 4000 ]"

# 5% far outliers: removed by --remove-outliers, and the output stays on the surface
"$gen" knurled-torus "$dir/outl.xyz" --points 3000 --period 0.05 --amplitude 0.004 --outliers 0.05 > /dev/null
out=$("$tool" --no-merge "$dir/outl.xyz" -o "$dir/outl_out.xyz" --remove-outliers 2>&1); rc=$?
removed=$(echo "$out" | sed -n 's/^removed \([0-9]*\) outliers.*/\1/p')
check "removes outliers ($removed of 148)" "[ $rc -eq 0 ] && [ -n '$removed' ] && [ '$removed' -ge 120 ] && [ '$removed' -le 160 ]"

# a memory limit: refused with a message or done, never killed
"$gen" knurled-torus "$dir/large.xyz" --points 150000 --keep 1 --period 0.01 --amplitude 0.001 > /dev/null
err=$( (ulimit -v 600000; "$tool" "$dir/large.xyz" -o "$dir/large_out.xyz" --quiet) 2>&1 ); rc=$?
check "under ulimit -v: refusal with a message or success (exit $rc: $err)" "[ $rc -eq 0 ] || { [ $rc -eq 1 ] && echo \"\$err\" | grep -q 'memory'; }"
check "no partial output under the memory limit" "[ $rc -eq 0 ] || [ ! -e '$dir/large_out.xyz' ]"

# random options: always an exit code of the tool's own, never a signal
head -n 400 "$dir/in.xyz" > "$dir/small.xyz"
opts=(--patch-radius --similarity-radius --lr-bins --sr-bins --max-similar --output-size --threads --method -o)
vals=(0 -1 1 2 3 0.01 1e9 nan inf abc 64 300 qsr apss rimls ear local-fit "" "$dir/fz.xyz" "$dir/fz.ply")
bad=0
RANDOM=7
for k in $(seq 1 60); do
  args=("$dir/small.xyz" -o "$dir/fz.xyz")
  for j in 1 2 3; do args+=("${opts[RANDOM % ${#opts[@]}]}" "${vals[RANDOM % ${#vals[@]}]}"); done
  timeout 60 "$tool" "${args[@]}" --quiet > /dev/null 2>&1; rc=$?
  if [ $rc -ge 124 ]; then bad=$((bad + 1)); echo "  exit $rc for: ${args[*]}"; fi
done
check "60 random option sets end with the tool's own exit codes" "[ $bad -eq 0 ]"

# multi-scan: other scans (their own sampling, pose, and here no normals) lend their patches to the first file's
"$gen" bumpy-sphere "$dir/scan0.xyz" --points 1500 > /dev/null
"$gen" bumpy-sphere "$dir/scan1.xyz" --points 1800 --seed 9 > /dev/null
awk '{ print $3 + 5, $1, $2 - 3 }' "$dir/scan1.xyz" > "$dir/scan1_moved.xyz" # turned, moved, without normals
out=$("$tool" "$dir/scan0.xyz" "$dir/scan1_moved.xyz" -o "$dir/multi.xyz" 2>&1); rc=$?
check "multi-scan: the first file super-resolved with the other's similar patches, counted by file" "[ $rc -eq 0 ] && [ -s '$dir/multi.xyz' ] && echo \"\$out\" | grep -q 'scan1_moved.xyz [1-9][0-9]* (of'"
# a scan 100 times larger: no patch of the target's radius fits it, so it lends nothing (a warning, not an error)
"$gen" smooth-torus "$dir/torus.xyz" --points 1500 > /dev/null
awk '{ print 100 * $1, 100 * $2, 100 * $3, $4, $5, $6 }' "$dir/torus.xyz" > "$dir/torus_large.xyz"
out=$("$tool" "$dir/scan0.xyz" "$dir/torus_large.xyz" -o "$dir/multi_none.xyz" 2>&1); rc=$?
check "multi-scan: a scan that lends no similar patch is a warning naming it" "[ $rc -eq 0 ] && [ -s '$dir/multi_none.xyz' ] && echo \"\$out\" | grep -q 'warning: .*torus_large.xyz lent no similar patch'"
: > "$dir/empty.xyz"
err=$("$tool" "$dir/scan0.xyz" "$dir/empty.xyz" -o "$dir/multi_bad.xyz" 2>&1); rc=$?
check "multi-scan: an empty other scan is an error naming it, and no output" "[ $rc -eq 1 ] && echo \"\$err\" | grep -q 'empty.xyz' && [ ! -e '$dir/multi_bad.xyz' ]"
head -5 "$dir/scan1.xyz" > "$dir/five.xyz"
err=$("$tool" "$dir/scan0.xyz" "$dir/five.xyz" -o "$dir/multi_bad.xyz" 2>&1); rc=$?
check "multi-scan: a scan of 5 points is an error naming it" "[ $rc -eq 1 ] && echo \"\$err\" | grep -q 'five.xyz' && [ ! -e '$dir/multi_bad.xyz' ]"
out=$("$tool" --no-merge "$dir/scan0.xyz" "$dir/scan1.xyz" -o "$dir/multi_nomerge.xyz" 2>&1); rc=$?
check "multi-scan without the merge: done, with a warning that the other scans were not used" "[ $rc -eq 0 ] && echo \"\$out\" | grep -q 'warning: the merge did not run'"
"$tool" --method apss "$dir/scan0.xyz" "$dir/scan1.xyz" -o "$dir/multi_apss.xyz" > /dev/null 2>&1; rc=$?
check "multi-scan with a baseline method: a usage error" "[ $rc -eq 2 ]"

# SIGINT: a clean stop, no output file
"$gen" knurled-torus "$dir/big.xyz" --points 40000 --period 0.02 --amplitude 0.002 > /dev/null
"$tool" "$dir/big.xyz" -o "$dir/int.xyz" --quiet & pid=$!
sleep 2; kill -INT $pid; wait $pid; rc=$?
check "stops on SIGINT without output (exit $rc)" "[ $rc -eq 130 ] && [ ! -e '$dir/int.xyz' ] && [ -z \"\$(ls -A '$dir' | grep tmp)\" ]"

echo "$failures failed"
[ $failures -eq 0 ]
