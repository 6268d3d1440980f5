#!/usr/bin/env bash
# Runs one libFuzzer harness of fuzz/ for a while, in the sanitizer tree (scripts/build_san.sh, build-san/:
# every target compiled with coverage instrumentation, ASan and UBSan; only the harness and what it links
# are built here, none with --no-build, which ctest's short runs use).
#   scripts/fuzz.sh [--no-build] TARGET SECONDS
#   scripts/fuzz.sh --merge TARGET
#   TARGET: mesh_reader | manifest | dataset_decode | graph_decode | bvh_text | constraint_json | frame_decode
# Seeds are read from fuzz/corpus/TARGET (in the repository); inputs the run finds are written to
# build-san/corpus/TARGET. --merge grows the repository's corpus from them: of the found inputs of at most
# 4 KB, libFuzzer's set-cover merge (-set_cover_merge=1: a near-minimal set with the same coverage) adds to
# fuzz/corpus/TARGET those that reach coverage the corpus there does not (commit what it adds; the corpora
# stay small files). A crash, a sanitizer
# report, a leak, an allocation above 1 GB or an input slower than 10 s stops the run with a non-zero exit
# and leaves the input as crash-* / leak-* / oom-* / timeout-* in build-san/findings.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
targets="mesh_reader | manifest | dataset_decode | graph_decode | bvh_text | constraint_json | frame_decode"
build_it=1
merge=0
if [ "${1:-}" = "--no-build" ]; then
  build_it=0
  shift
elif [ "${1:-}" = "--merge" ]; then
  merge=1
  shift
fi
target="${1:?usage: scripts/fuzz.sh [--no-build] TARGET SECONDS (TARGET: $targets)}"
[ -f "$root/fuzz/${target}_fuzz.cpp" ] || { echo "fuzz: no harness fuzz/${target}_fuzz.cpp" >&2; exit 2; }
build="${SAN_BUILD_DIR:-$root/build-san}"
if [ "$merge" = 1 ]; then
  SAN_BUILD_DIR="$build" "$root/scripts/build_san.sh" "essgraph_fuzz_${target}"
  small="$(mktemp -d)"
  trap 'rm -rf "$small"' EXIT
  find "$build/corpus/$target" -type f -size -4097c -exec cp -t "$small" {} + 2>/dev/null || true
  before=$(find "$root/fuzz/corpus/$target" -type f | wc -l)
  "$build/fuzz/essgraph_fuzz_${target}" -set_cover_merge=1 "$root/fuzz/corpus/$target" "$small" \
    -malloc_limit_mb=1024 -rss_limit_mb=2048 -timeout=10 2>&1 | tail -n 2
  after=$(find "$root/fuzz/corpus/$target" -type f | wc -l)
  echo "fuzz: fuzz/corpus/$target: $before -> $after inputs ($(du -sh "$root/fuzz/corpus/$target" | cut -f1))"
  exit 0
fi
seconds="${2:?usage: scripts/fuzz.sh [--no-build] TARGET SECONDS}"
if [ "$build_it" = 1 ]; then SAN_BUILD_DIR="$build" "$root/scripts/build_san.sh" "essgraph_fuzz_${target}"; fi
mkdir -p "$build/corpus/$target" "$build/findings"
exec "$build/fuzz/essgraph_fuzz_${target}" "$build/corpus/$target" "$root/fuzz/corpus/$target" \
  -max_total_time="$seconds" -print_final_stats=1 \
  -malloc_limit_mb=1024 -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$build/findings/"
