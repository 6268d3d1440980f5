#!/usr/bin/env bash
# Runs one libFuzzer harness of fuzz/ for a while, in its own clang build tree (build-fuzz: every target
# compiled with coverage instrumentation, ASan and UBSan; only the harness and what it links are built).
#   scripts/fuzz.sh TARGET SECONDS     TARGET: mesh_reader | dataset_decode | graph_decode | bvh_text | constraint_json
# Seeds are read from fuzz/corpus/TARGET (in the repository); inputs the run finds are written to
# build-fuzz/corpus/TARGET (copy small, interesting ones into the repository by hand). A crash, a sanitizer report, a leak or an allocation above 1 GB stops the run and leaves the input
# as crash-* / oom-* in build-fuzz/findings.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target="${1:?usage: scripts/fuzz.sh TARGET SECONDS (TARGET: mesh_reader | dataset_decode | graph_decode | bvh_text | constraint_json)}"
seconds="${2:?usage: scripts/fuzz.sh TARGET SECONDS}"
[ -f "$root/fuzz/${target}_fuzz.cpp" ] || { echo "fuzz: no harness fuzz/${target}_fuzz.cpp" >&2; exit 2; }
build="${ESSGRAPH_FUZZ_BUILD:-$root/build-fuzz}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DESSGRAPH_FUZZ=ON -DESSGRAPH_BUILD_TESTS=OFF -DESSGRAPH_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" --target "essgraph_fuzz_${target}" -j "$(nproc)"
mkdir -p "$build/corpus/$target" "$build/findings"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
exec "$build/fuzz/essgraph_fuzz_${target}" "$build/corpus/$target" "$root/fuzz/corpus/$target" \
  -max_total_time="$seconds" \
  -malloc_limit_mb=1024 -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$build/findings/"
