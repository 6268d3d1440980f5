#!/usr/bin/env bash
# Formats every C++ source the repository tracks with clang-format (.clang-format: Google base, 120 columns).
#   scripts/format.sh          rewrite the files in place
#   scripts/format.sh --check  change nothing; list the files that differ and exit 1 if any does (ctest format_check)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
command -v clang-format >/dev/null || { echo "format: clang-format not found (scripts/setup.sh installs it)" >&2; exit 1; }
mapfile -t files < <(git ls-files '*.cpp' '*.h' '*.cc' '*.inc')
if [ "${1:-}" = "--check" ]; then
  # One clang-format process for every file; it names each file that differs (file:line:col: error: ...).
  if report=$(clang-format --dry-run -Werror "${files[@]}" 2>&1); then
    echo "format: ${#files[@]} files match clang-format"
    exit 0
  fi
  mapfile -t bad < <(printf '%s\n' "$report" | grep -oE '^[^:]+:[0-9]+:[0-9]+: error' | cut -d: -f1 | sort -u)
  printf 'format: %d of %d files differ from clang-format (run scripts/format.sh):\n' "${#bad[@]}" "${#files[@]}" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
clang-format -i "${files[@]}"
echo "format: ${#files[@]} files formatted"
