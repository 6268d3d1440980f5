#!/usr/bin/env bash
# Configures and builds the sanitizer tree: clang 14, ASan + UBSan (fatal) + LeakSanitizer, with libFuzzer's
# coverage instrumentation (-DESSGRAPH_SANITIZE=ON): core, the codec, the essgraph tool, their test suites
# and the fuzz harnesses, compiled once for both the sanitized tests and scripts/fuzz.sh.
#   scripts/build_san.sh [TARGET...]     (no target: everything in the tree)
# SAN_BUILD_DIR (default: build-san) selects the tree, BUILD_DIR (default: build) the main tree its test
# compilers_agree compares with; ESSGRAPH_WERROR=ON as for scripts/build.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SAN_BUILD_DIR:-$root/build-san}"
"$root/scripts/setup.sh" >/dev/null
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DESSGRAPH_SANITIZE=ON -DESSGRAPH_GCC_BUILD="${BUILD_DIR:-$root/build}" ${ESSGRAPH_WERROR:+-DESSGRAPH_WERROR=$ESSGRAPH_WERROR} >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$build" -j"$(nproc)" "${targets[@]}" ${BUILD_KEEP_GOING:+-- -k 0}
