#!/usr/bin/env bash
# Runs one libFuzzer harness of fuzz/ for a while, in the sanitizer tree (scripts/build_san.sh, build-san/:
# every target compiled with coverage instrumentation, ASan and UBSan; only the harness and what it links
# are built here, none with --no-build, which ctest's short runs use).
#   scripts/fuzz.sh [--no-build] TARGET SECONDS
#   TARGET: mesh_reader | manifest | dataset_decode | graph_decode | bvh_text | constraint_json | frame_decode
# Seeds are read from fuzz/corpus/TARGET (in the repository); inputs the run finds are written to
# build-san/corpus/TARGET (copy small, interesting ones into the repository by hand). A crash, a sanitizer
# report, a leak, an allocation above 1 GB or an input slower than 10 s stops the run with a non-zero exit
# and leaves the input as crash-* / leak-* / oom-* / timeout-* in build-san/findings.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
targets="mesh_reader | manifest | dataset_decode | graph_decode | bvh_text | constraint_json | frame_decode"
build_it=1
if [ "${1:-}" = "--no-build" ]; then
  build_it=0
  shift
fi
target="${1:?usage: scripts/fuzz.sh [--no-build] TARGET SECONDS (TARGET: $targets)}"
seconds="${2:?usage: scripts/fuzz.sh [--no-build] TARGET SECONDS}"
[ -f "$root/fuzz/${target}_fuzz.cpp" ] || { echo "fuzz: no harness fuzz/${target}_fuzz.cpp" >&2; exit 2; }
build="${SAN_BUILD_DIR:-$root/build-san}"
if [ "$build_it" = 1 ]; then SAN_BUILD_DIR="$build" "$root/scripts/build_san.sh" "essgraph_fuzz_${target}"; fi
mkdir -p "$build/corpus/$target" "$build/findings"
exec "$build/fuzz/essgraph_fuzz_${target}" "$build/corpus/$target" "$root/fuzz/corpus/$target" \
  -max_total_time="$seconds" -print_final_stats=1 \
  -malloc_limit_mb=1024 -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$build/findings/"
