#!/usr/bin/env bash
# The preview page for a person: essgraph-server and essgraph-web on loopback, until Ctrl-C.
#   scripts/preview.sh            then open http://127.0.0.1:8080/ (WEB_PORT; the server on PORT, 50051)
# Extra arguments go to essgraph-server (e.g. --datasets FILE). The graph cache is out/demo/cache, the
# demo's, so a first start after scripts/demo.sh builds nothing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
port="${PORT:-50051}" web_port="${WEB_PORT:-8080}"
"$root/scripts/build.sh"
mkdir -p "$root/out/demo"
"$build/server/essgraph-server" --listen "127.0.0.1:$port" --cache-dir "$root/out/demo/cache" "$@" &
server_pid=$!
"$build/client/essgraph-web" --listen "127.0.0.1:$web_port" --server "127.0.0.1:$port" &
web_pid=$!
trap 'kill -TERM $server_pid $web_pid 2>/dev/null || true; wait 2>/dev/null || true' EXIT INT TERM
echo "preview: open http://127.0.0.1:$web_port/ (graphs build on first start; Ctrl-C stops both)"
wait
