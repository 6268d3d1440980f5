#!/usr/bin/env bash
# Installs the Debian packages (idempotent), configures and builds essgraph in Release.
# BUILD_DIR (default: build) selects the build tree.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${ESSGRAPH_WERROR:+-DESSGRAPH_WERROR=$ESSGRAPH_WERROR} >/dev/null
cmake --build "$build" -j"$(nproc)" ${BUILD_KEEP_GOING:+-- -k 0}
