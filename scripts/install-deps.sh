#!/usr/bin/env bash
# Installs everything chronoscan needs to build, test and run its demo on Debian 12
# (bookworm), from Debian's archive only. Idempotent; run as root (or with sudo).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libgtest-dev libgmock-dev libbenchmark-dev     # tests and benchmarks
  libcli11-dev nlohmann-json3-dev libfmt-dev     # the CLI
  libssl-dev iproute2                            # HMAC-SHA256 (libcrypto), network namespaces
  libeigen3-dev libnanoflann-dev libpng-dev      # point clouds: linear algebra, kd-tree, PNG
  libjpeg-dev                                    # dense range: JPEG camera images
  libsuitesparse-dev                             # dense range: CHOLMOD sparse Cholesky
  libopencv-contrib-dev                          # dense range: the OpenCV ximgproc peers
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev  # dense range: Delaunay, natural neighbours
  libopencv-dev libceres-dev                     # laser-camera calibration: chessboards (OpenCV), Levenberg-Marquardt (Ceres)
  libopen3d-dev                                  # moving platform: the ICP peers (chronoscan-icp-peers)
  libmrpt-obs-dev                                # moving platform: reading MRPT's real SICK rawlogs (data/)
  clang libclang-rt-14-dev clang-format         # libFuzzer, sanitizers, format check
  python3                                        # the code-shape and documentation checks
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# chrony is a peer in the interoperability tests, never a service here: keep its
# maintainer scripts from starting chronyd (which would try to steer this machine's
# clock). The tests run their own chronyd with -x, which never touches the clock.
if ! dpkg-query -W -f='${Status}' chrony 2>/dev/null | grep -q "install ok installed"; then
  echo "install-deps: installing chrony (service start suppressed)"
  policy=/usr/sbin/policy-rc.d
  created=0
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$policy" > /dev/null
    $SUDO chmod +x "$policy"
    created=1
  fi
  $SUDO apt-get update -qq || true
  $SUDO apt-get install -y -qq --no-install-recommends chrony
  if [ "$created" = 1 ]; then $SUDO rm -f "$policy"; fi
fi
