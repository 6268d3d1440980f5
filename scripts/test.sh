#!/usr/bin/env bash
# The test command: installs what it needs, builds from nothing if needed, runs every fast test.
# Long runs carry the ctest label "long" and run with: scripts/test.sh -L long
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
"$root/scripts/build.sh"
if [ $# -eq 0 ]; then set -- -LE long; fi
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" "$@"
