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
  # robot recordings: MCAP chunk compression and CRCs, ROS 1 bz2 chunks (core/io/recording.cc, mcap_writer.cc)
  libzstd-dev liblz4-dev zlib1g-dev libbz2-dev
  # the ROS 1 reference writer of the bag tests (tests/python/write_ros1_bags.py)
  python3-rosbag python3-sensor-msgs python3-tf2-msgs
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# Node.js and npm run the independent writers and readers of recordings in the tests (tests/node; absent where
# only this script is copied, as in deploy/Containerfile.build-base, which then needs neither). A node that is
# already installed (with its npm) is used as it is: Debian's npm package conflicts with other node builds.
node_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/node"
if [ -f "$node_dir/package.json" ] && { ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; }; then
  missing+=(nodejs npm)
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
else
  echo "install_deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The npm packages of tests/node, exactly as its package-lock.json pins them, into tests/node/node_modules
# (nothing global). Reinstalled only when the lock file is newer than the installed tree.
if [ -f "$node_dir/package.json" ] && { [ ! -f "$node_dir/node_modules/.package-lock.json" ] ||
   [ "$node_dir/package-lock.json" -nt "$node_dir/node_modules/.package-lock.json" ]; }; then
  echo "install_deps: npm ci in tests/node"
  (cd "$node_dir" && npm ci --no-audit --no-fund --loglevel=error)
fi
