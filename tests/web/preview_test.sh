#!/usr/bin/env bash
# The preview page end to end, as a user meets it: essgraph-server and essgraph-web on free loopback
# ports, Debian's chromium headless (web/test/preview_test.mjs, playwright-core) drawing a path and
# streaming it, its decoded positions against essgraph-client's for the same request.
#   preview_test.sh BUILD_DIR SOURCE_DIR SEED_GRAPH WORK_DIR
set -euo pipefail
build="$1" src="$2" seed="$3" work="$4"
rm -rf "$work" && mkdir -p "$work/cache"
[ -x /usr/bin/chromium ] || { echo "preview_test: /usr/bin/chromium is missing (scripts/setup.sh installs it)"; exit 1; }
hash="$("$build/cli/essgraph" dataset info builtin --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["content_hash"])')"
cp "$seed" "$work/cache/builtin-$hash.esg"
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true' EXIT
"$build/server/essgraph-server" --listen 127.0.0.1:0 --cache-dir "$work/cache" >"$work/server.log" 2>&1 &
pids+=($!)
port_of() {  # LOG PATTERN: waits for the port a log names
  for _ in $(seq 1 300); do
    p="$(grep -oE "$2" "$1" | grep -oE '[0-9]+$' | head -n 1 || true)"
    [ -n "$p" ] && { echo "$p"; return 0; }
    sleep 0.1
  done
  echo "no port in $1" >&2
  return 1
}
server_port="$(port_of "$work/server.log" '\(port [0-9]+')"
for _ in $(seq 1 600); do
  "$build/client/essgraph-client" --server "127.0.0.1:$server_port" health --deadline-s 2 >/dev/null 2>&1 && break
  sleep 0.2
done
"$build/client/essgraph-web" --listen 127.0.0.1:0 --server "127.0.0.1:$server_port" >"$work/web.log" 2>&1 &
pids+=($!)
web_port="$(port_of "$work/web.log" 'http://127\.0\.0\.1:[0-9]+')"
# The gateway refuses what is not gRPC-Web with a status, never by hanging or crashing.
status_of() { grep -aoE 'grpc-status:[0-9]+' | head -n 1; }
api="http://127.0.0.1:$web_port/essgraph.v1.EssGraph"
got="$(printf 'garbage' | curl -s -X POST -H 'content-type: application/grpc-web+proto' --data-binary @- "$api/Synthesize" | status_of)"
[ "$got" = "grpc-status:3" ] || { echo "FAIL: a body that is not a gRPC-Web frame: $got (want INVALID_ARGUMENT)"; exit 1; }
got="$(printf '\x00\x00\x00\x00\x02\x0a\x05' | curl -s -X POST -H 'content-type: application/grpc-web+proto' --data-binary @- "$api/Synthesize" | status_of)"
[ "$got" = "grpc-status:3" ] || { echo "FAIL: bytes that are not a SynthesizeRequest: $got (want INVALID_ARGUMENT)"; exit 1; }
got="$(printf '\x00\x00\x00\x00\x00' | curl -s -X POST -H 'content-type: application/grpc-web+proto' --data-binary @- "$api/Drive" | status_of)"
[ "$got" = "grpc-status:12" ] || { echo "FAIL: Drive over gRPC-Web: $got (want UNIMPLEMENTED)"; exit 1; }
code="$(curl -s -o /dev/null -w '%{http_code}' "$api/ListDatasets")"
[ "$code" = "415" ] || { echo "FAIL: GET on the API: HTTP $code (want 415)"; exit 1; }
code="$(curl -s -o /dev/null -w '%{http_code}' -X OPTIONS -H 'Origin: http://example.com' "$api/Synthesize")"
[ "$code" = "204" ] || { echo "FAIL: CORS preflight: HTTP $code (want 204)"; exit 1; }
echo "ok: the gateway answers garbage, Drive, GET and preflight as it should"

cat >"$work/path.json" <<'JSON'
{"points": [[0, 0], [0, 4], [1.5, 8]], "labels": ["", "walk", "run"]}
JSON
cd "$src/web"
node test/preview_test.mjs --url "http://127.0.0.1:$web_port/" --path "$work/path.json" --out "$work" \
  --client "$build/client/essgraph-client" --server "127.0.0.1:$server_port"
