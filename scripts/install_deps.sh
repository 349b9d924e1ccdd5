#!/usr/bin/env bash
# Installs the Debian 12 packages discern needs to build, test and run, skipping those already present.
# Used by README's two commands and by CI. Runs apt-get as root, or through sudo.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config clang-format
  # the design card: gRPC, Protobuf, Eigen, OpenCV (with contrib: ximgproc for the segmentation benchmark),
  # PCL, Abseil
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler libeigen3-dev libopencv-dev
  libopencv-contrib-dev libpcl-dev libabsl-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # model store, JSON, client CLI, metrics endpoint, config
  libsqlite3-dev nlohmann-json3-dev libcli11-dev libcpp-httplib-dev libyaml-cpp-dev
  # the PostgreSQL model store (libpq) and the real PostgreSQL 15 server its tests start (initdb, pg_ctl)
  libpq-dev postgresql
  # OpenCV XML and PCL grabber XML intrinsics files
  libtinyxml2-dev
  # JPEG decoding that refuses corrupt or cut data (core/io)
  libjpeg-dev
  # the foreign client of the gRPC tests (Python grpcio with stubs generated from proto/)
  python3 python3-grpcio python3-grpc-tools
  # the offline check of the Kubernetes manifests (tests/deploy/k8s_check.py)
  python3-yaml
  # libFuzzer targets and sanitizer builds (scripts/fuzz.sh, scripts/sanitize.sh)
  clang libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install_deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
