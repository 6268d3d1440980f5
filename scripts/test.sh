#!/usr/bin/env bash
# The test command: installs what it needs, builds from nothing if needed, runs every fast test of the main
# tree (gcc, build/) and of the sanitizer tree (clang with ASan + UBSan + LeakSanitizer, build-san/: the core
# and codec suites, gcc against clang, every fuzz harness for a few seconds; scripts/build_san.sh).
# Long runs carry the ctest label "long" and run with: scripts/test.sh -L long (arguments go to both ctest runs).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
san="${SAN_BUILD_DIR:-$root/build-san}"
"$root/scripts/build.sh"
echo "test: main tree built, $SECONDS s"
BUILD_DIR="$build" SAN_BUILD_DIR="$san" "$root/scripts/build_san.sh"
echo "test: sanitizer tree built, $SECONDS s"
if [ $# -eq 0 ]; then set -- -LE long; fi
status=0
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" "$@" || status=$?
echo "test: main tree tested, $SECONDS s; the sanitizer tree, $san"
ctest --test-dir "$san" --output-on-failure -j"$(nproc)" "$@" || status=$?
echo "test: sanitizer tree tested, $SECONDS s"
exit "$status"
