#!/usr/bin/env bash
# Builds the package and runs the test suite (less its longest comparisons) against the newest CGAL
# that Debian carries (its unstable suite: CGAL 6.2 when this was written) as well as Debian 12's
# CGAL 5.5, so that users of CGAL 6 get a package that compiles, and the CGAL >= 6.1 branch
# (CGAL::poisson_eliminate) is tested.
#
# Nothing is installed on the system: Debian unstable's libcgal-dev (header-only) is downloaded with
# apt into build-cgal6/, from the mirror this machine's apt already uses, and unpacked there; Boost,
# Eigen, GMP and MPFR stay Debian 12's. If the package cannot be downloaded, this says so and stops
# without failing (the check needs the outside world); a build or test failure fails.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_missing.sh g++ make cmake libcgal-dev libeigen3-dev libboost-dev libgmp-dev libmpfr-dev \
  libgtest-dev

dir="$PWD/build-cgal6"
log="$PWD/build-cgal6.log"
mkdir -p "$dir/apt/lists/partial" "$dir/apt/cache/archives/partial"

# the Debian mirror that apt is set up with (deb822 .sources first, then one-line sources.list)
mirror=$(grep -hs '^URIs:' /etc/apt/sources.list.d/*.sources | awk '{print $2}' | grep -v security | head -n 1 || true)
if [ -z "$mirror" ]; then
  mirror=$(grep -hs '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list | sed 's/\[[^]]*\]//' |
    awk '{print $2}' | grep -v security | head -n 1 || true)
fi
if [ -z "$mirror" ]; then
  echo "cgal6: SKIPPED: no Debian mirror found in apt's sources"
  exit 0
fi
keyring=/usr/share/keyrings/debian-archive-keyring.gpg
opt=""
[ -f "$keyring" ] && opt="[signed-by=$keyring] "
echo "deb ${opt}${mirror} sid main" > "$dir/apt/sources.list"
apt_opts=(-o "Dir::Etc::sourcelist=$dir/apt/sources.list" -o "Dir::Etc::sourceparts=-"
  -o "Dir::State::Lists=$dir/apt/lists" -o "Dir::Cache=$dir/apt/cache" -o "Debug::NoLocking=1")
if ! apt-get "${apt_opts[@]}" update > "$log" 2>&1 ||
  ! (cd "$dir" && rm -f libcgal-dev_*.deb && apt-get "${apt_opts[@]}" download libcgal-dev >> "$log" 2>&1); then
  tail -n 5 "$log"
  echo "cgal6: SKIPPED: could not download Debian unstable's libcgal-dev (log in build-cgal6.log)"
  exit 0
fi
rm -rf "$dir/cgal"
dpkg-deb -x "$dir"/libcgal-dev_*.deb "$dir/cgal"
config=$(dirname "$(find "$dir/cgal" -name CGALConfig.cmake | head -n 1)")
version=$(sed -n 's/^#define CGAL_VERSION \(.*\)$/\1/p' "$dir/cgal/usr/include/CGAL/version.h")
echo "cgal6: building against CGAL $version from Debian unstable (log in build-cgal6.log)"

# -O1, not Release's -O3: this build checks that the package compiles and behaves under CGAL 6, and -O3
# spends about 500 of this script's 717 s compiling (the tests run about 1.5x slower at -O1)
cmake -S . -B "$dir/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DCGAL_DIR="$config" \
  -DPSR_BUILD_BENCHMARK=OFF >> "$log" 2>&1 ||
  { tail -n 50 "$log"; exit 1; }
grep -q "$dir/cgal/usr/include" "$dir/build/CMakeFiles/psr_tool.dir/flags.make" ||
  { echo "cgal6: the build does not use the downloaded CGAL headers"; exit 1; }
# the libraries (psr_tool, psr_evaluation), the public header through the stage tests and the example; not the tool, nor
# test_end_to_end (the interface, robustness and end-to-end tests), nor the evaluation harness's tests,
# run by the Debian 12 build only: they drive the same stages through the public header that the example
# compiles here, and building and running them took 500 of this script's 1,064 s in session 29's CI
cmake --build "$dir/build" -j "$(nproc)" --target test_stages super_resolve_example generate_shape \
  >> "$log" 2>&1 || { grep -E "error" "$log" | head -n 30; exit 1; }

# With CGAL >= 6.1 the test of CGAL::poisson_eliminate must run, not be skipped
if [ -f "$dir/cgal/usr/include/CGAL/poisson_eliminate.h" ]; then
  "$dir/build/test/test_stages" --gtest_filter='PoissonResampling.CgalPoissonEliminate*' > "$dir/poisson.log" 2>&1 ||
    { cat "$dir/poisson.log"; exit 1; }
  grep -q "SKIPPED" "$dir/poisson.log" && { cat "$dir/poisson.log"; echo "cgal6: the poisson_eliminate test was skipped"; exit 1; }
  grep "nearest-neighbour" "$dir/poisson.log"
fi
cd "$dir/build"
# the stage tests and the example; the longest stage comparisons (the merge's runs), the end-to-end
# comparisons, the memory measurements and the tool's test run the same code as in the Debian 12 build
# (scripts/test.sh), and leaving them out here keeps CI under the time it is given (test_end_to_end and
# test_evaluation are not built here)
ctest --output-on-failure -j 2 --timeout 600 \
  -E "EndToEnd|DefaultRun|TexturedTorus|PeakMemory|^tool$|_NOT_BUILT|SimilarSamples.Merged|SimilarSamples.SimilarPatchesWeigh"
