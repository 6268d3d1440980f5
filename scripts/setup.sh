#!/usr/bin/env bash
# Installs every Debian package essgraph needs (scripts/packages.txt) and the npm packages of web/
# (web/package-lock.json). Idempotent: packages already
# present are left alone, and nothing is downloaded when all are installed.
# With arguments, installs those packages instead, the same way (scripts/image.sh: podman runc mmdebstrap).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ $# -gt 0 ]; then
  pkgs=("$@")
else
  lists=("$here/packages.txt")
  [ -f "$here/packages-browser.txt" ] && lists+=("$here/packages-browser.txt")  # not in the image's build
  mapfile -t pkgs < <(cat "${lists[@]}" | grep -vE '^\s*(#|$)')
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#pkgs[@]} packages already installed"
else
  echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "setup: done"
fi

# The browser side (web/): Node.js and npm from Debian unless the machine has them, then exactly the
# versions of web/package-lock.json (npm ci), again only when the lockfile changed since the last install.
[ $# -gt 0 ] && exit 0  # a given list only
web="$here/../web"
[ -f "$web/package-lock.json" ] || exit 0  # the image's build copies only this script and packages.txt first
if ! command -v npm >/dev/null 2>&1; then
  echo "setup: installing nodejs and npm (Debian)"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  mapfile -t node_pkgs < <(grep -vE '^\s*(#|$)' "$here/packages-node.txt")
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${node_pkgs[@]}"
fi
stamp="$web/node_modules/.essgraph-lock.sha256"
want="$(sha256sum "$web/package-lock.json" | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: npm ci in web/ (package-lock.json)"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$want" > "$stamp"
else
  echo "setup: web/node_modules matches web/package-lock.json"
fi
