#!/usr/bin/env bash
# flarerig entry point: installs what is missing, builds, and runs the demo, the tests or the benchmarks.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"

packages=(build-essential cmake ninja-build pkg-config
  libgphoto2-dev libusb-1.0-0-dev libopencv-dev libserialport-dev libsqlite3-dev sqlite3
  libraw-dev libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev libssl-dev libsystemd-dev
  libgtest-dev libgmock-dev libbenchmark-dev gphoto2 jq faketime
  libmicrohttpd-dev libcpp-httplib-dev chromium nodejs python3
  libpng-dev libtiff-dev libjpeg-dev libicu-dev
  libpq-dev postgresql-15 clang-format
  colmap)
# Only `./run.sh fuzz` needs these (clang 14 cannot compile libstdc++ 12's <expected>).
fuzz_packages=(clang-16 libclang-rt-16-dev)
# Only `./run.sh test-cluster` needs these.
cluster_packages=(slurm-wlm munge)

install_missing() {
  local missing=()
  for p in "${packages[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  # npm: Debian's package, unless the machine's Node.js (e.g. NodeSource's) brings its own and conflicts with it.
  command -v npm >/dev/null 2>&1 || missing+=(npm)
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "== installing: ${missing[*]}"
  local sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
}

# What the demo runs (scripts/demo.sh calls nothing else from build/bin): a first `./run.sh demo` builds
# these two and their libraries, not the unit tests, benches and sims that `test` and `bench` build.
demo_targets=(flarerig flarerigd)

# build [TARGET...]: every target when none is named.
build() {
  install_missing
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-RelWithDebInfo}" ${CMAKE_ARGS:-} >/dev/null
  if [ $# -eq 0 ]; then cmake --build build -j"$(nproc)"; else cmake --build build -j"$(nproc)" --target "$@"; fi
}

# The unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer (own build dir); the integration
# scripts run in the normal build only. `./run.sh test` leaves out the repetitions below: each runs code
# that lighter tests also run under the sanitizers (the engine's steps, the PSF fit, the synth compose, the
# fusion), only many more times or on bigger frames, and together they were most of the sanitized stage's
# time (the crash matrices fork a session per crash point; the PSF fits render dozens of HDR brackets).
# `./run.sh test-sanitized-all` runs every unit test under the sanitizers, these included.
sanitized_repetitions='EveryCrashPoint|PsfField\.TheFitFindsDAt|PsfField\.TheSimCamerasFootprint|Synth\.RunsAreDeterministic|Synth\.MergeJoins'
sanitized_repetitions+='|SynthCatalog\.AllTenVariants|FusionSim\.(TrimmedMean|NightFrames|ANoisyView|SaturatedSources|PixelsMaskedInEveryView|KeepingTheReference)'
# The engine's and the dataset tools' tests a second time on PostgreSQL: the PostgreSQL layer they run
# through (libpq, the dialect, transactions) stays under the sanitizers in CatalogTest / PostgresCatalogTest.
sanitized_repetitions+='|Engines/(EngineTest|DatasetTest)\.[A-Za-z]+/Postgres'
# The static check's night sweep and its hundred still shots repeat the fit that StaticNight's other tests
# and the hard cases run under the sanitizers too, on 18 pairs and 100 frames.
sanitized_repetitions+='|StaticNight\.(SigmaCoversTheErrorAcrossTheLightSweepOnIndependentFrames|AStillSimCameraIsNeverPromptedInAHundredFlareShots)'
sanitized_tests() {
  local exclude='_integration$|PtpIp|GPhoto2Camera|AcceptBacksOffWhenTheFdLimitIsExhausted'
  if [ "${1:-}" = --all ]; then shift; else exclude+="|$sanitized_repetitions"; fi
  echo "== unit tests under ASan + UBSan (build-asan/)"
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLARERIG_SANITIZE=ON -DFLARERIG_BENCH=OFF >/dev/null
  cmake --build build-asan -j"$(nproc)" --target flarerig_unit_tests
  local asan=abort_on_error=1 ubsan=print_stacktrace=1:halt_on_error=1
  # Memory errors and leaks everywhere. Leaks inside third-party libraries only are suppressed
  # (tests/sanitizers/lsan.supp says which and why); the tests that load libgphoto2's camera and port modules
  # run apart with the slow unwinder, which sees through the modules libgphoto2 dlcloses to its own frames.
  # The fd-exhaustion test runs in the normal build only: with the fd table full on purpose, UBSan's vptr
  # check cannot read memory through its pipe and reports a false "invalid vptr".
  local lsan="suppressions=$here/tests/sanitizers/lsan.supp"
  (cd build-asan && ASAN_OPTIONS=$asan:detect_leaks=1 LSAN_OPTIONS=$lsan UBSAN_OPTIONS=$ubsan \
     ctest --output-on-failure -j"$(nproc)" -E "$exclude" "$@")
  (cd build-asan && ASAN_OPTIONS=$asan:detect_leaks=1:fast_unwind_on_malloc=0 LSAN_OPTIONS=$lsan UBSAN_OPTIONS=$ubsan \
     ctest --output-on-failure -j"$(nproc)" -R 'PtpIp|GPhoto2Camera' "$@")
}

# libFuzzer targets (fuzz/) in their own build dir with clang: each runs for --seconds S (default 60) on
# its corpus (build-fuzz/corpus/T) seeded with tests/fuzz-regressions/T; a crash's input lands in
# build-fuzz/crashes/ (copy it into tests/fuzz-regressions/T/ with the fix: the unit test replays it).
# clang 16: clang 14 cannot compile libstdc++ 12's <expected>, which every flarerig Result<T> is (fuzz/CMakeLists.txt).
fuzz() {
  local seconds=60
  while [ $# -gt 0 ]; do
    case "$1" in
      --seconds) seconds="$2"; shift 2 ;;
      *) echo "run.sh fuzz: unknown option '$1' (usage: ./run.sh fuzz [--seconds S])" >&2; exit 2 ;;
    esac
  done
  install_missing "${fuzz_packages[@]}"
  cmake -S fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-16 -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build build-fuzz -j"$(nproc)"
  mkdir -p build-fuzz/crashes
  local failed=0
  for t in csv plan utf8 image_header request_line grbl_reply psfp_reply ptpip; do
    mkdir -p "build-fuzz/corpus/$t" "tests/fuzz-regressions/$t"
    echo "== fuzz $t for ${seconds} s"
    if ! build-fuzz/${t}_fuzz -max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="build-fuzz/crashes/$t-" \
         "build-fuzz/corpus/$t" "tests/fuzz-regressions/$t" > "build-fuzz/$t.log" 2>&1; then
      failed=1; echo "FINDING in $t: see build-fuzz/$t.log and build-fuzz/crashes/"
    fi
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb|^Done" "build-fuzz/$t.log" | sed "s/^/  $t: /"
  done
  return $failed
}

usage() {
  cat <<TXT
usage: ./run.sh demo|test|bench|build|format|fuzz [--seconds S]|test-sanitized-all|test-cluster
  demo   build flarerig and flarerigd (only what the demo runs), then run a scripted capture on the simulated rig into a temporary dataset root
  test   check the C++ style (.clang-format), build, then run every unit and integration test (ctest), then the unit tests under ASan + UBSan
         (less the long repetitions: see test-sanitized-all)
  bench  build, then print the speed-against-error tables (see bench/RESULTS.md)
  format apply the C++ style (.clang-format) to every tracked C++ file
  build  install missing Debian packages and build everything into build/bin/
  fuzz   build the libFuzzer targets (fuzz/, clang, build-fuzz/) and run each for S seconds (default 60)
  test-sanitized-all  every unit test under ASan + UBSan (build-asan/), the long repetitions that test leaves
         out included: the crash matrices (every kind), every PSF fit, the synth determinism runs, every fusion case
  test-cluster  build, start a single-node Slurm (slurm-wlm, munge) here and run flarerig synth as an
         sbatch array; the merged shards must equal one unsharded run byte for byte (opt-in: not in test)
TXT
}

cmd="${1:-}"; shift || true
case "$cmd" in
  build) build ;;
  demo)  build "${demo_targets[@]}"; exec scripts/demo.sh "$@" ;;
  test)  install_missing; scripts/check_format.sh; build; (cd build && ctest --output-on-failure -j"$(nproc)" "$@"); sanitized_tests ;;
  format) install_missing; exec scripts/check_format.sh --fix ;;
  bench) build; exec scripts/bench.sh "$@" ;;
  fuzz)  fuzz "$@" ;;
  test-sanitized-all) install_missing; sanitized_tests --all "$@" ;;
  test-cluster) install_missing "${cluster_packages[@]}"; build; exec scripts/test_cluster.sh "$here/build/bin" ;;
  *) usage; [ -z "$cmd" ] && exit 0 || exit 2 ;;
esac
