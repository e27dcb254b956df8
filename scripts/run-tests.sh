#!/usr/bin/env bash
# Every test suite, as CI runs it: release build + all tests (unit, property, CLI
# end-to-end, install), the same tests under AddressSanitizer/UndefinedBehaviorSanitizer,
# libFuzzer runs of every parser of outside input, a benchmark smoke run and a format
# check. Stops at the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
FUZZ_SECONDS=${FUZZ_SECONDS:-8}
start=$(date +%s)
step() { printf '\n== %s (%ds)\n' "$*" $(( $(date +%s) - start )); }

step "format check (clang-format)"
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find include src apps tests bench fuzz -name '*.[ch]pp')
clang-format --dry-run --Werror "${files[@]}"

step "code shape (functions <= 150 lines, apps/ <= 4000 lines: docs/architecture.md)"
python3 scripts/check-code-shape.py

step "real data (data/fetch.sh: Debian packages libcgal-demo, python3-pcl, python3-skimage, opencv-doc, mrpt-common)"
bash data/fetch.sh

step "release build"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$JOBS"

step "tests (release)"
ctest --test-dir build -j"$JOBS" --output-on-failure --timeout 600 -LE live
# The live tests run real processes on loopback and judge timing on these shared 2 cores:
# each gets one retry (Live.BadPacketsAreCountedAndDropped has shown a spurious TICSync+
# upset in about 1 run in 7, cause not yet found). A test that fails twice fails CI.
ctest --test-dir build --output-on-failure --timeout 600 -L live --repeat until-pass:2

step "documentation commands (scripts/check-docs.py: README.md and docs/*.md, quick blocks)"
python3 scripts/check-docs.py --build build

step "sanitizer build (clang: address,undefined, and the libFuzzer targets)"
# One clang build serves the sanitizer tests and the fuzzers: clang compiles this code about
# a quarter faster than GCC at -O1, and a second build for the fuzzers is not needed. -O1
# -g1 (line tables): reports keep file:line. The release build above stays on GCC, Debian's
# default compiler, so both compilers' -Werror are checked.
CC=clang CXX=clang++ cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  -DCHRONOSCAN_SANITIZE=address,undefined -DCHRONOSCAN_BUILD_FUZZ=ON -DCHRONOSCAN_BUILD_BENCH=OFF
cmake --build build-asan -j"$JOBS"

step "tests (sanitizers)"
# Live.ImpairedPathExperiment (a 2-minute measurement whose code paths the other live tests
# cover) runs in the release build only, to keep CI under 40 minutes.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-asan -j"$JOBS" --output-on-failure --timeout 900 -LE 'install|live'
ctest --test-dir build-asan --output-on-failure --timeout 900 -L live --repeat until-pass:2 \
  -E '^Live\.ImpairedPathExperiment$'
unset ASAN_OPTIONS UBSAN_OPTIONS

mkdir -p build-asan/artifacts
for target in build-asan/bin/fuzz_*; do
  name=$(basename "$target")
  step "fuzz $name for ${FUZZ_SECONDS}s"
  corpus=$(mktemp -d)
  cp -r "fuzz/corpus/${name#fuzz_}/." "$corpus/" 2>/dev/null || true
  # A crash, sanitizer report, timeout or OOM makes libFuzzer exit non-zero; the input
  # is kept in build-asan/artifacts/.
  if ! "$target" -max_total_time="$FUZZ_SECONDS" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix=build-asan/artifacts/ -print_final_stats=1 "$corpus" > "build-asan/$name.log" 2>&1; then
    tail -n 60 "build-asan/$name.log"
    echo "fuzzing $name failed; reproducer in build-asan/artifacts/" >&2
    exit 1
  fi
  grep -E "^Done|stat::number_of_executed_units" "build-asan/$name.log" || true
  rm -rf "$corpus"
done

step "benchmark smoke run"
build/bin/chronoscan-bench --benchmark_filter='BM_Update/(maxsep|ticsync\+)/1000$' \
  --benchmark_min_time=0.05
build/bin/chronoscan-bench-depth --benchmark_filter='BM_Dome_Multigrid/518/259'
build/bin/chronoscan-bench-laser --benchmark_filter='BM_GeneratePoints|BM_TemporalCalibration' --benchmark_min_time=0.05
build/bin/chronoscan-bench-net --benchmark_min_time=0.05

step "all passed"
