#!/usr/bin/env bash
# Installs every Debian package Kerf needs to build, test and run.
# Idempotent: packages already present are skipped; `apt-get update` runs at
# most once, and only when something must be installed.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config git clang-format ccache
  # engine
  libeigen3-dev libopencv-dev libopencv-contrib-dev libceres-dev libcgal-dev
  libapriltag-dev libv4l-dev
  # service, store and formats
  cyclonedds-dev cyclonedds-tools libprotobuf-dev protobuf-compiler
  libsqlite3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libsystemd-dev
  libcairo2-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev poppler-utils
  # interoperability tests (a second DDS implementation)
  libfastrtps-dev libfastcdr-dev fastddsgen
  # fuzzing (libFuzzer with Debian's clang) and bounded CPU hogs for load tests
  clang libclang-rt-14-dev stress-ng
  # web view: embedded HTTP/WebSocket server, three.js served by kerfd, and a
  # real headless browser for its tests (civetweb loads OpenSSL as libssl.so:
  # libssl-dev provides that name; python3-pil compares the screenshots)
  libcivetweb-dev libssl-dev libwebsocketpp-dev libasio-dev libjs-three chromium chromium-driver python3-selenium
  python3-websocket python3-pil
  # recording: compression of the bags' images and chunks
  libzstd-dev liblz4-dev
  # Python client (Debian's interpreter, /usr/bin/python3) and its tests
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
  python3-yaml
  # C# binding of the C ABI (Mono), packaging (CPack .deb) and man pages
  mono-mcs mono-runtime dpkg-dev fakeroot help2man
  # CPack's dpkg-shlibdeps step needs `file`; the .deb test verifies the unit
  # with systemd-analyze
  file systemd
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
