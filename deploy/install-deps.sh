#!/usr/bin/env bash
# Installs every Debian 12 package that the build, the tests, the benchmarks and the tools need.
# Idempotent and non-interactive: packages already present are left alone.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto libabsl-dev
  libeigen3-dev libpcl-dev libqhull-dev libdeflate-dev libopencv-dev libopencv-contrib-dev
  libassimp-dev libnanoflann-dev libsqlite3-dev sqlite3 libssl-dev openssl nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libbullet-dev clang-format clang-tidy
  prometheus-cpp-dev libtoml11-dev libcpp-httplib-dev nginx-light yamllint
  python3-grpcio python3-protobuf python3-numpy python3-opencv
)
# The browser for the console's tests and a ROS 1 graph (rosmaster, rospy, sensor_msgs) for the
# ROS node's; a build that runs no tests (the container's) passes --no-browser.
[ "${1:-}" = "--no-browser" ] ||
  PACKAGES+=(chromium fonts-dejavu-core python3-rospy python3-rosmaster python3-sensor-msgs
             python3-std-msgs)
# The console's three.js and the browser tests' puppeteer-core come from npm: Debian's node and
# npm where the machine has none of its own.
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
  PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
