#!/usr/bin/env bash
# Installs this build into a temporary prefix, then configures, builds and runs
# tests/client/consumer against it with find_package(Kerf), and kerf-monitor
# (client-sdk/examples/monitor) from the installed package alone.
set -euo pipefail
BUILD=$1
SOURCE=$2
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cmake --install "$BUILD" --prefix "$WORK/prefix" >"$WORK/install.log" 2>&1 || { cat "$WORK/install.log"; exit 1; }
cmake -S "$SOURCE/tests/client/consumer" -B "$WORK/build" -DCMAKE_PREFIX_PATH="$WORK/prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$WORK/configure.log" 2>&1 || { cat "$WORK/configure.log"; exit 1; }
cmake --build "$WORK/build" -j 2 >"$WORK/build.log" 2>&1 || { cat "$WORK/build.log"; exit 1; }
LD_LIBRARY_PATH="$WORK/prefix/lib:$WORK/prefix/lib/x86_64-linux-gnu" "$WORK/build/consumer_cxx"
LD_LIBRARY_PATH="$WORK/prefix/lib:$WORK/prefix/lib/x86_64-linux-gnu" "$WORK/build/consumer_c"
cmake -S "$SOURCE/client-sdk/examples/monitor" -B "$WORK/monitor" -DCMAKE_PREFIX_PATH="$WORK/prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$WORK/monitor-configure.log" 2>&1 || { cat "$WORK/monitor-configure.log"; exit 1; }
cmake --build "$WORK/monitor" -j 2 >"$WORK/monitor-build.log" 2>&1 || { cat "$WORK/monitor-build.log"; exit 1; }
LD_LIBRARY_PATH="$WORK/prefix/lib:$WORK/prefix/lib/x86_64-linux-gnu" "$WORK/monitor/kerf-monitor" --help >/dev/null
echo "find_package(Kerf): OK (consumer, kerf-monitor)"
