#!/usr/bin/env bash
# The README's Quick start. On a fresh Debian 12 machine, as root, from the repository:
#   bash scripts/quickstart.sh demo   # install dependencies, build, run `chronoscan demo`
#   bash scripts/quickstart.sh test   # install dependencies, build, run every test suite
# `test` exits non-zero on any failure. CI (.ci/run) calls `test`.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}

case "${1:-}" in
  demo)
    bash scripts/install-deps.sh
    bash data/fetch.sh                   # real scanned geometry, from Debian's archive
    cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
    cmake --build build -j"$JOBS" --target chronoscan-demo-programs  # + the OpenCV peers
    build/bin/chronoscan demo
    ;;
  test)
    bash scripts/install-deps.sh
    exec bash scripts/run-tests.sh
    ;;
  *)
    echo "usage: $0 demo|test" >&2
    exit 2
    ;;
esac
