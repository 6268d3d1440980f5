#!/usr/bin/env bash
# Installs the npm packages the tests use, exactly as their lockfiles pin them (`npm ci`), into
# node_modules/ next to each package.json (ignored by git). Idempotent: a folder whose lockfile has not
# changed since its last install (a stamp in node_modules holds the lockfile's sha256) is left alone, so
# nothing is fetched then. Folders: tests/gltf (the Khronos glTF-Validator, three.js and draco3d for the
# glTF tests); arguments replace the list.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dirs=("$@")
[ ${#dirs[@]} -eq 0 ] && dirs=("$root/tests/gltf")
if ! command -v npm > /dev/null 2>&1; then
  echo "npm_setup: npm (Node.js 18 or later) is needed for the tests in: ${dirs[*]}" >&2
  echo "npm_setup: on Debian without another Node.js: apt-get install nodejs npm" >&2
  exit 1
fi
for d in "${dirs[@]}"; do
  [ -f "$d/package-lock.json" ] || { echo "npm_setup: $d/package-lock.json is missing" >&2; exit 1; }
  want="$(sha256sum "$d/package-lock.json" | cut -d' ' -f1)"
  stamp="$d/node_modules/.essgraph-npm-ci"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "npm_setup: ${d#"$root"/} up to date"
    continue
  fi
  echo "npm_setup: npm ci in ${d#"$root"/}"
  (cd "$d" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$want" > "$stamp"
done
