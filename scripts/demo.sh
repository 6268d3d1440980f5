#!/usr/bin/env bash
# The main job on the built-in character: essgraph-server up (its essential graph built once and
# cached), a thin-client request along a path (walk, then run), frames decoded and written, pictures
# out. Then the same clip offline with the essgraph CLI, and pictures of the dataset and the graph.
# Output goes to OUT (default: out/demo). PORT (default 50051) is where the server listens, WEB_PORT
# (default 8080) the preview page.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
out="${OUT:-$root/out/demo}"
port="${PORT:-50051}"
web_port="${WEB_PORT:-8080}"
"$root/scripts/build.sh"
essgraph="$build/cli/essgraph"
server="$build/server/essgraph-server"
client="$build/client/essgraph-client"
mkdir -p "$out"

# 1. The service: server in the background, health polled until the graph is ready.
"$server" --listen "127.0.0.1:$port" --cache-dir "$out/cache" > "$out/server.log" 2>&1 &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null || true; wait $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 1 600); do
  if "$client" --server "127.0.0.1:$port" health --deadline-s 2 > /dev/null 2>&1; then break; fi
  kill -0 $server_pid 2>/dev/null || { cat "$out/server.log"; exit 1; }
  sleep 0.5
done
"$client" --server "127.0.0.1:$port" datasets
rm -rf "$out/clip"
"$client" --server "127.0.0.1:$port" synth --dataset builtin --path "$root/docs/examples/walk_then_run.json" --out "$out/clip"

# The preview page (essgraph-web: the page and gRPC-Web) in headless Chromium: the path drawn on the
# floor, the clip streamed and played; a screenshot mid-clip goes to preview.png.
"$build/client/essgraph-web" --listen "127.0.0.1:$web_port" --server "127.0.0.1:$port" > "$out/web.log" 2>&1 &
web_pid=$!
trap 'kill -TERM $server_pid $web_pid 2>/dev/null || true; wait 2>/dev/null || true' EXIT
if ! (cd "$root/web" && node test/preview_test.mjs --url "http://127.0.0.1:$web_port/" \
        --path "$root/docs/examples/preview_path.json" --out "$out/preview" > "$out/preview.log" 2>&1); then
  echo "demo: the preview page reported problems (see $out/preview.log):" >&2
  grep FAIL "$out/preview.log" >&2 || tail -5 "$out/preview.log" >&2
fi
[ -f "$out/preview/preview.png" ] && cp "$out/preview/preview.png" "$out/preview.png"
kill -TERM $server_pid $web_pid
wait $server_pid $web_pid || true
trap - EXIT
"$essgraph" dataset render "$out/clip" --frames 8 --azimuth 70 --out "$out/clip.png"

# 2. The same offline, and pictures of the data and of the graph.
"$essgraph" dataset info builtin --svg "$out/trajectories.svg"
"$essgraph" dataset render builtin --clip walk --frames 6 --out "$out/walk.png"
# The server's cached graph is the same graph (verified by --reuse, rebuilt if it does not match).
[ -f "$out/builtin.esg" ] || cp "$(ls "$out"/cache/builtin-*.esg | head -1)" "$out/builtin.esg" 2>/dev/null || true
"$essgraph" graph build builtin --reuse --out "$out/builtin.esg"
"$essgraph" graph info "$out/builtin.esg" --svg "$out/graph.svg"
rm -rf "$out/offline_clip"
"$essgraph" synth "$out/builtin.esg" --path "$root/docs/examples/walk_then_run.json" --out "$out/offline_clip"
echo "demo: streamed clip in $out/clip (frames, report.json, trajectory.svg) and $out/clip.png;" \
     "the preview page's screenshot $out/preview.png; server log $out/server.log;" \
     "offline clip in $out/offline_clip; pictures $out/walk.png $out/graph.svg"
echo "demo: to watch a clip in your browser, run scripts/preview.sh and open http://127.0.0.1:$web_port/"
